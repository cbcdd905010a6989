"""Force-guided spiral search under contact (paper §II-E, eq. 11): the first recovery strategy."""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive
from tadmp.core.recovery.base import ALIGNED, PressingSearch, RecoveryStep, outside_travel, press
from tadmp.errors import ConfigError, NotFittedError

__all__ = ["SpiralSearch"]

FloatArray = NDArray[np.float64]


class SpiralSearch(PressingSearch):
    r"""Spiral in the x-y plane around the point where the DMP paused, pressing down on the part.

    .. math::

        x(t) = k t \cos(\omega t), \qquad y(t) = k t \sin(\omega t)      \quad (11)

    with the paper's ``k = 0.2 mm/s``, ``omega = 2 rad/s`` and a radius bounded at 8 mm.
    ``pattern="constant_speed"`` is an Archimedean spiral of the same pitch ``2 pi k / omega``
    travelled at a constant path speed ``speed`` (faster than eq. 11 at small radius).

    The z setpoint holds a downward contact force ``contact_force_n`` by integral force control:
    ``z_set -= force_gain (F_target - F_z) dt``, its rate bounded by ``max_z_rate``.

    Alignment: ``|F_z| < align_axial_n`` and ``|F_xy| < align_lateral_n`` held for ``align_hold_s``
    (a single-sample contact loss where surfaces meet is not enough), confirmed by the tool dropping
    ``drop_m`` below the height where the search started. While the force condition holds the spiral
    stops, so the peg can fall into the hole.

    The search stays within a travel bound from where it started: the z setpoint (from the
    setpoint at the start, which already presses) and the measured height (from the height at the
    start) at most ``axial_bound_m`` up, away from the part, and at most ``descent_bound_m`` down
    (a peg that found the hole may slide down along a wall before its forces settle: the bound
    is deeper than an insertion), and the measured lateral position within ``lateral_bound_m`` of
    the centre (default: ``max_radius`` plus 2 mm). A biased force reading would otherwise let the
    force control climb away from the part, or descend through free space, without limit.

    The search ends with a reason: ``aligned``, ``radius_exhausted``, ``force_limit`` (``|F|`` over
    ``force_limit_n``), ``search_bound`` (the travel bound) or ``timeout`` (``timeout_s``; default:
    the time to reach the maximum radius plus 5 s).
    """

    name: ClassVar[str] = "spiral"
    end_reasons: ClassVar[tuple[str, ...]] = (
        "radius_exhausted", "force_limit", "search_bound", "timeout",
    )  # fmt: skip
    compiled: ClassVar[bool] = True  # tadmp.core.tick._spiral_step

    def __init__(
        self,
        *,
        k: float = 2e-4,
        omega: float = 2.0,
        max_radius: float = 8e-3,
        pattern: str = "paper",
        speed: float = 4e-3,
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
        lateral_bound_m: float | None = None,
        timeout_s: float | None = None,
    ) -> None:
        self.k = check_positive(k, "k")
        self.omega = check_positive(omega, "omega")
        self.max_radius = check_positive(max_radius, "max_radius")
        if pattern not in ("paper", "constant_speed"):
            raise ConfigError(f"pattern must be 'paper' or 'constant_speed', got {pattern!r}")
        self.pattern = pattern
        self.speed = check_positive(speed, "speed")
        self._set_pressing(contact_force_n, force_gain, max_z_rate, align_axial_n, align_lateral_n,
                           align_hold_s, drop_m, force_limit_n, axial_bound_m, descent_bound_m)  # fmt: skip
        if lateral_bound_m is None:
            lateral_bound_m = self.max_radius + 2e-3
        self.lateral_bound_m = check_positive(lateral_bound_m, "lateral_bound_m")
        if timeout_s is None:
            # time to reach the maximum radius, plus 5 s
            if pattern == "paper":
                timeout_s = self.max_radius / self.k + 5.0
            else:
                timeout_s = math.pi * self.max_radius**2 / self.pitch / self.speed + 5.0
        self.timeout_s = check_positive(timeout_s, "timeout_s")
        self._active = False

    @property
    def pitch(self) -> float:
        """Radial distance between turns (m)."""
        return 2 * math.pi * self.k / self.omega

    def get_params(self) -> dict[str, Any]:
        return {
            name: getattr(self, name)
            for name in (
                "k", "omega", "max_radius", "pattern", "speed", "contact_force_n", "force_gain",
                "max_z_rate", "align_axial_n", "align_lateral_n", "align_hold_s", "drop_m",
                "force_limit_n", "axial_bound_m", "descent_bound_m", "lateral_bound_m", "timeout_s",
            )
        }  # fmt: skip

    # ---------------------------------------------------------------- run
    def start(self, t: float, center: FloatArray, z_command: float) -> None:
        """Begin at time ``t`` (s) around ``center`` (3,) (measured position, m).

        ``z_command`` is the last z setpoint sent, so the z setpoint continues without a jump.
        """
        self._active = True
        self.t0 = float(t)
        self._t_prev = float(t)
        self.center = np.array(center, dtype=np.float64)
        self.z_start = float(center[2])
        self.z_set = float(z_command)
        self.z_set0 = self.z_set
        self.s_time = 0.0  # spiral time of eq. 11, stops while aligned-looking
        self.theta = 0.0
        self.radius = 0.0
        self._cond_since: float | None = None
        self.reason: str | None = None
        self._offset = np.zeros(2)
        self.last_force = np.zeros(3)

    def get_state(self) -> dict[str, Any]:
        """The online state of the running search (for a compiled tick to carry on)."""
        if not self._active:
            raise NotFittedError("call start() before get_state()")
        return {"t0": self.t0, "t_prev": self._t_prev, "center": self.center.copy(),
                "z_start": self.z_start, "z_set": self.z_set, "z_set0": self.z_set0,
                "s_time": self.s_time,
                "theta": self.theta, "radius": self.radius, "cond_since": self._cond_since,
                "last_force": self.last_force.copy()}  # fmt: skip

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from a state :meth:`get_state` gave (and a compiled tick advanced)."""
        self.t0 = float(state["t0"])
        self._t_prev = float(state["t_prev"])
        self.center = np.array(state["center"], dtype=np.float64)
        self.z_start = float(state["z_start"])
        self.z_set = float(state["z_set"])
        self.z_set0 = float(state["z_set0"])
        self.s_time = float(state["s_time"])
        self.theta = float(state["theta"])
        self.radius = float(state["radius"])
        cond = state["cond_since"]
        self._cond_since = None if cond is None else float(cond)
        self.last_force = np.array(state["last_force"], dtype=np.float64)

    def evidence(self) -> dict[str, Any]:
        """The radius reached (m), the last force (N, rounded to 0.01 N) and the z setpoint's
        travel from where the search started (m, + up)."""
        return {"radius_m": self.radius, "force_n": np.round(self.last_force, 2).tolist(),
                "z_travel_m": round(self.z_set - self.z_set0, 6)}  # fmt: skip

    def describe(self, reason: str) -> str:
        if reason == ALIGNED:
            return (f"spiral search found the hole at r = {1e3 * math.hypot(*self._offset):.1f} mm "
                    f"after {self.elapsed:.1f} s")  # fmt: skip
        if reason == "search_bound":
            return (f"spiral search left its travel bound after {self.elapsed:.1f} s (z setpoint "
                    f"{1e3 * (self.z_set - self.z_set0):+.1f} mm from the start, bounds "
                    f"+{1e3 * self.axial_bound_m:.0f}/-{1e3 * self.descent_bound_m:.0f} mm; "
                    "lateral bound "
                    f"{1e3 * self.lateral_bound_m:.0f} mm): a force bias or an obstacle, not "
                    "the hole")  # fmt: skip
        return (f"spiral search ended ({reason}) after {self.elapsed:.1f} s at r = "
                f"{1e3 * self.radius:.1f} mm without finding the hole")  # fmt: skip

    def _advance(self, dt: float) -> None:
        if self.pattern == "paper":
            self.s_time += dt
            self.theta = self.omega * self.s_time
            self.radius = self.k * self.s_time
        else:
            b = self.k / self.omega
            self.theta += self.speed * dt / math.hypot(b * self.theta, b)
            self.radius = b * self.theta

    def step(
        self, t: float, position: FloatArray, force: FloatArray, torque: FloatArray | None = None
    ) -> RecoveryStep:
        """One tick: measured position (3,) (m) and force (3,) (N) -> setpoint (the torque is
        not used)."""
        dt, fx, fy, fz, over = self._tick(t, force)
        if over:
            return self._end("force_limit")
        self._low_forces(t, fx, fy, fz)
        if self._dropped_in(t, position):
            self._offset = np.asarray(position[:2], dtype=np.float64) - self.center[:2]
            return self._end(ALIGNED)
        if self._outside(position):
            return self._end("search_bound")
        if self._cond_since is None:
            self._advance(dt)
        if self.radius > self.max_radius:
            return self._end("radius_exhausted")
        if self.elapsed > self.timeout_s:
            return self._end("timeout")
        self.z_set = press(self.z_set, fz, self.contact_force_n, self.force_gain,
                           self.max_z_rate, dt)  # fmt: skip
        return RecoveryStep(self._setpoint(), False, None)

    def _outside(self, position: FloatArray) -> bool:
        """The z setpoint or the measured position has left the travel bound."""
        return outside_travel(position, self.center, self.z_start, self.z_set - self.z_set0,
                              self.axial_bound_m, self.descent_bound_m, self.lateral_bound_m)  # fmt: skip

    def _setpoint(self) -> FloatArray:
        return np.array(
            [
                self.center[0] + self.radius * math.cos(self.theta),
                self.center[1] + self.radius * math.sin(self.theta),
                self.z_set,
            ]
        )

    def _end(self, reason: str) -> RecoveryStep:
        self.reason = reason
        self._active = False
        return RecoveryStep(self._setpoint(), True, reason)
