"""The payload watch: a part that leaves the gripper makes the tool lighter by its weight.

A flange sensor carries the part's weight; the tare at the start removes it, so in free space the
tared force is near zero (noise, the part's inertia). When the part drops, the weight goes and the
sensor reads a steady upward force of ``m g``: 1.8 N for the 0.18 kg peg of the simulator. A force
threshold set over the demonstration's contact forces cannot see it, nor can the stage detector,
whose force spread has a floor of ``noise_floor_n`` per axis; nothing is touched afterwards, so
without this watch the execution would end ``done`` saying only that nothing was touched.

The rule, judged while the contact watch still waits for the first contact (nothing touched):

- a tick whose force is at least ``drop_force_n`` and points up (``F_z >= UPWARD |F|``) extends a
  span; any other tick, or a gap on the clock (the previous tick was not such a tick), ends it;
- a span that lasts ``drop_hold_s`` and whose force was steady (the mean ``F_z`` of its second
  half within :data:`STEADY` times that of its first half, and the other way round): the part
  dropped (``part_dropped``), retract. A drop's force steps and stays: steady from the tick it
  first passes ``drop_force_n``. A contact's force grows while the setpoint presses on, and may
  settle where the setpoint comes to rest; so once a span has been unsteady, nothing that
  follows before a tick breaks the span is judged a drop (the contact watch names the
  contact when it reaches the contact force).

After the first contact the rule is not judged in flight: a press on the rim can be as steady
and as upward. A part that leaves the gripper then is found at the goal instead: the empty
tool reaches it reading the part's weight, pointing up (:meth:`PayloadWatch.lighter`), and the
seat probe presses down to tell it from a part pressed on the floor (:mod:`tadmp.executor.probe`:
nothing met by its depth is ``part_dropped``).

A part whose weight reaches the contact force reads as a first contact instead (the contact
watch), far above the fixture, and is left to the failure detector. An empty gripper from the
start is tared as it is: the watch cannot see it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["STEADY", "UPWARD", "PayloadWatch"]

FloatArray = NDArray[np.float64]

ABORTS = float(np.nextafter(1.0, 2.0))
"""The offline score of a sample where the online watch aborts: the least over 1."""

UPWARD = 0.8
"""A lighter tool's force points up: ``F_z`` at least this fraction of ``|F|``."""

STEADY = 1.1
"""A span's force is steady when the mean ``F_z`` of either half is at most this times the
other's."""


