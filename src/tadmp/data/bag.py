"""ROS 2 bags: read a Demonstration, write a Demonstration or an ExecutionLog .

Pure Python with the ``rosbags`` library (extra ``ros2``); no ROS installation is needed.
Storage is sqlite3 or mcap, bag versions 8 and 9. A bag is either a bag folder (``metadata.yaml``
beside the storage file, as ``ros2 bag record`` writes it) or a single ``.mcap`` / ``.db3``
storage file.

Reading
-------
Topics (all configurable with :class:`BagTopics`): pose (``geometry_msgs/msg/PoseStamped``),
twist (``geometry_msgs/msg/TwistStamped``, optional: without it velocity is estimated from
position), wrench (``geometry_msgs/msg/WrenchStamped``), an optional stage topic
(``std_msgs/msg/String``, a stage name per message; each sample takes the last name published at
or before it) and, when :class:`BagTopics` names one, the setpoints the demonstration sent its
controller (``geometry_msgs/msg/PoseStamped``, ``Demonstration.command``).

Time is the header stamp of each message (the sensor's clock); a stream whose stamps are all zero
uses the time the bag recorded instead. Messages out of order are sorted; repeated stamps keep the
first. **Alignment:** the wrench stream is the clock. Pose, twist and setpoints are linearly
interpolated onto the wrench stamps, or, with ``rate_hz``, every stream onto a uniform clock at
that rate. The clock covers only the time where every stream has data. Times in the
Demonstration count from its first sample.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from tadmp.core.rotation import UNIT_TOLERANCE, first_non_unit
from tadmp.data.demonstration import MIN_SAMPLES, Demonstration
from tadmp.data.log import MODES, POSE_COLUMNS, ExecutionLog
from tadmp.data.streams import align_to
from tadmp.data.wrench import SensorModel, compensate
from tadmp.errors import DataError

__all__ = [
    "BAG_SUFFIXES",
    "BagTopics",
    "is_bag",
    "read_bag",
    "write_bag",
    "write_log_bag",
]

FloatArray = NDArray[np.float64]

BAG_SUFFIXES = (".mcap", ".db3")
"""Single-file bags; any folder with a ``metadata.yaml`` is a bag folder."""

POSE = "geometry_msgs/msg/PoseStamped"
TWIST = "geometry_msgs/msg/TwistStamped"
WRENCH = "geometry_msgs/msg/WrenchStamped"
STRING = "std_msgs/msg/String"


@dataclass(frozen=True)
class BagTopics:
    """Topic names in a bag (the node's defaults). ``None`` leaves an optional stream out."""

    pose: str = "/current_pose"
    twist: str | None = "/current_twist"
    wrench: str = "/ft_sensor_wrench"
    stage: str | None = "/stage"
    info: str | None = "/recording_info"
    """std_msgs/String, one JSON object: what is known about the recording (``stiffness_n_per_m``)."""
    target_frame: str = "/target_frame"
    target_twist: str = "/target_twist"
    status: str = "/status"
    command: str | None = None
    """geometry_msgs/PoseStamped: the setpoints a teleoperation sent the controller while it
    recorded (``Demonstration.command``); ``None``: none recorded or read."""


def topic_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def is_bag(path: str | os.PathLike[str]) -> bool:
    """True for a ``.mcap`` / ``.db3`` path or a folder holding a ``metadata.yaml``."""
    p = Path(path)
    return p.suffix.lower() in BAG_SUFFIXES or (p.is_dir() and (p / "metadata.yaml").is_file())


def typestore() -> Any:
    try:
        from rosbags.typesys import Stores, get_typestore
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise DataError("ROS 2 bags need the rosbags library: pip install 'tadmp[ros2]'") from exc
    return get_typestore(Stores.ROS2_JAZZY)


# ---------------------------------------------------------------------------------------- reading
def _stamps(header_ns: NDArray[np.int64], log_ns: NDArray[np.int64]) -> NDArray[np.int64]:
    return log_ns if not np.any(header_ns) else header_ns


class _Stream:
    """One topic's messages as arrays: stamps (ns) and values (n, d), sorted, unique stamps."""

    def __init__(self, t_ns: NDArray[np.int64], values: FloatArray) -> None:
        order = np.argsort(t_ns, kind="stable")
        t_ns, values = t_ns[order], values[order]
        keep = np.r_[True, np.diff(t_ns) > 0] if t_ns.size else np.zeros(0, bool)
        self.t_ns = t_ns[keep]
        self.values = values[keep]


def _read_streams(path: Path, topics: BagTopics) -> tuple[dict[str, _Stream], dict[str, list[str]]]:
    """Deserialize the wanted topics; every failure of the file becomes a DataError."""
    from rosbags.rosbag2 import Reader

    store = typestore()
    src = str(path)
    wanted = {
        "pose": (topic_name(topics.pose), POSE, True),
        "wrench": (topic_name(topics.wrench), WRENCH, True),
    }
    if topics.twist is not None:
        wanted["twist"] = (topic_name(topics.twist), TWIST, False)
    if topics.stage is not None:
        wanted["stage"] = (topic_name(topics.stage), STRING, False)
    if topics.info is not None:
        wanted["info"] = (topic_name(topics.info), STRING, False)
    if topics.command is not None:  # named: a demonstration that sent setpoints must have them
        wanted["command"] = (topic_name(topics.command), POSE, True)
    stage_names: list[str] = []
    try:
        reader = Reader(path)
        reader.open()
    except DataError:
        raise
    except Exception as exc:  # a corrupt or truncated file fails in many ways inside rosbags
        raise DataError(
            f"not a readable ROS 2 bag ({type(exc).__name__}: {exc})", path=src
        ) from exc
    try:
        present = {c.topic: c.msgtype for c in reader.connections}
        listing = ", ".join(f"{k} [{v}]" for k, v in sorted(present.items())) or "none"
        conns = {}
        for key, (name, msgtype, required) in wanted.items():
            if name not in present:
                if required:
                    raise DataError(
                        f"no topic {name!r} in the bag; topics present: {listing} (name the "
                        f"bag's topics with BagTopics, on the command line --topic {key}=NAME)",
                        path=src,
                    )
                continue
            if present[name] != msgtype:
                raise DataError(
                    f"topic {name!r} has type {present[name]}, expected {msgtype}", path=src
                )
            conns[key] = [c for c in reader.connections if c.topic == name]
        rows: dict[str, list[tuple[int, int, tuple[float, ...] | str]]] = {k: [] for k in conns}
        by_id = {c.id: k for k, cs in conns.items() for c in cs}
        chosen = [c for cs in conns.values() for c in cs]
        for conn, log_ns, raw in reader.messages(connections=chosen):
            key = by_id[conn.id]
            msg = store.deserialize_cdr(raw, conn.msgtype)
            if key in ("stage", "info"):
                rows[key].append((0, log_ns, str(msg.data)))
                continue
            st = msg.header.stamp
            h_ns = int(st.sec) * 1_000_000_000 + int(st.nanosec)
            if key == "command":
                c = msg.pose.position
                rows[key].append((h_ns, log_ns, (c.x, c.y, c.z)))
            elif key == "pose":
                p, q = msg.pose.position, msg.pose.orientation
                rows[key].append((h_ns, log_ns, (p.x, p.y, p.z, q.x, q.y, q.z, q.w)))
            elif key == "twist":
                v = msg.twist.linear
                rows[key].append((h_ns, log_ns, (v.x, v.y, v.z)))
            else:
                f, tq = msg.wrench.force, msg.wrench.torque
                rows[key].append((h_ns, log_ns, (f.x, f.y, f.z, tq.x, tq.y, tq.z)))
    except DataError:
        raise
    except Exception as exc:
        raise DataError(
            f"the bag could not be read to the end ({type(exc).__name__}: {exc})", path=src
        ) from exc
    finally:
        with contextlib.suppress(Exception):
            reader.close()
    streams: dict[str, _Stream] = {}
    info: list[str] = [str(r[2]) for r in rows.pop("info", [])]
    for key, rs in rows.items():
        if key == "stage":
            stage_names = [str(r[2]) for r in rs]
            t_ns = np.array([r[1] for r in rs], dtype=np.int64)
            streams[key] = _Stream(t_ns, np.arange(len(rs), dtype=np.float64)[:, None])
            continue
        if not rs:
            if key in ("pose", "wrench", "command"):
                raise DataError(f"the bag has no messages on {wanted[key][0]!r}", path=src)
            continue
        h = np.array([r[0] for r in rs], dtype=np.int64)
        lg = np.array([r[1] for r in rs], dtype=np.int64)
        streams[key] = _Stream(_stamps(h, lg), np.array([r[2] for r in rs], dtype=np.float64))
    return streams, {"stage": stage_names, "info": info}


def read_bag(
    path: str | os.PathLike[str],
    *,
    topics: BagTopics | None = None,
    rate_hz: float | None = None,
    force_frame: Literal["world", "tool"] = "world",
    stage_names: Sequence[str] | None = None,
    goal: FloatArray | None = None,
    sensor: SensorModel | None = None,
    tare_s: float | None = None,
) -> Demonstration:
    """Read a recording from a ROS 2 bag (folder, ``.mcap`` or ``.db3``).

    Parameters
    ----------
    topics : BagTopics, optional
        Topic names; the node's defaults.
    rate_hz : float, optional
        Resample every stream onto a uniform clock at this rate; default: the wrench stamps.
    force_frame : {"world", "tool"}
        Frame of the wrench messages. ``"tool"`` rotates the force into the world frame with the
        pose's orientation (interpolated by slerp); short for ``sensor=SensorModel(frame="tool")``.
    sensor : SensorModel, optional
        The raw sensor (:mod:`tadmp.data.wrench`): its frame on the TCP, the tool's mass, a bias.
        The force becomes the environment's, in the world frame.
    tare_s : float, optional
        Estimate the bias from the recording's first ``tare_s`` seconds (the tool still, in free
        space).
    stage_names : sequence of str, optional
        The ordered stages of the stage topic; default: the order in which names first appear.
    goal : ndarray, shape (3,), optional
        Position at full insertion (m); the last position when not given.

    Returns
    -------
    Demonstration
        ``t`` from 0 s; labels from the stage topic when the bag has one.
    """
    p = Path(path)
    src = str(p)
    if not p.exists():
        raise DataError("no such file or bag folder", path=src)
    if force_frame not in ("world", "tool"):
        raise DataError(f"force_frame must be 'world' or 'tool', got {force_frame!r}")
    streams, extra = _read_streams(p, topics or BagTopics())
    pose, wrench = streams["pose"], streams["wrench"]
    twist = streams.get("twist")
    lo = max(s.t_ns[0] for k, s in streams.items() if k != "stage")
    hi = min(s.t_ns[-1] for k, s in streams.items() if k != "stage")
    if rate_hz is not None:
        if not rate_hz > 0:
            raise DataError(f"rate_hz must be positive, got {rate_hz}")
        step = int(round(1e9 / rate_hz))
        clock = np.arange(lo, hi + 1, step, dtype=np.int64)
    else:
        clock = wrench.t_ns[(wrench.t_ns >= lo) & (wrench.t_ns <= hi)]
    if clock.size < MIN_SAMPLES:
        raise DataError(
            f"only {clock.size} samples where pose and wrench overlap in time "
            f"(need {MIN_SAMPLES}); pose has {pose.t_ns.size}, wrench {wrench.t_ns.size} messages",
            path=src,
        )
    t0 = clock[0]
    t = (clock - t0) * 1e-9

    def on_clock(s: _Stream) -> FloatArray:
        return align_to(t, (s.t_ns - t0) * 1e-9, s.values)

    position = on_clock(pose)[:, :3]
    raw = on_clock(wrench)
    force = raw[:, :3]
    torque: FloatArray | None = raw[:, 3:]
    quats = _pose_orientation(t, (pose.t_ns - t0) * 1e-9, pose.values[:, 3:], src)
    if sensor is None and force_frame == "tool":
        sensor = SensorModel(frame="tool")
    if sensor is not None or tare_s is not None:
        sensor = sensor or SensorModel()
        if sensor.frame == "tool" and quats is None:
            raise DataError("the poses carry no orientation (zero quaternions): cannot rotate a "
                            "tool-frame wrench into the world", path=src)  # fmt: skip
        force, torque = compensate(sensor, t, force, torque=torque, orientation=quats,
                                   position=position, tare_s=tare_s, source=src)  # fmt: skip
    velocity = on_clock(twist) if twist is not None else None
    command = on_clock(streams["command"]) if "command" in streams else None
    labels, names = None, tuple(stage_names) if stage_names is not None else None
    if "stage" in streams and extra["stage"]:
        labels, names = _stage_labels(clock, streams["stage"], extra["stage"], names, src)
    kwargs: dict[str, Any] = {"stage_names": names} if names is not None else {}
    return Demonstration(
        t=t, position=position, velocity=velocity, force=force, labels=labels, goal=goal,
        source=src, stiffness=_recorded_stiffness(extra["info"], src), orientation=quats,
        torque=torque, command=command, **kwargs,
    )  # fmt: skip


def _recorded_stiffness(info: list[str], src: str) -> FloatArray | None:
    """The controller's stiffness (N/m) from the last ``/recording_info`` message, if it says."""
    if not info:
        return None
    try:
        record = json.loads(info[-1])
    except json.JSONDecodeError as exc:
        raise DataError(f"the recording_info message is not JSON ({exc})", path=src) from None
    k = record.get("stiffness_n_per_m") if isinstance(record, dict) else None
    if k is None:
        return None
    try:
        arr = np.asarray(k, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.array([])
    if arr.shape != (3,):
        raise DataError(f"recording_info: stiffness_n_per_m must be 3 numbers, got {k!r}", path=src)
    return arr


def _pose_orientation(
    t: FloatArray, t_pose: FloatArray, quat_xyzw: FloatArray, src: str
) -> FloatArray | None:
    """The pose's orientation (x, y, z, w) at times ``t``, interpolated by slerp, (n, 4); ``None``
    when every pose's quaternion is zero (a driver that fills no orientation)."""
    from scipy.spatial.transform import Rotation, Slerp

    norms = np.linalg.norm(quat_xyzw, axis=1)
    if np.all(norms < 1e-6):
        return None
    bad = first_non_unit(quat_xyzw)
    if bad is not None:
        raise DataError(f"pose message {bad} has a quaternion of norm {norms[bad]:.4g}: not a unit "
                        f"quaternion x, y, z, w (tolerance {UNIT_TOLERANCE})", path=src)  # fmt: skip
    if t_pose.size == 1:
        rot = Rotation.from_quat(np.repeat(quat_xyzw, t.size, axis=0))
    else:
        rot = Slerp(t_pose, Rotation.from_quat(quat_xyzw))(np.clip(t, t_pose[0], t_pose[-1]))
    return np.asarray(rot.as_quat(), dtype=np.float64)


def _stage_labels(
    clock: NDArray[np.int64],
    stream: _Stream,
    names_seen: list[str],
    names: tuple[str, ...] | None,
    src: str,
) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    if names is None:
        names = tuple(dict.fromkeys(names_seen))
    index = {n: i for i, n in enumerate(names)}
    unknown = sorted(set(names_seen) - set(index))
    if unknown:
        raise DataError(
            f"the stage topic names unknown stages {unknown}; stages: {list(names)}", path=src
        )
    per_msg = np.array([index[names_seen[int(i)]] for i in stream.values[:, 0]], dtype=np.int64)
    at = np.searchsorted(stream.t_ns, clock, side="right") - 1
    return per_msg[np.clip(at, 0, None)], names


# ---------------------------------------------------------------------------------------- writing
def _storage(path: Path) -> Any:
    from rosbags.rosbag2 import StoragePlugin

    return StoragePlugin.SQLITE3 if path.suffix.lower() == ".db3" else StoragePlugin.MCAP


@contextlib.contextmanager
def atomic_bag(path: str | os.PathLike[str], version: int) -> Iterator[Any]:
    """A rosbags Writer on a temporary bag beside ``path``, moved onto ``path`` on success.

    ``.mcap`` / ``.db3`` give a single storage file; any other path a bag folder (mcap inside).
    """
    try:
        from rosbags.rosbag2 import Writer
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise DataError("ROS 2 bags need the rosbags library: pip install 'tadmp[ros2]'") from exc
    if version not in (8, 9):
        raise DataError(f"bag version must be 8 or 9, got {version}")
    target = Path(path)
    single = target.suffix.lower() in BAG_SUFFIXES
    if target.exists() and single == target.is_dir():
        raise DataError(
            "exists and is a " + ("folder" if target.is_dir() else "file") + "; not replacing it",
            path=str(target),
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent))
    inner = tmp / (target.stem if single else target.name)
    try:
        with Writer(inner, version=version, storage_plugin=_storage(target)) as writer:  # type: ignore[arg-type]
            yield writer
        if single:
            (storage,) = [f for f in inner.iterdir() if f.suffix in BAG_SUFFIXES]
            os.replace(storage, target)
        else:
            old = None
            if target.exists():
                old = tmp / "previous"
                os.replace(target, old)
            os.replace(inner, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _stamp(store: Any, ns: int) -> Any:
    return store.types["builtin_interfaces/msg/Time"](
        sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000
    )


def _stamps_ns(t: FloatArray) -> NDArray[np.int64]:
    """Seconds to non-negative integer nanoseconds (shifted when the times start below 0)."""
    t = np.asarray(t, dtype=np.float64)
    shift = -t[0] if t.size and t[0] < 0 else 0.0
    return np.round((t + shift) * 1e9).astype(np.int64)


class _Messages:
    """Builds and serializes the geometry messages of one bag."""

    def __init__(self, store: Any, frame_id: str) -> None:
        self.store = store
        self.frame_id = frame_id
        ty = store.types
        self.Header, self.Vector3 = ty["std_msgs/msg/Header"], ty["geometry_msgs/msg/Vector3"]
        self.Point, self.Quat = ty["geometry_msgs/msg/Point"], ty["geometry_msgs/msg/Quaternion"]
        self.ident = self.Quat(x=0.0, y=0.0, z=0.0, w=1.0)
        self.zero = self.Vector3(x=0.0, y=0.0, z=0.0)

    def header(self, ns: int) -> Any:
        return self.Header(stamp=_stamp(self.store, ns), frame_id=self.frame_id)

    def pose(self, ns: int, p: FloatArray, q: FloatArray | None = None) -> memoryview:
        ty = self.store.types
        quat = self.ident if q is None else self.Quat(x=float(q[0]), y=float(q[1]), z=float(q[2]),
                                                       w=float(q[3]))  # fmt: skip
        pose = ty["geometry_msgs/msg/Pose"](
            position=self.Point(x=float(p[0]), y=float(p[1]), z=float(p[2])), orientation=quat
        )
        return self.store.serialize_cdr(ty[POSE](header=self.header(ns), pose=pose), POSE)

    def twist(self, ns: int, v: FloatArray, w: FloatArray | None = None) -> memoryview:
        ty = self.store.types
        angular = self.zero if w is None else self.Vector3(x=float(w[0]), y=float(w[1]),
                                                           z=float(w[2]))  # fmt: skip
        tw = ty["geometry_msgs/msg/Twist"](
            linear=self.Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2])), angular=angular
        )
        return self.store.serialize_cdr(ty[TWIST](header=self.header(ns), twist=tw), TWIST)

    def wrench(self, ns: int, f: FloatArray, tau: FloatArray | None = None) -> memoryview:
        ty = self.store.types
        torque = self.zero if tau is None else self.Vector3(x=float(tau[0]), y=float(tau[1]),
                                                            z=float(tau[2]))  # fmt: skip
        w = ty["geometry_msgs/msg/Wrench"](
            force=self.Vector3(x=float(f[0]), y=float(f[1]), z=float(f[2])), torque=torque
        )
        return self.store.serialize_cdr(ty[WRENCH](header=self.header(ns), wrench=w), WRENCH)

    def string(self, text: str) -> memoryview:
        return self.store.serialize_cdr(self.store.types[STRING](data=text), STRING)


