"""Tilt search: free a part wedged in the hole by a tilted grasp, by tilting the tool the way the
walls turn it. The third recovery strategy.

A square peg held tilted in the gripper enters the hole's mouth, but deeper the two walls meet it
at two points, on opposite sides and at different heights (the classical two-point contact of
part mating): the part wedges short of its depth. The walls turn the part towards the hole's
axis, so the wrench about the TCP (the part's tip) has a moment about the horizontal axes
``tau_xy``, and the controller's own lateral pull, which the wedge holds off, shows as a side
force ``F_xy`` against the lean. The search yields to them, as a compliant wrist would: it tilts
the tool about the TCP (the tip stays where it is) along the moment,

.. math::

    \\dot{\\theta} = \\omega_{tilt} \\, \\frac{\\tau_{xy}}{|\\tau_{xy}|}
    \\quad (|\\tau_{xy}| \\ge \\text{yield\\_torque\\_nm}), \\qquad |\\theta| \\le \\text{max\\_tilt}

where ``theta`` (2,) is the tilt's rotation vector about world x and y from the orientation at
the search's start. Without a torque reading it tilts along ``z x F_xy`` while ``|F_xy| >=
side_force_n`` instead. While the moment (or the side force) stays under its threshold the tilt
holds. The z setpoint stays under the spiral's integral force control (the part stays pressed,
at ``contact_force_n``), and the lateral setpoint holds where the search started.

The search ends with ``aligned`` once the tool has gone ``drop_m`` below where it started with
the moment (or the side force) under its threshold, both for ``align_hold_s`` (the part
straightened and slid on down the hole), ``force_limit`` (``|F|`` over ``force_limit_n``),
``search_bound`` (the travel bound, as the spiral's) or ``timeout`` (``timeout_s`` without the
drop). The tilt found is kept: the DMP resumes with it.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive
from tadmp.core.recovery.base import ALIGNED, PressingSearch, RecoveryStep, outside_travel, press

__all__ = ["TiltSearch"]

FloatArray = NDArray[np.float64]


class TiltSearch(PressingSearch):
    """Tilt the tool the way the walls turn a wedged part; see the module docstring.

    Parameters (SI units, angles in rad)
    ----------
    max_tilt : float
        Largest tilt from the orientation at the start (8 deg).
    tilt_rate : float
        Rate of the tilt while the moment (or the side force) lasts (rad/s).
    yield_torque_nm : float
        Moment ``|tau_xy|`` (N m) under which the tilt holds.
    side_force_n : float
        Without a torque reading: side force ``|F_xy|`` (N) under which the tilt holds.
    force_filter_s : float
        Time constant of the low-pass filter on the moment and the side force (s).
    timeout_s : float
        Search time without the drop before ``timeout`` (s).
    contact_force_n, force_gain, max_z_rate, drop_m, align_hold_s, force_limit_n,
    axial_bound_m, descent_bound_m, lateral_bound_m :
        As :class:`~tadmp.core.recovery.SpiralSearch`'s; ``align_hold_s`` is how long the tool
        stays ``drop_m`` down before the search ends ``aligned``.
    """

    name: ClassVar[str] = "tilt"
    end_reasons: ClassVar[tuple[str, ...]] = ("timeout", "force_limit", "search_bound")

    def __init__(
        self,
        *,
        max_tilt: float = math.radians(8.0),
        tilt_rate: float = math.radians(2.0),
        yield_torque_nm: float = 0.05,
        side_force_n: float = 0.5,
        force_filter_s: float = 0.05,
        timeout_s: float = 10.0,
        contact_force_n: float = 5.0,
        force_gain: float = 5e-3,
        max_z_rate: float = 0.01,
        drop_m: float = 1.5e-3,
        align_hold_s: float = 0.1,
        force_limit_n: float = 60.0,
        axial_bound_m: float = 0.01,
        descent_bound_m: float = 0.03,
        lateral_bound_m: float = 0.005,
    ) -> None:
        self.max_tilt = check_positive(max_tilt, "max_tilt")
        self.tilt_rate = check_positive(tilt_rate, "tilt_rate")
        self.yield_torque_nm = check_positive(yield_torque_nm, "yield_torque_nm")
        self.side_force_n = check_positive(side_force_n, "side_force_n")
        self.force_filter_s = check_positive(force_filter_s, "force_filter_s")
        self.timeout_s = check_positive(timeout_s, "timeout_s")
        # the pressing's alignment thresholds are unused: the drop alone says the part went on
        self._set_pressing(contact_force_n, force_gain, max_z_rate, 1.0, 1.0, align_hold_s,
                           drop_m, force_limit_n, axial_bound_m, descent_bound_m)  # fmt: skip
        self.lateral_bound_m = check_positive(lateral_bound_m, "lateral_bound_m")
        self._active = False
        self.tilt = np.zeros(2)
        self.t0 = self._t_prev = 0.0

    def get_params(self) -> dict[str, Any]:
        return {
            name: getattr(self, name)
            for name in (
                "max_tilt", "tilt_rate", "yield_torque_nm", "side_force_n", "force_filter_s", "timeout_s",
                "contact_force_n", "force_gain", "max_z_rate", "drop_m", "align_hold_s",
                "force_limit_n", "axial_bound_m", "descent_bound_m", "lateral_bound_m",
            )
        }  # fmt: skip

    # ---------------------------------------------------------------- run
    def start(self, t: float, position: FloatArray, z_command: float) -> None:
        self._active = True
        self.t0 = self._t_prev = float(t)
        self.center = np.array(position, dtype=np.float64)
        self.z_start = float(position[2])
        self.z_set = self.z_set0 = float(z_command)
        self.tilt = np.zeros(2)
        self._turn = np.zeros(2)  # the filtered moment (N m), or z x F_xy (N) without a torque
        self._cond_since: float | None = None  # since when the part has been drop_m down, free
        self._offset = np.zeros(2)
        self.reason: str | None = None
        self.last_force = np.zeros(3)

    def step(
        self, t: float, position: FloatArray, force: FloatArray, torque: FloatArray | None = None
    ) -> RecoveryStep:
        """One tick: measured position (3,) (m), force (3,) (N) and torque about the TCP (3,)
        (N m) or ``None`` -> setpoint and tilt (rad, about world x and y from the orientation at
        the start)."""
        dt, fx, fy, fz, over = self._tick(t, force)
        if over:
            return self._end("force_limit")
        free = self._yield(dt, fx, fy, torque)
        if free and float(position[2]) < self.z_start - self.drop_m:
            if self._cond_since is None:
                self._cond_since = float(t)
            if float(t) - self._cond_since >= self.align_hold_s:
                self._offset = np.asarray(position[:2], dtype=np.float64) - self.center[:2]
                return self._end(ALIGNED)
        else:
            self._cond_since = None
        if self._outside(position):
            return self._end("search_bound")
        if self.elapsed > self.timeout_s:
            return self._end("timeout")
        self.z_set = press(self.z_set, fz, self.contact_force_n, self.force_gain,
                           self.max_z_rate, dt)  # fmt: skip
        return self._step(False, None)

    def _yield(self, dt: float, fx: float, fy: float, torque: FloatArray | None) -> bool:
        """Filter the moment about x and y (without a torque: ``z x F_xy``) and tilt along it
        while it is over its threshold, within ``max_tilt``; whether it is under (the part is
        free of the walls' turn)."""
        if torque is None:
            cx, cy, limit = -fy, fx, self.side_force_n
        else:
            cx, cy, limit = float(torque[0]), float(torque[1]), self.yield_torque_nm
        a = min(dt / self.force_filter_s, 1.0)
        turn = self._turn
        turn[0] += a * (cx - turn[0])
        turn[1] += a * (cy - turn[1])
        s = math.hypot(float(turn[0]), float(turn[1]))
        if s < limit:
            return True
        tilt = self.tilt + (self.tilt_rate * dt / s) * turn
        n = math.hypot(float(tilt[0]), float(tilt[1]))
        if n > self.max_tilt:
            tilt *= self.max_tilt / n
        self.tilt = tilt
        return False

    @property
    def tilt_deg(self) -> float:
        """The tilt's angle from the orientation at the start (deg)."""
        return math.degrees(math.hypot(float(self.tilt[0]), float(self.tilt[1])))

    def evidence(self) -> dict[str, Any]:
        """The tilt reached (deg, about world x and y), the last force (N), the lateral travel
        (m, 0: the search holds it) and the z setpoint's travel (m, + up)."""
        return {"radius_m": 0.0, "force_n": np.round(self.last_force, 2).tolist(),
                "tilt_deg": [round(math.degrees(float(v)), 2) for v in self.tilt],
                "z_travel_m": round(self.z_set - self.z_set0, 6)}  # fmt: skip

    def describe(self, reason: str) -> str:
        rx, ry = (math.degrees(float(v)) for v in self.tilt)
        if reason == ALIGNED:
            return (f"tilt search freed the part at a tilt of {self.tilt_deg:.1f} deg (about x "
                    f"{rx:+.1f}, y {ry:+.1f} deg) after {self.elapsed:.1f} s")  # fmt: skip
        if reason == "search_bound":
            return (f"tilt search left its travel bound after {self.elapsed:.1f} s (z setpoint "
                    f"{1e3 * (self.z_set - self.z_set0):+.1f} mm from the start, bounds "
                    f"+{1e3 * self.axial_bound_m:.0f}/-{1e3 * self.descent_bound_m:.0f} mm; "
                    f"lateral bound {1e3 * self.lateral_bound_m:.0f} mm)")  # fmt: skip
        return (f"tilt search ended ({reason}) after {self.elapsed:.1f} s without freeing the "
                f"part (tilt {self.tilt_deg:.1f} deg: about x {rx:+.1f}, y {ry:+.1f} deg)")  # fmt: skip

    def _outside(self, position: FloatArray) -> bool:
        return outside_travel(position, self.center, self.z_start, self.z_set - self.z_set0,
                              self.axial_bound_m, self.descent_bound_m,
                              self.lateral_bound_m)  # fmt: skip

    def _step(self, done: bool, reason: str | None) -> RecoveryStep:
        setpoint = np.array([self.center[0], self.center[1], self.z_set])
        return RecoveryStep(setpoint, done, reason, 0.0, (float(self.tilt[0]), float(self.tilt[1])))

    def _end(self, reason: str) -> RecoveryStep:
        self.reason = reason
        self._active = False
        return self._step(True, reason)
