"""Wrench-guided rotational search: centre the part on the hole from the contact torque, and sweep
the yaw about the insertion axis until it drops in. The second recovery strategy.

A square peg that is rotated in the gripper by more than the clearance allows (33 mm in 35 mm:
about 3.4 deg) sits on the rim at every lateral position, so a spiral never finds the hole. Two
things find it:

- **Where the part rests.** Pressing down, the rim carries the part where it overhangs the hole.
  The centre of pressure of that support on the contact plane, from the wrench about the TCP
  (the peg tip, on the contact plane):

  .. math::

      c = \\left(-\\frac{\\tau_y}{F_z},\\; \\frac{\\tau_x}{F_z}\\right)

  points from the part's centre towards the side that overhangs. Moving the part against ``c``
  centres it on the hole; a yawed part that is centred rests on four symmetric corners, ``c`` near
  zero, and the motion stops.
- **The yaw.** The yaw setpoint sweeps ``psi(s) = A(s) sin(phi)``, ``dphi/ds = +-2 pi /
  yaw_period_s``, about +z with an amplitude ``A(s) = min(max_yaw, yaw_growth s)`` that grows from
  zero, so the small corrections come first; every angle in ``[-A, A]`` is passed twice per
  period. When the part resists the turn (``|tau_z|`` over ``yield_torque_nm``: a corner caught
  in the hole's edge) the sweep turns back at once (the phase runs the other way), so the wrist
  never winds up against it.

Both run at once, with the z setpoint under the spiral's integral force control (the part stays
pressed). Alignment is the spiral's: low forces held for ``align_hold_s``, confirmed by a drop of
``drop_m``; while the forces are low the search stands still so that the part can fall. The yaw
found is kept: the DMP resumes with it.

Without a torque reading (``torque=None``) the centring is off and the yaw sweep runs alone.

The search ends with ``aligned``, ``force_limit`` (``|F|`` over ``force_limit_n``),
``search_bound`` (the spiral's travel bound, see :class:`~tadmp.core.recovery.SpiralSearch`) or
``sweep_exhausted``: ``sweeps`` full periods at the largest amplitude without the hole.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive
from tadmp.core.recovery.base import ALIGNED, PressingSearch, RecoveryStep, outside_travel, press

__all__ = ["RotationalSearch", "centre_of_pressure"]

FloatArray = NDArray[np.float64]


def centre_of_pressure(force: FloatArray, torque: FloatArray, min_force_n: float) -> FloatArray:
    """Centre of pressure (2,) (m) on the contact plane through the TCP, relative to the TCP.

    ``force`` (3,) (N) and ``torque`` (3,) (N m, about the TCP) are the wrench the environment
    applies to the tool, world frame, z up. Zero when ``F_z`` is under ``min_force_n`` (no press).
    """
    fz = float(force[2])
    if fz < min_force_n:
        return np.zeros(2)
    return np.array([-float(torque[1]) / fz, float(torque[0]) / fz])


class RotationalSearch(PressingSearch):
    """Centre by the contact torque and sweep the yaw; see the module docstring.

    Parameters (SI units, angles in rad)
    ----------
    max_yaw : float
        Largest yaw of the sweep (12 deg).
    yaw_growth : float
        Growth of the sweep's amplitude (rad/s).
    yaw_period_s : float
        Period of the sweep (s).
    sweeps : int
        Periods at ``max_yaw`` before ``sweep_exhausted``.
    centre_gain : float
        Lateral speed per metre of centre-of-pressure offset (1/s).
    centre_speed : float
        Bound on the lateral speed of the centring (m/s).
    cop_filter_s : float
        Time constant of the low-pass filter on the wrench for the centre of pressure (s).
    press_min_n : float
        Contact force under which there is no centre of pressure to follow (N).
    yield_torque_nm : float
        Torque about the insertion axis (N m) at which the sweep turns back; it turns back at
        most once every ``yield_hold_s`` (s).
    contact_force_n, force_gain, max_z_rate, align_axial_n, align_lateral_n, align_hold_s,
    drop_m, force_limit_n, axial_bound_m, descent_bound_m, lateral_bound_m :
        As :class:`~tadmp.core.recovery.SpiralSearch`'s (``lateral_bound_m`` default 10 mm).
    """

    name: ClassVar[str] = "rotational"
    end_reasons: ClassVar[tuple[str, ...]] = ("sweep_exhausted", "force_limit", "search_bound")

    def __init__(
        self,
        *,
        max_yaw: float = math.radians(12.0),
        yaw_growth: float = math.radians(2.0),
        yaw_period_s: float = 1.5,
        sweeps: int = 3,
        centre_gain: float = 0.2,
        centre_speed: float = 3e-3,
        cop_filter_s: float = 0.02,
        press_min_n: float = 2.0,
        yield_torque_nm: float = 0.3,
        yield_hold_s: float = 0.2,
        contact_force_n: float = 7.0,
        force_gain: float = 5e-3,
        max_z_rate: float = 0.01,
        align_axial_n: float = 2.0,
        align_lateral_n: float = 3.0,
        align_hold_s: float = 0.005,
        drop_m: float = 1e-3,
        force_limit_n: float = 60.0,
        axial_bound_m: float = 0.01,
        descent_bound_m: float = 0.05,
        lateral_bound_m: float = 0.01,
    ) -> None:
        self.max_yaw = check_positive(max_yaw, "max_yaw")
        self.yaw_growth = check_positive(yaw_growth, "yaw_growth")
        self.yaw_period_s = check_positive(yaw_period_s, "yaw_period_s")
        self.sweeps = int(check_positive(sweeps, "sweeps"))
        self.centre_gain = check_positive(centre_gain, "centre_gain")
        self.centre_speed = check_positive(centre_speed, "centre_speed")
        self.cop_filter_s = check_positive(cop_filter_s, "cop_filter_s")
        self.press_min_n = check_positive(press_min_n, "press_min_n")
        self.yield_torque_nm = check_positive(yield_torque_nm, "yield_torque_nm")
        self.yield_hold_s = float(yield_hold_s)
        self._set_pressing(contact_force_n, force_gain, max_z_rate, align_axial_n, align_lateral_n,
                           align_hold_s, drop_m, force_limit_n, axial_bound_m, descent_bound_m)  # fmt: skip
        self.lateral_bound_m = check_positive(lateral_bound_m, "lateral_bound_m")
        self._active = False
        self.yaw = 0.0
        self.t0 = self._t_prev = 0.0

    @property
    def duration_s(self) -> float:
        """The longest search: the amplitude's growth to ``max_yaw``, then ``sweeps`` periods (s)."""
        return self.max_yaw / self.yaw_growth + self.sweeps * self.yaw_period_s

    def get_params(self) -> dict[str, Any]:
        return {
            name: getattr(self, name)
            for name in (
                "max_yaw", "yaw_growth", "yaw_period_s", "sweeps", "centre_gain", "centre_speed",
                "cop_filter_s", "press_min_n", "yield_torque_nm", "yield_hold_s",
                "contact_force_n", "force_gain", "max_z_rate",
                "align_axial_n", "align_lateral_n", "align_hold_s", "drop_m", "force_limit_n",
                "axial_bound_m", "descent_bound_m", "lateral_bound_m",
            )
        }  # fmt: skip

    # ---------------------------------------------------------------- run
    def start(self, t: float, position: FloatArray, z_command: float) -> None:
        self._active = True
        self.t0 = self._t_prev = float(t)
        self.center = np.array(position, dtype=np.float64)
        self.xy = self.center[:2].copy()
        self.z_start = float(position[2])
        self.z_set = self.z_set0 = float(z_command)
        self.s_time = 0.0  # sweep time: stops while the forces say the part may be falling
        self.yaw = 0.0
        self.yaw_range = [0.0, 0.0]
        self._phase = 0.0
        self._dir = 1.0
        self._turned_at = -math.inf
        self.yields = 0
        self._wrench = np.zeros(6)
        self._cond_since: float | None = None
        self._offset = np.zeros(2)
        self.reason: str | None = None
        self.last_force = np.zeros(3)
        self.last_torque: FloatArray | None = None

    def step(
        self, t: float, position: FloatArray, force: FloatArray, torque: FloatArray | None = None
    ) -> RecoveryStep:
        """One tick: measured position (3,) (m), force (3,) (N) and torque about the TCP (3,)
        (N m) or ``None`` -> setpoint and yaw (rad, about +z from the orientation at the start)."""
        dt, fx, fy, fz, over = self._tick(t, force)
        self.last_torque = None if torque is None else np.array(torque, dtype=np.float64)
        if over:
            return self._end("force_limit")
        falling = self._low_forces(t, fx, fy, fz)
        if self._dropped_in(t, position):
            self._offset = np.asarray(position[:2], dtype=np.float64) - self.center[:2]
            return self._end(ALIGNED)
        if self._outside(position):
            return self._end("search_bound")
        if not falling:
            self._sweep(dt, 0.0 if self.last_torque is None else float(self.last_torque[2]))
            if self.last_torque is not None:
                self._centre(dt, self.last_force, self.last_torque)
        if self.s_time > self.duration_s:
            return self._end("sweep_exhausted")
        self.z_set = press(self.z_set, fz, self.contact_force_n, self.force_gain,
                           self.max_z_rate, dt)  # fmt: skip
        return RecoveryStep(self._setpoint(), False, None, self.yaw)

    def _sweep(self, dt: float, tau_z: float) -> None:
        self.s_time += dt
        s = self.s_time
        if abs(tau_z) > self.yield_torque_nm and s - self._turned_at >= self.yield_hold_s:
            self._dir = -self._dir  # the part resists the turn: turn back
            self._turned_at = s
            self.yields += 1
        self._phase += self._dir * 2 * math.pi * dt / self.yaw_period_s
        amp = min(self.max_yaw, self.yaw_growth * s)
        self.yaw = amp * math.sin(self._phase)
        self.yaw_range[0] = min(self.yaw_range[0], self.yaw)
        self.yaw_range[1] = max(self.yaw_range[1], self.yaw)

    def _centre(self, dt: float, force: FloatArray, torque: FloatArray) -> None:
        """Move the lateral setpoint against the filtered centre of pressure."""
        a = min(dt / self.cop_filter_s, 1.0)
        w = self._wrench
        w[:3] += a * (force - w[:3])
        w[3:] += a * (torque - w[3:])
        c = centre_of_pressure(w[:3], w[3:], self.press_min_n)
        v = -self.centre_gain * c
        speed = math.hypot(float(v[0]), float(v[1]))
        if speed > self.centre_speed:
            v *= self.centre_speed / speed
        xy = self.xy + v * dt
        d = xy - self.center[:2]
        r = math.hypot(float(d[0]), float(d[1]))
        if r > self.lateral_bound_m:  # the setpoint stays inside the bound
            xy = self.center[:2] + d * (self.lateral_bound_m / r)
        self.xy = xy

    @property
    def radius(self) -> float:
        """Lateral distance of the setpoint from where the search started (m)."""
        d = self.xy - self.center[:2]
        return math.hypot(float(d[0]), float(d[1]))

    def evidence(self) -> dict[str, Any]:
        """The yaw range covered (deg), the lateral travel (m), the last force (N) and torque
        (N m, ``None`` without a torque reading), how often the sweep turned back against a
        resisting part, and the z setpoint's travel (m, + up)."""
        torque = None if self.last_torque is None else np.round(self.last_torque, 3).tolist()
        return {"radius_m": self.radius, "force_n": np.round(self.last_force, 2).tolist(),
                "torque_nm": torque, "yaw_range_deg": [round(math.degrees(v), 1)
                                                       for v in self.yaw_range],
                "yields": self.yields,
                "z_travel_m": round(self.z_set - self.z_set0, 6)}  # fmt: skip

    def describe(self, reason: str) -> str:
        if reason == ALIGNED:
            return (f"rotational search found the hole at yaw {math.degrees(self.yaw):+.1f} deg "
                    f"and {1e3 * math.hypot(*self._offset):.1f} mm after {self.elapsed:.1f} s")  # fmt: skip
        lo, hi = (math.degrees(v) for v in self.yaw_range)
        if reason == "search_bound":
            return (f"rotational search left its travel bound after {self.elapsed:.1f} s (z "
                    f"setpoint {1e3 * (self.z_set - self.z_set0):+.1f} mm from the start, bounds "
                    f"+{1e3 * self.axial_bound_m:.0f}/-{1e3 * self.descent_bound_m:.0f} mm; "
                    f"lateral bound {1e3 * self.lateral_bound_m:.0f} mm): a force bias or an "
                    "obstacle, not the hole")  # fmt: skip
        return (f"rotational search ended ({reason}) after {self.elapsed:.1f} s without finding "
                f"the hole (yaw {lo:+.1f} to {hi:+.1f} deg, {1e3 * self.radius:.1f} mm "
                "from the start)")  # fmt: skip

    def _outside(self, position: FloatArray) -> bool:
        """The travel bound; the measured position may trail the setpoint's bound by 2 mm."""
        return outside_travel(position, self.center, self.z_start, self.z_set - self.z_set0,
                              self.axial_bound_m, self.descent_bound_m,
                              self.lateral_bound_m + 2e-3)  # fmt: skip

    def _setpoint(self) -> FloatArray:
        return np.array([self.xy[0], self.xy[1], self.z_set])

    def _end(self, reason: str) -> RecoveryStep:
        self.reason = reason
        self._active = False
        return RecoveryStep(self._setpoint(), True, reason, self.yaw)