def _write_changes(
    writer: Any, conn: Any, msgs: _Messages, ns: NDArray[np.int64], codes: NDArray[Any], text: Any
) -> None:
    """A String message at the first sample and wherever ``codes`` changes."""
    last = None
    for i, c in enumerate(codes):
        if c != last:
            writer.write(conn, int(ns[i]), msgs.string(text(c)))
            last = c


def write_bag(
    demo: Demonstration,
    path: str | os.PathLike[str],
    *,
    topics: BagTopics | None = None,
    version: int = 9,
    frame_id: str = "world",
) -> None:
    """Write a Demonstration as a ROS 2 bag (pose, twist, wrench, stage when labelled, and the
    setpoints on ``topics.command`` when it has them and that topic is named).

    The type follows ``path``: ``.mcap`` or ``.db3`` writes one storage file, anything else a bag
    folder. Orientation and torque are written when the recording has them (else identity and
    zero). Written atomically: on any failure ``path`` is left as it was.
    """
    tp = topics or BagTopics()
    store = typestore()
    msgs = _Messages(store, frame_id)
    ns = _stamps_ns(demo.t)
    with atomic_bag(path, version) as w:
        cp = w.add_connection(topic_name(tp.pose), POSE, typestore=store)
        ct = w.add_connection(topic_name(tp.twist), TWIST, typestore=store) if tp.twist else None
        cw = w.add_connection(topic_name(tp.wrench), WRENCH, typestore=store)
        cs = None
        if demo.labels is not None and tp.stage:
            cs = w.add_connection(topic_name(tp.stage), STRING, typestore=store)
        cc = None
        if demo.command is not None and tp.command:
            cc = w.add_connection(topic_name(tp.command), POSE, typestore=store)
        if demo.stiffness is not None and tp.info:
            ci = w.add_connection(topic_name(tp.info), STRING, typestore=store)
            record = {"stiffness_n_per_m": [float(k) for k in demo.stiffness]}
            w.write(ci, int(ns[0]), msgs.string(json.dumps(record)))
        v = demo.velocity
        for i in range(demo.n_samples):
            k = int(ns[i])
            q = None if demo.orientation is None else demo.orientation[i]
            w.write(cp, k, msgs.pose(k, demo.position[i], q))
            if ct is not None:
                w.write(ct, k, msgs.twist(k, v[i]))
            tau = None if demo.torque is None else demo.torque[i]
            w.write(cw, k, msgs.wrench(k, demo.force[i], tau))
            if cc is not None and demo.command is not None:
                w.write(cc, k, msgs.pose(k, demo.command[i], None))
        if cs is not None and demo.labels is not None:
            names = demo.stage_names
            _write_changes(w, cs, msgs, ns, demo.labels, lambda c: names[int(c)])


