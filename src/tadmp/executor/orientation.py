"""The orientation commander: the learnt orientation, turned about +z by a search's yaw and
tilted about x and y by a search's tilt.

With a model that has an orientation part, the command follows the orientation DMP on the
position DMP's clock (:class:`~tadmp.core.orientation_plan.OrientationPlan`); without one it holds
the first observed orientation. A rotational search turns either about +z, a tilt search tilts it
about the horizontal axes, each at most ``max_angular_speed`` a tick, and the turn stays where
the search left it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from tadmp.core.orientation_plan import PARAMS, OrientationPlan
from tadmp.core.rotation import multiply_one, search_turn
from tadmp.errors import DataError

__all__ = ["OrientationCommander"]

FloatArray = NDArray[np.float64]

_PAR_YAW_RATE, _PAR_MOVING = PARAMS.index("yaw_rate"), PARAMS.index("moving")
_PAR_MAX_ANGLE, _PAR_MIN_DT = PARAMS.index("max_angle"), PARAMS.index("min_dt")
_PAR_TILT_RATE = PARAMS.index("tilt_rate_x")


def _frozen(a: FloatArray) -> FloatArray:
    """``a``, read-only: commands share it, and a new array replaces it when it changes."""
    a.flags.writeable = False
    return a


STILL = _frozen(np.zeros(3))
"""The angular velocity of a command that does not turn."""


class OrientationCommander:
    """The commanded orientation (x, y, z, w) and angular velocity (rad/s) of one execution.

    Parameters
    ----------
    plan : OrientationPlan or None
        The learnt orientation (``None``: hold the first observed one).
    goal_orientation : ndarray, shape (4,), optional
        This execution's goal orientation, for the plan.
    max_yaw_step : float
        The largest turn (rad) per nominal tick.
    kernel : callable, optional
        The compiled :func:`tadmp.core.kernels.orientation_command` (the fused path), else the
        plan's numpy reference.
    """

    def __init__(
        self,
        plan: OrientationPlan | None,
        goal_orientation: FloatArray | None,
        *,
        max_yaw_step: float,
        dt_nominal: float,
        kernel: Callable[..., None] | None = None,
    ) -> None:
        self.plan = plan
        self._goal_q = goal_orientation
        self.max_yaw_step = max_yaw_step
        self._kernel = kernel
        if plan is not None:
            plan.params[_PAR_MAX_ANGLE] = max_yaw_step
            plan.params[_PAR_MIN_DT] = dt_nominal
        self.q0: FloatArray | None = None
        """The first observed orientation (4,), once there is one."""
        self.q_cmd: FloatArray | None = None
        """The commanded orientation (4,) (read-only), ``None`` until the observations carry one."""
        self.w_cmd: FloatArray = STILL
        """The commanded angular velocity (3,) (rad/s, read-only)."""
        self._o = np.zeros(7)  # the plan's command: orientation (4,), angular velocity (3,)
        self.yaw = 0.0
        """The commanded yaw (rad) about +z from the first observed orientation."""
        self._yaw_search0 = 0.0  # the commanded yaw when the running search started
        self._yaw_target = 0.0
        self._yaw_rate = 0.0
        self.tilt = np.zeros(2)
        """The commanded tilt (rad): the rotation vector's components about world x and y."""
        self._tilt_search0 = np.zeros(2)
        self._tilt_target = np.zeros(2)
        self._tilt_rate = np.zeros(2)
        self.yaw_trace: list[tuple[float, float]] = []
        """(t, commanded yaw (rad)) at the start and at every change of the commanded yaw."""

    @property
    def active(self) -> bool:
        """The commands carry an orientation (the first observation had one)."""
        return self.q0 is not None

    def begin(self, t: float, q: FloatArray) -> None:
        """The first observed orientation ``q`` (4,) at ``t`` (s): a finite unit quaternion."""
        q = np.asarray(q, dtype=np.float64)
        n = float(np.linalg.norm(q))
        if not (np.isfinite(q).all() and n > 0.5):
            raise DataError(f"the first observation's orientation must be a finite unit "
                            f"quaternion (x, y, z, w), got {q.tolist()}")  # fmt: skip
        self.q0 = q / n
        self.q_cmd = _frozen(self.q0.copy())
        self._o[:4] = self.q0
        if self.plan is not None:
            self.plan.start(self.q0, self._goal_q)
        self.yaw_trace.append((t, 0.0))

    def start_search(self) -> None:
        """A search starts: its yaws and tilts are relative to those commanded now."""
        self._yaw_search0 = self.yaw
        self._tilt_search0 = self.tilt.copy()

    def aim(self, search_yaw: float, search_tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        """The running search asks for ``search_yaw`` (rad) and ``search_tilt`` (rad, about x
        and y) from where it started."""
        self._yaw_target = self._yaw_search0 + search_yaw
        self._tilt_target = self._tilt_search0 + search_tilt

    def turn(self, t: float, dt_v: float, searching: bool, moving: bool, time: float) -> None:
        """One tick of ``dt_v`` (s): move the yaw towards the search's (bounded by
        ``max_yaw_step``; it holds where the search left it, and on an abort), then turn the
        first observed orientation, or the plan's at phase time ``time`` (s; ``moving``: the
        phase runs), by it."""
        plan = self.plan
        if not searching:
            self._yaw_rate = 0.0
            self._tilt_rate[:] = 0.0
        else:
            step = min(max(self._yaw_target - self.yaw, -self.max_yaw_step), self.max_yaw_step)
            self._yaw_rate = step / dt_v
            if step != 0.0:
                self.yaw += step
                self.yaw_trace.append((t, self.yaw))
            tilted = self._tilt_step(dt_v)
            if step != 0.0 or tilted:
                tilt = (float(self.tilt[0]), float(self.tilt[1]))
                if plan is None:
                    turn = search_turn(self.yaw, tilt)
                    self.q_cmd = _frozen(multiply_one(turn, self.q0))  # type: ignore[arg-type]
                else:
                    plan.set_yaw(self.yaw, tilt)
        if plan is not None:
            self._orient(plan, time, dt_v, moving)
        elif self._yaw_rate == 0.0 and not self._tilt_rate.any():
            self.w_cmd = STILL
        else:
            w = np.array([self._tilt_rate[0], self._tilt_rate[1], self._yaw_rate])
            self.w_cmd = _frozen(w)

    def _tilt_step(self, dt_v: float) -> bool:
        """Move the tilt towards the search's, at most ``max_yaw_step`` (rad) a tick; whether
        it moved."""
        d = self._tilt_target - self.tilt
        n = float(np.hypot(d[0], d[1]))
        if n == 0.0:
            self._tilt_rate[:] = 0.0
            return False
        if n > self.max_yaw_step:
            d = d * (self.max_yaw_step / n)
        self.tilt = self.tilt + d
        self._tilt_rate[:] = d / dt_v
        return True

    def _orient(self, plan: OrientationPlan, time: float, dt_v: float, moving: bool) -> None:
        """The plan's command at phase time ``time`` (s), within one bounded step of the last."""
        if self._kernel is not None:
            par = plan.params
            par[_PAR_YAW_RATE], par[_PAR_MOVING] = self._yaw_rate, float(moving)
            par[_PAR_TILT_RATE : _PAR_TILT_RATE + 2] = self._tilt_rate
            self._kernel(plan.table, par, time, dt_v, self._o, self._o, -1)
        else:
            q, w = plan.command(time, self._o[:4], yaw_rate=self._yaw_rate,
                                max_angle=self.max_yaw_step, dt=dt_v, moving=moving,
                                tilt_rate=(float(self._tilt_rate[0]),
                                           float(self._tilt_rate[1])))  # fmt: skip
            self._o[:4], self._o[4:] = q, w
        o = self._o.copy()
        self.q_cmd, self.w_cmd = o[:4], o[4:]

    # ------------------------------------------------------------ the fused tick
    def pack(self) -> None:
        """The fused tick takes over: its DMP ticks turn with the phase, at no yaw rate."""
        if self.plan is not None:
            self.plan.params[_PAR_YAW_RATE] = 0.0
            self.plan.params[_PAR_TILT_RATE : _PAR_TILT_RATE + 2] = 0.0
            self.plan.params[_PAR_MOVING] = 1.0

    def fused_command(self, time: float, dt: float, row: FloatArray, at: int) -> None:
        """A fused DMP tick's command at phase time ``time`` (s), by the compiled kernel; with
        ``at >= 0`` it goes to ``row[at:at + 7]`` too."""
        plan, kernel = self.plan, self._kernel
        if plan is None or kernel is None:
            raise RuntimeError("a fused orientation command needs a plan and the compiled kernel")
        kernel(plan.table, plan.params, time, dt, self._o, row, at)
        o = self._o.copy()
        self.q_cmd, self.w_cmd = o[:4], o[4:]
