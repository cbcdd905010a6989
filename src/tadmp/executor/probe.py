"""The seat probe: an execution at its goal with nothing touched feels for the part's seat.

The probe also runs where the first contact came lower than demonstrated by more than
``contact_tolerance_m`` (:meth:`~tadmp.executor.contact.ContactWatch.came_lower`): a fixture
lower than demonstrated, found by a part that missed the hole, leaves the part short by the
fixture's drop once a search has found the hole and the replay has reached its goal; a part
that dipped into the hole's mouth, or went in and touched a wall, meets the floor there.

A tool at its goal that never felt the contact force is one of three things, and by force and
position along the way they read the same (:mod:`tadmp.executor.contact`): a part that went into
the hole without touching its rim, an empty gripper, or a fixture lower than demonstrated. What
tells them apart is below the goal: the hole's floor, or the lowered fixture, is there, and
nothing is under an empty gripper. So, instead of ending ``done``, the setpoint goes on down the
way the demonstration went in (along z), at ``speed``, a guarded move:

- ``|F|`` reaches the contact force (the contact watch ends): the part is seated. The setpoint is
  set where the tool was on that tick, which releases the press, and the execution ends
  ``done`` once the tool is at rest, saying how far below the goal it touched;
- the setpoint has gone ``depth_m`` past where it started with nothing touched: ``no_contact``
  (retract), with no contact search.

A third case ends at the goal after a contact: the part dropped from the gripper after the
first contact (the payload watch judges free flight before it only), and the empty gripper
followed the replay to the goal, where the tared force reads the part's weight, pointing up
(:meth:`~tadmp.executor.payload.PayloadWatch.lighter`). A part pressed straight down on the
hole's floor reads the same, and a guarded move tells them apart: the press grows as the
setpoint goes down, the weight that left does not. The probe then starts from that reading
(:attr:`SeatProbe.lighter_n`), and its touch is ``|F|`` grown ``drop_force_n`` over it; nothing by
the depth is ``part_dropped``.

In flight, before any contact, the payload watch's lighter tool near the demonstrated
contact's height may be a part that left or a raised fixture under a setpoint at rest (it
holds the part up by as much). There the DMP pauses and the probe goes down to
``contact_tolerance_m`` under that height (:attr:`SeatProbe.reach_m`): the contact watch judges
the contact that comes (``fixture_displaced``, or within the tolerance the replay goes on), and
nothing by then is ``part_dropped``.

The probe moves z alone, and only once the phase is over or with the DMP paused, so the
compiled tick (which hands both back to Python) never runs it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["SeatProbe"]

FloatArray = NDArray[np.float64]


class SeatProbe:
    """The guarded move down from the goal of an execution that touched nothing.

    Parameters
    ----------
    depth_m : float or None
        ``probe_depth_m``: how far past its start the setpoint may go (m); None: no probe.
    speed : float
        ``probe_speed`` (m/s).
    dt_nominal : float
        The model's sample period (s): the setpoint moves ``speed * dt_nominal`` per tick.
    inward : float
        The way the demonstration went along z from its start to its goal (-1, 0 or 1); 0 (no
        travel along z): no probe.
    """

    def __init__(
        self, depth_m: float | None, speed: float, dt_nominal: float, inward: float
    ) -> None:
        self.depth_m = depth_m
        self.enabled = depth_m is not None and inward != 0.0
        self._step = float(speed) * float(dt_nominal)
        self._inward = float(np.sign(inward))
        self.active = False
        """The probe runs: started, and the execution has not ended."""
        self.start_z = math.nan
        """The setpoint's height where the probe started (m)."""
        self.seat_z: float | None = None
        """The tool's height on the tick that touched (m), once one did."""
        self.lighter_n: float | None = None
        """The upward force (N) of a tool that read lighter, where that began the probe; None:
        it began with nothing touched, or after a low first contact."""
        self.reach_m = float(depth_m or 0.0)
        """How far this probe may go past where it started (m): ``depth_m``, or less in flight."""

    def begin(
        self, cmd_z: float, lighter_n: float | None = None, reach_m: float | None = None
    ) -> None:
        """Start from the setpoint's height ``cmd_z`` (m); ``lighter_n`` (N): the upward force of
        a tool that reads lighter, which a touch must exceed (:meth:`touch_n`);
        ``reach_m`` (m): how far this probe may go (None: ``depth_m``)."""
        self.active = True
        self.start_z = float(cmd_z)
        self.seat_z = None
        self.lighter_n = lighter_n
        self.reach_m = float(self.depth_m or 0.0) if reach_m is None else float(reach_m)

    def touch_n(self, contact_n: float, rise_n: float) -> float:
        """The ``|F|`` (N) that is a touch: the contact force ``contact_n`` (N); for a probe that
        began from a lighter tool, its reading :attr:`lighter_n` grown by ``rise_n`` (N): the
        weight that left stays as it is, a press grows."""
        return contact_n if self.lighter_n is None else self.lighter_n + rise_n

    def touched(self, force_norm: float, contact_n: float, rise_n: float) -> bool:
        """This tick's ``|F|`` (N) is a touch (:meth:`touch_n`)."""
        return force_norm >= self.touch_n(contact_n, rise_n)

    @property
    def floor_z(self) -> float:
        """The lowest setpoint height the probe commands (m)."""
        return self.start_z + self._inward * self.reach_m

    def target(self, cmd: FloatArray, p: FloatArray, touched: bool) -> FloatArray:
        """This tick's setpoint (P,): one step further in from the setpoint ``cmd`` (P,), never
        past :attr:`floor_z`; from the first ``touched`` tick on (the contact force reached), the
        tool's height ``p[2]`` (m) on that tick."""
        out = np.array(cmd, dtype=np.float64)
        if touched and self.seat_z is None:
            self.seat_z = float(p[2])
        if self.seat_z is not None:
            out[2] = self.seat_z
            return out
        z = float(cmd[2]) + self._inward * self._step
        out[2] = max(z, self.floor_z) if self._inward < 0 else min(z, self.floor_z)
        return out

    def exhausted(self, cmd_z: float) -> bool:
        """The setpoint at height ``cmd_z`` (m) has reached :attr:`floor_z`, nothing touched."""
        return self.seat_z is None and self._inward * (self.floor_z - cmd_z) <= 1e-12

    def released(self, cmd_z: float) -> bool:
        """It touched, and the setpoint at height ``cmd_z`` (m) is back where the tool was."""
        return self.seat_z is not None and abs(cmd_z - self.seat_z) <= 1e-9

    def reset(self) -> None:
        """A new execution, or the end of this one: the probe does not run."""
        self.active = False
        self.seat_z = None
        self.lighter_n = None
