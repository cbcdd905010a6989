"""The executor node's logic that needs no DDS: stream health, twist commands, velocity, the start.

:class:`ExecutorNode <tadmp.ros2.node.ExecutorNode>` is plumbing around these parts: it turns
messages into calls and results into messages. Each part owns its state and is tested without
rclpy (``tests/ros2/test_parts.py``).

- :class:`StreamMonitor`: which messages are fresh, the wrench stream's rate, its gaps and
  decimation, and which streams the watchdog finds silent.
- :class:`VelocityEstimator`: the TCP's velocity, from the twist stream or, without one, a
  filtered finite difference of the poses.
- :class:`TwistCommander`: the twist that makes a velocity controller's setpoint follow the
  executor's position, by dead reckoning of that setpoint.
- :class:`StartGate`: the tare and the start check on a window of the streams at rest.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tadmp.data.wrench import SensorModel
from tadmp.errors import DataError
from tadmp.model import TaskModel
from tadmp.ros2.messages import twist_applied_s
from tadmp.ros2.window import WindowSamples

__all__ = [
    "GAP_FACTOR",
    "TWIST_TIME_CONSTANT_S",
    "StartGate",
    "StreamMonitor",
    "TwistCommander",
    "VelocityEstimator",
]

FloatArray = NDArray[np.float64]

GAP_FACTOR = 3.0
"""An interval between wrench stamps longer than this many times the stream's median is a gap."""
TWIST_TIME_CONSTANT_S = 0.01
"""How fast (s) the twist corrects the dead-reckoned setpoint towards the commanded position."""
STREAMS = ("pose", "twist", "wrench")


class StreamMonitor:
    """The health of the node's input streams.

    Parameters
    ----------
    rate_hz : float
        The control rate: a wrench stream at k times it or more ticks on every k-th message.
    sensor_timeout_s : float
        A stream silent for longer is late (the watchdog's judgement).
    now : float
        When the watchdog starts (monotonic s).
    """

    def __init__(self, rate_hz: float, sensor_timeout_s: float, now: float = -math.inf) -> None:
        self.rate_hz = rate_hz
        self.sensor_timeout_s = sensor_timeout_s
        self.last_stamp = dict.fromkeys(STREAMS, -math.inf)
        """The newest stamp (s) of each stream."""
        self.last_wall = {"pose": -math.inf, "wrench": -math.inf}
        """When (monotonic s) the newest pose and wrench arrived."""
        self.ignored = dict.fromkeys(STREAMS, 0)
        """Messages not newer than the last of their stream, per stream."""
        self.gaps = 0
        """Gaps in the wrench stream since :meth:`restart`."""
        self.longest_gap_s = 0.0
        self._dt = np.full(64, 1.0 / rate_hz)  # recent wrench intervals (s)
        self._n = 0
        self._every = 1
        self.period_s = 1.0 / rate_hz
        """The wrench stream's median interval (s), learnt from its stamps."""
        self._t_last = -math.inf
        self._watchdog_at = now

    def fresh(self, stream: str, t: float) -> bool:
        """A message of ``stream`` stamped ``t`` (s) is newer than the last (else it is counted
        as ignored)."""
        if not t > self.last_stamp[stream]:
            self.ignored[stream] += 1
            return False
        self.last_stamp[stream] = t
        return True

    def arrived(self, stream: str, wall: float) -> None:
        """A fresh pose or wrench arrived at ``wall`` (monotonic s)."""
        self.last_wall[stream] = wall

    def restart(self) -> None:
        """A new execution: count its gaps from zero."""
        self.gaps = 0
        self.longest_gap_s = 0.0

    def wrench_tick(self, t: float, counting: bool) -> bool:
        """A fresh wrench stamped ``t``: learn the stream's median interval (over 64 messages),
        count a gap while ``counting`` (an execution has ticked), and say whether to tick on this
        message (a stream at about ``rate_hz`` on every one, whatever its jitter; one at k times
        ``rate_hz`` or more on every k-th)."""
        dt = t - self._t_last
        self._t_last = t
        if 0 < dt < 1.0:
            self._dt[self._n % self._dt.size] = dt
        if counting and dt > GAP_FACTOR * self.period_s:
            self.gaps += 1
            self.longest_gap_s = max(self.longest_gap_s, dt)
        self._n += 1
        if self._n % self._dt.size == 0:
            self.period_s = float(np.median(self._dt))
            ratio = 1.0 / (self.period_s * self.rate_hz)
            self._every = max(1, int(ratio + 0.25))  # 1.75x rate_hz and up: every 2nd, ...
        return self._n % self._every == 0

    def watchdog(self, now: float) -> tuple[float, str] | None:
        """The watchdog's round at ``now`` (monotonic s): the longest silence (s) of the late
        streams and their names ("wrench and pose messages"), or ``None`` when none is late, or
        when this process itself did not run for longer than the timeout (messages may be waiting
        in its queue: the next round judges them)."""
        stalled = now - self._watchdog_at > self.sensor_timeout_s
        self._watchdog_at = now
        if stalled:
            return None
        silent = {k: now - self.last_wall[k] for k in ("wrench", "pose")}
        late = [k for k, dt in silent.items() if dt > self.sensor_timeout_s]
        if not late:
            return None
        return max(silent[k] for k in late), " and ".join(late) + " messages"

    def watchdog_ran(self, now: float) -> None:
        """The watchdog ran at ``now`` without judging (no execution to watch)."""
        self._watchdog_at = now


