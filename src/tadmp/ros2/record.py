"""Record the robot's topics into a bag with rosbags, for users without the ``ros2 bag`` command
(the PyPI ROS 2 wheels have none).

Messages arrive serialized (``raw=True`` subscriptions) and go into the bag as they are, stamped with
the time of arrival; the bag is written beside the target and moved onto it when the recording
ends, so an interrupted recording leaves no half-written file at ``--out``.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tadmp._validation import as_stiffness
from tadmp.data.bag import POSE, STRING, TWIST, WRENCH, BagTopics, atomic_bag, topic_name, typestore
from tadmp.errors import DataError
from tadmp.ros2.messages import node_class, sensor_qos

__all__ = ["BagRecorder"]


class BagRecorder(node_class()):  # type: ignore[misc]
    """Node that writes pose, twist, wrench (and stage, when published) into a bag.

    Use as a context manager: the bag is finished on exit, or discarded on an error.
    """

    def __init__(
        self,
        out: str | os.PathLike[str],
        *,
        topics: BagTopics | None = None,
        version: int = 9,
        qos: str = "reliable",
        stiffness: Sequence[float] | None = None,
        node_name: str = "tadmp_record",
        context: Any = None,
    ) -> None:
        super().__init__(node_name, context=context)
        from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
        from std_msgs.msg import String

        self.out = Path(out)
        self.topics = topics or BagTopics()
        self._version = version
        self._store = typestore()
        wanted = [
            (self.topics.pose, POSE, PoseStamped),
            (self.topics.wrench, WRENCH, WrenchStamped),
        ]
        if self.topics.twist:
            wanted.append((self.topics.twist, TWIST, TwistStamped))
        if self.topics.stage:
            wanted.append((self.topics.stage, STRING, String))
        if self.topics.command:  # the setpoints a teleoperation sends the controller
            wanted.append((self.topics.command, POSE, PoseStamped))
        self._wanted = wanted
        self.counts: dict[str, int] = {topic_name(name): 0 for name, _, _ in wanted}
        self._ctx: Any = None
        self._writer: Any = None
        self._conns: dict[str, Any] = {}
        self._qos = sensor_qos(qos)
        self._info = None  # the controller's stiffness, for TaskModel.learn (recording_info)
        if stiffness is not None:
            k = as_stiffness(stiffness)
            self._info = json.dumps({"stiffness_n_per_m": [float(v) for v in k]})

    def __enter__(self) -> BagRecorder:
        self._ctx = atomic_bag(self.out, self._version)
        self._writer = self._ctx.__enter__()
        for name, msgtype, cls in self._wanted:
            topic = topic_name(name)
            self._conns[topic] = self._writer.add_connection(topic, msgtype, typestore=self._store)
            self.create_subscription(cls, topic, self._callback(topic), self._qos, raw=True)
        if self._info is not None and self.topics.info:
            topic = topic_name(self.topics.info)
            conn = self._writer.add_connection(topic, STRING, typestore=self._store)
            msg = self._store.serialize_cdr(self._store.types[STRING](data=self._info), STRING)
            self._writer.write(conn, self.get_clock().now().nanoseconds, msg)
        return self

    def _callback(self, topic: str) -> Any:
        conn = self._conns[topic]

        def write(raw: bytes) -> None:
            self._writer.write(conn, self.get_clock().now().nanoseconds, raw)
            self.counts[topic] += 1

        return write

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        required = [topic_name(self.topics.pose), topic_name(self.topics.wrench)]
        missing = [t for t in required if self.counts[t] == 0]
        if exc_type is None and missing:
            err = DataError(
                f"no messages on {missing} while recording; topics seen: "
                f"{sorted(n for n, _ in self.get_topic_names_and_types())}; nothing written",
                path=str(self.out),
            )
            self._ctx.__exit__(DataError, err, None)
            raise err
        self._ctx.__exit__(exc_type, exc, tb)