def _rows_or_none(block: FloatArray) -> list[FloatArray | None]:
    """The rows of ``block`` (n, d), ``None`` for a row that is not finite (not measured)."""
    return [row if np.isfinite(row).all() else None for row in block]


def write_log_bag(
    log: ExecutionLog,
    path: str | os.PathLike[str],
    *,
    topics: BagTopics | None = None,
    version: int = 9,
    frame_id: str = "world",
) -> None:
    """Write an ExecutionLog as a ROS 2 bag: what was measured (pose, twist, wrench), what was
    commanded (target frame and twist), the predicted stage and the mode (a status JSON on each
    change). ``tadmp classify`` reads such a bag like any recording. Atomic, like :func:`write_bag`.

    A log with the pose columns (``ExecutionLog(pose=True)``) keeps the measured orientation and
    torque and the commanded orientation and angular velocity; a tick without them (NaN) writes
    the identity and zeros, as a log without the columns does.
    """
    if len(log) == 0:
        raise DataError("the execution log is empty: nothing to write")
    tp = topics or BagTopics()
    store = typestore()
    msgs = _Messages(store, frame_id)
    ns = _stamps_ns(log["t"])
    pos, vel, force = log["position"], log["velocity"], log["force"]
    cpos, cvel = log["command_position"], log["command_velocity"]
    n = len(log)
    q, tq, cq, cw = ((_rows_or_none(log[name]) if log.pose else [None] * n)
                     for name, _ in POSE_COLUMNS)  # fmt: skip
    with atomic_bag(path, version) as w:
        cp = w.add_connection(topic_name(tp.pose), POSE, typestore=store)
        ct = w.add_connection(topic_name(tp.twist or "/current_twist"), TWIST, typestore=store)
        cr = w.add_connection(topic_name(tp.wrench), WRENCH, typestore=store)
        cf = w.add_connection(topic_name(tp.target_frame), POSE, typestore=store)
        cv = w.add_connection(topic_name(tp.target_twist), TWIST, typestore=store)
        cs = w.add_connection(topic_name(tp.stage or "/stage"), STRING, typestore=store)
        cm = w.add_connection(topic_name(tp.status), STRING, typestore=store)
        for i in range(len(log)):
            k = int(ns[i])
            w.write(cp, k, msgs.pose(k, pos[i], q[i]))
            w.write(ct, k, msgs.twist(k, vel[i]))
            w.write(cr, k, msgs.wrench(k, force[i], tq[i]))
            w.write(cf, k, msgs.pose(k, cpos[i], cq[i]))
            w.write(cv, k, msgs.twist(k, cvel[i], cw[i]))
        names = log.stage_names
        _write_changes(w, cs, msgs, ns, log["stage"], lambda c: names[int(c)])
        _write_changes(w, cm, msgs, ns, log["mode"], lambda c: json.dumps({"mode": MODES[int(c)]}))