class VelocityEstimator:
    """The TCP's velocity (m/s) and angular velocity (rad/s, once a twist brought one).

    From the twist stream while it runs; without one for longer than ``sensor_timeout_s``, a
    first-order filtered finite difference of the poses (time constant 10 ms).
    """

    def __init__(self, sensor_timeout_s: float) -> None:
        self.sensor_timeout_s = sensor_timeout_s
        self.velocity = np.zeros(3)
        self.angular: FloatArray | None = None
        self._twist_wall = -math.inf

    def on_twist(self, linear: FloatArray, angular: FloatArray, wall: float) -> None:
        self._twist_wall = wall
        self.velocity = linear
        self.angular = angular

    def on_pose(self, t_prev: float, p_prev: FloatArray | None, t: float, p: FloatArray,
                wall: float) -> None:  # fmt: skip
        """A fresh pose at ``t`` (s) after the one at ``t_prev``; ``wall`` is now (monotonic s)."""
        if p_prev is None or wall - self._twist_wall <= self.sensor_timeout_s:
            return
        dt = t - t_prev
        if 0 < dt < 0.1:
            a = dt / (dt + 0.01)
            self.velocity = (1 - a) * self.velocity + a * (p - p_prev) / dt


class TwistCommander:
    """The twists of a velocity-mode execution.

    A velocity controller integrates each twist it receives until the next one, or for at most
    ``twist_timeout_s`` (then it stops). The commander integrates the twists it sent the same way,
    over their stamps (dead reckoning of the controller's setpoint), and adds to the executor's
    velocity a correction of the difference over :data:`TWIST_TIME_CONSTANT_S`: without it,
    jitter between the ticks' stamps and the controller's clock would drift the setpoint. The
    correction is stable for gaps up to twice the time constant (longer ones stop the execution:
    ``sensor_timeout``). Every twist is bounded by ``max_speed``.
    """

    def __init__(self, max_speed: float, twist_timeout_s: float) -> None:
        self.max_speed = max_speed
        self.twist_timeout_s = twist_timeout_s
        self.setpoint: FloatArray | None = None
        """The controller's setpoint (3,) (m) as the commander believes it."""
        self.sent = np.zeros(3)
        """The last twist sent (m/s)."""
        self.sent_at = 0.0
        """Its stamp (s)."""

    def reset(self) -> None:
        """A new execution: the next command starts the dead reckoning."""
        self.setpoint = None

    def twist(self, position: FloatArray, velocity: FloatArray, now: float) -> FloatArray:
        """The twist (m/s) that makes the setpoint follow ``position`` (m), the executor's
        ``velocity`` (m/s) fed forward; ``now`` is the message's stamp (s)."""
        if self.setpoint is None:
            self.setpoint = np.array(position, dtype=np.float64)
        else:
            self.dead_reckon(now)
        v = velocity + (position - self.setpoint) / TWIST_TIME_CONSTANT_S
        speed = float(np.sqrt(v @ v))
        if speed > self.max_speed:
            v = v * (self.max_speed / speed)
        self.sent, self.sent_at = v, now
        return v

    def dead_reckon(self, now: float) -> None:
        """Advance the believed setpoint to ``now`` (s, a stamp): the last twist sent, over at
        most ``twist_timeout_s``."""
        if self.setpoint is not None:
            dt = twist_applied_s(now, self.sent_at, self.twist_timeout_s)
            self.setpoint = self.setpoint + self.sent * dt
        self.sent_at = now

    def hold(self, now: float) -> None:
        """A zero twist goes out at ``now`` (s): the setpoint stops there."""
        self.dead_reckon(now)
        self.sent = np.zeros(3)


