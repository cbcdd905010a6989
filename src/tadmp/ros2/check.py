"""``tadmp ros2 check``: listen to the robot's streams for a few seconds and judge, item by item,
whether the executor node can run on them.

The verdicts come from :func:`judge`, a pure function of what was heard (:class:`Heard`), so that
each rule is tested without ROS; :class:`CheckNode` only listens. The robot must stand still in
free space while it listens (the bias and gravity items assume so).

Items:

* ``rate <topic>``: messages a second (from the stamps) at least ``min_rate_hz``, and the
  longest interval under ``max_interval_s`` (the node's ``sensor_timeout_s``: longer is a stall).
  ``current_twist`` may be absent (the node then estimates the velocity from the poses).
* ``frame_id``: the pose carries one, and a wrench in the world frame carries the pose's; one in
  another frame needs ``wrench_frame:=tool``.
* ``stamps``: no stamp ahead of the receiving clock by more than ``future_s``, none older than
  ``stale_s`` on arrival (a clock offset, simulated time, a driver that stamps late).
* ``bias``: the compensated force at rest is like the demonstration's in free space (with a model:
  :meth:`TaskModel.free_space_check <tadmp.model.TaskModel.free_space_check>`; else at most
  ``max_bias_n``).
* ``gravity`` (with a tool mass): the raw reading, rotated to the world, weighs the tool: its
  vertical component within ``gravity_tolerance_n`` of ``-m g``.
* ``sign`` (optional): while the user presses the tool down onto a surface (or lifts it from
  below), the compensated ``Fz`` rises by ``sign_rise_n``: the environment pushes the tool up, as
  the part does when the peg presses on it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.data.wrench import GRAVITY, SensorModel
from tadmp.model import START_FORCE_FLOOR_N, TaskModel
from tadmp.ros2.messages import node_class, stamp_s

__all__ = ["CheckConfig", "CheckNode", "Heard", "Item", "judge", "listen", "render"]

FloatArray = NDArray[np.float64]
TOPICS = ("current_pose", "current_twist", "ft_sensor_wrench")


@dataclass(frozen=True)
class CheckConfig:
    """The limits of :func:`judge` (see the module docstring)."""

    min_rate_hz: float = 500.0
    max_interval_s: float = 0.02
    future_s: float = 0.005
    stale_s: float = 0.5
    max_bias_n: float = START_FORCE_FLOOR_N
    gravity_tolerance_n: float = 2.0
    sign_rise_n: float = 5.0


@dataclass
class Heard:
    """What the streams said: per topic, header stamps and receive times (s, ROS clock) and
    frame_ids; the raw wrench (n, 3) force and the pose's orientation (n, 4) at each wrench; and
    during the optional sign check, the raw force and orientations heard."""

    stamps: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in TOPICS})
    received: dict[str, list[float]] = field(default_factory=lambda: {k: [] for k in TOPICS})
    frames: dict[str, set[str]] = field(default_factory=lambda: {k: set() for k in TOPICS})
    force: list[tuple[float, float, float]] = field(default_factory=list)
    orientation: list[tuple[float, float, float, float]] = field(default_factory=list)
    sign_force: list[tuple[float, float, float]] = field(default_factory=list)
    sign_orientation: list[tuple[float, float, float, float]] = field(default_factory=list)


@dataclass(frozen=True)
class Item:
    """One verdict: its name, pass or fail, and what was measured (and what to do)."""

    name: str
    ok: bool
    detail: str


def _rate_items(heard: Heard, cfg: CheckConfig) -> list[Item]:
    out = []
    for topic in TOPICS:
        t = np.asarray(heard.stamps[topic])
        name = f"rate {topic}"
        if t.size < 2:
            if topic == "current_twist":
                out.append(
                    Item(name, True, "absent: the node estimates the velocity from the poses")
                )
            else:
                out.append(Item(name, False, f"{t.size} messages heard: is the driver publishing "
                                "on this topic (remap with --ros-args -r)?"))  # fmt: skip
            continue
        dt = np.diff(np.sort(t))
        dt = dt[dt > 0]
        rate = 1.0 / float(np.median(dt)) if dt.size else 0.0
        longest = float(dt.max()) if dt.size else 0.0
        jitter = float(np.std(dt)) if dt.size else 0.0
        said = (f"{rate:.0f} Hz, interval jitter {1e3 * jitter:.2f} ms (std), longest "
                f"{1e3 * longest:.1f} ms")  # fmt: skip
        if rate < cfg.min_rate_hz:
            out.append(Item(name, False, f"{said}: under {cfg.min_rate_hz:.0f} Hz"))
        elif longest > cfg.max_interval_s:
            out.append(Item(name, False, f"{said}: a gap over the sensor timeout "
                            f"({1e3 * cfg.max_interval_s:.0f} ms) holds the execution"))  # fmt: skip
        else:
            out.append(Item(name, True, said))
    return out


def _frame_item(heard: Heard, sensor: SensorModel) -> Item:
    pose, wrench = heard.frames["current_pose"], heard.frames["ft_sensor_wrench"]
    said = f"pose {sorted(pose) or '-'}, wrench {sorted(wrench) or '-'}"
    if len(pose) > 1 or len(wrench) > 1:
        return Item("frame_id", False, f"{said}: a stream changes its frame")
    if not pose or "" in pose:
        return Item("frame_id", False, f"{said}: the pose needs a frame_id (the commands carry it)")
    if sensor.frame == "world" and wrench and wrench != pose:
        return Item("frame_id", False, f"{said}: the wrench is in another frame than the pose; "
                    "set wrench_frame:=tool (and sensor_rotation) if it is the sensor's")  # fmt: skip
    return Item("frame_id", True, said)


def _stamp_item(heard: Heard, cfg: CheckConfig) -> Item:
    ahead, age = [], []
    for topic in TOPICS:
        t, r = np.asarray(heard.stamps[topic]), np.asarray(heard.received[topic])
        if t.size:
            ahead.append(float((t - r).max()))
            age.append(float(np.median(r - t)))
    if not ahead:
        return Item("stamps", False, "no messages")
    worst_ahead, worst_age = max(ahead), max(age)
    said = f"median age on arrival {1e3 * worst_age:.1f} ms, most ahead {1e3 * worst_ahead:.1f} ms"
    if worst_ahead > cfg.future_s:
        return Item("stamps", False, f"{said}: stamps in the future (clocks out of sync?)")
    if worst_age > cfg.stale_s:
        return Item("stamps", False, f"{said}: stamps far in the past (a clock offset, "
                    "use_sim_time, or a driver that stamps late)")  # fmt: skip
    return Item("stamps", True, said)


def _force(sensor: SensorModel, force: FloatArray, q: FloatArray) -> FloatArray:
    return np.asarray(sensor.force(force, q if sensor.frame == "tool" else None))


def judge(
    heard: Heard,
    *,
    sensor: SensorModel | None = None,
    model: TaskModel | None = None,
    config: CheckConfig | None = None,
    sign_check: bool = False,
    tare: bool = False,
) -> list[Item]:
    """The verdicts on what was heard (see the module docstring), in order.

    With ``tare`` (the node tares before it starts) the bias item states the bias the tare will
    remove, and gravity is not judged: at one orientation the weight and a bias are one constant.
    """
    cfg = config or CheckConfig()
    sensor = sensor or SensorModel()
    items = _rate_items(heard, cfg)
    items.append(_frame_item(heard, sensor))
    items.append(_stamp_item(heard, cfg))
    raw = np.asarray(heard.force, dtype=np.float64).reshape(-1, 3)
    q = np.asarray(heard.orientation, dtype=np.float64).reshape(-1, 4)
    if raw.shape[0] == 0 or raw.shape[0] != q.shape[0]:
        items.append(Item("bias", False, "no wrench with a pose before it"))
        return items
    f = _force(sensor, raw, q).mean(axis=0)
    said = f"{np.linalg.norm(f):.1f} N at rest ({np.round(f, 2).tolist()} N)"
    if tare:
        bias = sensor.tare(raw, None, q if sensor.frame == "tool" else None).bias[:3]
        items.append(Item("bias", True, f"{said}; the tare at the start removes "
                          f"{np.round(bias, 2).tolist()} N"))  # fmt: skip
    elif model is not None:
        refusal = model.free_space_check(f)
        items.append(Item("bias", refusal is None, said if refusal is None else refusal))
    elif np.linalg.norm(f) > cfg.max_bias_n:
        items.append(Item("bias", False, f"{said}: over {cfg.max_bias_n:.0f} N; tare the sensor or "
                          "set wrench_frame and tool_mass_kg"))  # fmt: skip
    else:
        items.append(Item("bias", True, said))
    if sensor.tool_mass_kg > 0 and tare:
        items.append(Item("gravity", True, "not judged: a tare at one orientation takes the "
                          "weight with the bias"))  # fmt: skip
    elif sensor.tool_mass_kg > 0:
        R = sensor.sensor_rotation(q if sensor.frame == "tool" else None)
        vertical = float(np.mean(np.einsum("...ij,...j->...i", R, raw)[:, 2]))
        weight = float(sensor.tool_mass_kg * GRAVITY[2])
        ok = abs(vertical - weight) <= cfg.gravity_tolerance_n
        said = (f"the reading's vertical component {vertical:.1f} N, the tool's weight "
                f"{weight:.1f} N")  # fmt: skip
        items.append(Item("gravity", ok, said if ok else said + ": check tool_mass_kg, "
                          "sensor_rotation and wrench_frame (or tare a bias over "
                          f"{cfg.gravity_tolerance_n:.0f} N)"))  # fmt: skip
    if sign_check:
        pressed = np.asarray(heard.sign_force, dtype=np.float64).reshape(-1, 3)
        pq = np.asarray(heard.sign_orientation, dtype=np.float64).reshape(-1, 4)
        if pressed.shape[0] == 0 or pressed.shape[0] != pq.shape[0]:
            items.append(Item("sign", False, "no wrench heard while pressing"))
        else:
            rest = _force(sensor, raw, q).mean(axis=0)
            rise = float(_force(sensor, pressed, pq)[:, 2].max() - rest[2])
            ok = rise >= cfg.sign_rise_n
            said = f"Fz rose by {rise:+.1f} N while pressing"
            items.append(Item("sign", ok, said if ok else said + f" (need +{cfg.sign_rise_n:.0f} "
                              "N): the force's sign or frame is wrong, or nothing was pressed"))  # fmt: skip
    return items


def render(items: list[Item]) -> list[str]:
    """One line per item: ``PASS name: detail`` or ``FAIL ...``."""
    return [f"{'PASS' if it.ok else 'FAIL'} {it.name}: {it.detail}" for it in items]


class CheckNode(node_class()):  # type: ignore[misc]
    """Listens to ``current_pose``, ``current_twist`` and ``ft_sensor_wrench`` (remappable) and
    keeps what :func:`judge` needs in :attr:`heard`."""

    def __init__(self, *, context: Any = None, node_name: str = "tadmp_check") -> None:
        super().__init__(node_name, context=context)
        from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped

        from tadmp.ros2.messages import sensor_qos

        self.heard = Heard()
        self.pressing = False
        self._q: tuple[float, float, float, float] | None = None
        qos = sensor_qos("reliable")
        self.create_subscription(PoseStamped, "current_pose", self._on_pose, qos)
        self.create_subscription(TwistStamped, "current_twist", self._stamped("current_twist"), qos)
        self.create_subscription(WrenchStamped, "ft_sensor_wrench", self._on_wrench, qos)

    def _now(self) -> float:
        return float(self.get_clock().now().nanoseconds) * 1e-9

    def _note(self, topic: str, msg: Any) -> None:
        h = self.heard
        h.stamps[topic].append(stamp_s(msg))
        h.received[topic].append(self._now())
        h.frames[topic].add(msg.header.frame_id)

    def _stamped(self, topic: str) -> Callable[[Any], None]:
        return lambda msg: self._note(topic, msg)

    def _on_pose(self, msg: Any) -> None:
        self._note("current_pose", msg)
        o = msg.pose.orientation
        self._q = (o.x, o.y, o.z, o.w)

    def _on_wrench(self, msg: Any) -> None:
        if self.pressing:  # the sign check's window: only the force
            if self._q is not None:
                f = msg.wrench.force
                self.heard.sign_force.append((f.x, f.y, f.z))
                self.heard.sign_orientation.append(self._q)
            return
        self._note("ft_sensor_wrench", msg)
        if self._q is not None:
            f = msg.wrench.force
            self.heard.force.append((f.x, f.y, f.z))
            self.heard.orientation.append(self._q)


def listen(node: CheckNode, spin_once: Callable[[], None], seconds: float) -> None:
    """Spin ``node`` for ``seconds`` of wall time."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:
        spin_once()