class PayloadWatch:
    """Whether the part has left the gripper, from the tared force in free space.

    Parameters
    ----------
    force_n : float or None
        ``drop_force_n`` (N): the upward force of a lighter tool; None: not judged.
    hold_s : float
        ``drop_hold_s`` (s, execution time): how long the force must stay, steady.
    """

    def __init__(self, force_n: float | None, hold_s: float) -> None:
        self.force_n = force_n
        self.hold_s = float(hold_s)
        self.since = math.nan
        """When the current span began (s); NaN: no span."""
        self.last = math.nan
        """The span's latest tick (s)."""
        self._n = self._n_first = 0
        self._sum = self._sum_first = 0.0  # F_z summed over the span, and over its first half
        self._eligible = False  # the span began with the force's first tick over drop_force_n

    @property
    def enabled(self) -> bool:
        return self.force_n is not None

    @property
    def hand_back_n(self) -> float:
        """``|F|`` from which a tick must reach :meth:`judge` (N); inf: never."""
        return math.inf if self.force_n is None else self.force_n

    def reset(self) -> None:
        """A new execution: no span."""
        self.since = self.last = math.nan

    def scores(
        self, time: FloatArray, force: FloatArray, until: int, done_at: int | None = None
    ) -> FloatArray:
        """The rule over a whole logged run, as a score per sample (n,): the span's length over
        ``drop_hold_s`` on each judged sample, just over 1 where the online watch aborts (the
        evaluation flags a score over 1), ``-inf`` elsewhere and from sample ``until`` on (the
        first contact), for the evaluation's ROC. At sample ``done_at``, where the run ended
        ``done`` (its goal reached at rest), just over 1 when the force reads a lighter tool
        (:meth:`lighter`): online, the seat probe then tells a part that left from a press, and
        offline, with no probe, a lighter tool at the goal counts as flagged.

        ``time`` (n,) is the execution's time (s), ``force`` (n, 3) the tared force (N). A
        fresh watch judges the samples; the state of this one is untouched."""
        t = np.asarray(time, dtype=np.float64)
        f = np.asarray(force, dtype=np.float64)[:, :3]
        out = np.full(t.shape[0], -np.inf)
        if self.force_n is None:
            return out
        replay = PayloadWatch(self.force_n, self.hold_s)
        judged = np.flatnonzero(np.linalg.norm(f[:until], axis=1) >= self.force_n)
        for i in judged.tolist():
            dt = float(t[i] - t[i - 1]) if i > 0 else 0.0
            if replay.judge(float(t[i]), dt, f[i]) is not None:
                out[i] = ABORTS
            elif math.isfinite(replay.since):
                out[i] = (float(t[i]) - replay.since) / self.hold_s
        if done_at is not None and self.lighter(f[done_at]) is not None:
            out[done_at] = ABORTS
        return out

    def lighter(self, force: FloatArray) -> float | None:
        """The upward force ``F_z`` (N) when the tared force ``force`` (3,) (N, world frame) reads
        as a lighter tool: at least ``drop_force_n`` and pointing up (``F_z >= UPWARD |F|``);
        None otherwise, or when not judged. A press straight down on a support reads the same:
        the seat probe tells them apart at the goal (:mod:`tadmp.executor.probe`)."""
        if self.force_n is None:
            return None
        fx, fy, fz = float(force[0]), float(force[1]), float(force[2])
        if fz < self.force_n or fz < UPWARD * math.sqrt(fx * fx + fy * fy + fz * fz):
            return None
        return fz

    @staticmethod
    def left_after_contact(lighter_n: float, probe_m: float) -> str:
        """The words of ``part_dropped`` found at the goal: the tool read ``lighter_n`` (N)
        lighter there, and the probe ``probe_m`` (m) below it met nothing."""
        return (f"the tool read {lighter_n:.1f} N lighter at the goal and a probe "
                f"{1e3 * probe_m:.0f} mm down met nothing: the part has left the gripper (about "
                f"{1e3 * lighter_n / 9.81:.0f} g) after the first contact: retracting")  # fmt: skip

    def _start(self, t: float) -> None:
        self.since = t
        self._n = self._n_first = 0
        self._sum = self._sum_first = 0.0

    def judge(self, t: float, dt: float, force: FloatArray) -> str | None:
        """A tick at ``t`` (s), ``dt`` (s) after the previous one, with the tared force ``force``
        (3,) (N, world frame), nothing touched yet: the cause of ``part_dropped``, or None.

        A tick under ``drop_force_n`` leaves the state as it is (the compiled tick does not hand
        it back); the next judged tick sees the gap on the clock. A tick over it that does not
        read lighter ends the span, whatever the stamps' spacing: the next lighter tick starts
        a new one."""
        if self.force_n is None:
            return None
        fx, fy, fz = float(force[0]), float(force[1]), float(force[2])
        if math.sqrt(fx * fx + fy * fy + fz * fz) < self.force_n:
            return None
        if self.lighter(force) is None:  # ends the span
            self.since = self.last = math.nan
            return None
        if not t - self.last <= 1.5 * dt:  # no span runs, or a gap on the clock broke it
            self._start(t)
            self._eligible = True
        self.last = t
        self._n += 1
        self._sum += fz
        held = t - self.since
        if self._n_first == 0 and held >= 0.5 * self.hold_s:
            self._n_first, self._sum_first = self._n, self._sum
        if held < self.hold_s or self._n <= self._n_first:
            return None
        first = self._sum_first / self._n_first
        second = (self._sum - self._sum_first) / (self._n - self._n_first)
        if second > STEADY * first or first > STEADY * second:  # growing: pressed on something
            self._start(t)
            self._eligible = False
            return None
        if not self._eligible:  # steady now, after a rise: a contact come to rest
            self._start(t)
            return None
        self.since = math.nan
        return (f"the tool grew {second:.1f} N lighter in free space, steady for "
                f"{self.hold_s:.1f} s with nothing touched (drop_force_n {self.force_n:.1f} N): "
                f"the part has left the gripper (about {1e3 * second / 9.81:.0f} g), or the "
                "sensor drifted")  # fmt: skip