@dataclass(frozen=True)
class StartGate:
    """The tare and the start check, on a window of the streams with the robot at rest.

    Parameters
    ----------
    model : TaskModel
    tare_s : float
        How long a window they need (s).
    still_m : float
        How far (m) the tool may move in it and still count as standing still.
    tare_on_start : bool
        Tare before every start.
    """

    model: TaskModel
    tare_s: float
    still_m: float
    tare_on_start: bool

    def long_enough(self, window: WindowSamples) -> bool:
        return window.span_s >= 0.9 * self.tare_s

    def tare(self, sensor: SensorModel, window: WindowSamples) -> tuple[SensorModel, str | None]:
        """``sensor`` with its bias estimated from ``window``, or unchanged and the reason it
        cannot be (too short, the robot moving, a failed estimate)."""
        if not self.long_enough(window):
            return sensor, (f"the tare needs {self.tare_s:.1f} s of current_pose and "
                            f"ft_sensor_wrench, got {window.span_s:.2f} s")  # fmt: skip
        if window.motion_m > self.still_m:
            return sensor, (f"the robot moved {1e3 * window.motion_m:.1f} mm during the "
                            f"{self.tare_s:.1f} s tare (limit {1e3 * self.still_m:.1f} mm): it "
                            "must stand still in free space")  # fmt: skip
        try:
            return sensor.tare(window.force, window.torque, _orientations(sensor, window)), None
        except DataError as exc:
            return sensor, f"the tare failed: {exc}"

    def check(
        self, sensor: SensorModel, window: WindowSamples, has_angular: bool
    ) -> tuple[SensorModel, str | None]:
        """Before a start: tare (with ``tare_on_start``), then refuse with the reason when the
        compensated wrench is far outside what the demonstration read in free space
        (:meth:`TaskModel.free_space_check`), or when the model's features need an angular
        velocity and no twist brought one (``has_angular``)."""
        refusal = None
        if self.tare_on_start:
            sensor, refusal = self.tare(sensor, window)
        if refusal is None:
            q = _orientations(sensor, window)
            f = sensor.force(window.force, q).mean(axis=0)
            tq = None
            if self.model.detector.wrench:
                tq = sensor.torque(window.force, window.torque, q).mean(axis=0)
            refusal = self.model.free_space_check(f, tq)
        if refusal is None and "angular_velocity" in self.model.features and not has_angular:
            refusal = ("the model's stage features use the angular velocity, and no current_twist "
                       "has arrived: publish the TCP's twist (with its angular part) or train "
                       "with the paper's features")  # fmt: skip
        return sensor, refusal


def _orientations(sensor: SensorModel, window: WindowSamples) -> FloatArray | None:
    """The window's TCP orientations where the sensor's frame needs them (on the tool)."""
    return window.orientation if sensor.frame == "tool" else None
