"""Position and orientation on one phase: the Cartesian DMP.

The orientation is learnt in the tangent space of the goal orientation: the rotation vector

.. math::

    r(t) = 2 \\log\\left(q(t) \\, q_g^{-1}\\right) \\in \\mathbb{R}^3, \\qquad
    q(t) = \\exp\\left(\\tfrac{1}{2} r(t)\\right) q_g

(the log map of ``q * q_goal^-1``, as in Ude et al. 2014, "Orientation in Cartesian space dynamic
movement primitives"), which is 0 at the goal. Each component of ``r`` is one more transformation
system of eq. (1) with goal 0 and the paper's forcing term (eq. 2, no amplitude factor). Position
and ``r`` are the dimensions of **one** :class:`~tadmp.core.dmp.DMP`, so one canonical phase (eq. 3)
drives both: the two parts cannot run on different clocks, whatever ``tau`` (the desynchronisation
of movement_primitives PR #76 has no place to happen).

A new goal orientation changes the tangent frame: the rollout starts from ``r0 = 2 log(q0 qg^-1)``
for that goal and the spring of eq. (1) brings ``r`` to 0, so the orientation settles on the new
goal with the demonstrated shape added. Rotations are taken the short way round: the
demonstration and the start must be within 180 deg of their goal.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_float_array
from tadmp.config import LEARN
from tadmp.core.dmp import DMP, Rollout
from tadmp.core.rotation import (
    conjugate,
    continuous,
    first_non_unit,
    from_rotation_vector,
    multiply,
    to_rotation_vector,
)
from tadmp.errors import DataError

__all__ = ["CartesianDMP", "from_tangent", "left_jacobian", "tangent"]

FloatArray = NDArray[np.float64]


def _unit_quaternions(q: Any, name: str, n: int | None) -> FloatArray:
    arr = as_float_array(q, name, (n, 4) if n is not None else (4,))
    rows = np.atleast_2d(arr)
    bad = first_non_unit(rows)
    if bad is not None:
        raise DataError(f"{name}: row {bad} is not a unit quaternion x, y, z, w "
                        f"(norm {np.linalg.norm(rows[bad]):.4g})")  # fmt: skip
    out = continuous(rows)
    return out if arr.ndim == 2 else out[0]


def tangent(q: FloatArray, goal: FloatArray) -> FloatArray:
    """``r = 2 log(q goal^-1)`` (..., 3) (rad) of quaternions ``q`` (..., 4) at ``goal`` (4,)."""
    return to_rotation_vector(multiply(q, conjugate(np.asarray(goal, dtype=np.float64))))


def from_tangent(r: FloatArray, goal: FloatArray) -> FloatArray:
    """The quaternions (..., 4) (x, y, z, w) of rotation vectors ``r`` (..., 3) at ``goal``."""
    return multiply(from_rotation_vector(r), goal)


def left_jacobian(r: FloatArray) -> FloatArray:
    """The left Jacobian (..., 3, 3) of SO(3) at rotation vectors ``r`` (..., 3): the angular
    velocity (world frame) of ``exp(r) q_g`` is ``J(r) dr/dt`` for a constant ``q_g``.

    ``J = I + (1 - cos a)/a^2 [r]x + (a - sin a)/a^3 [r]x^2`` with ``a = |r|`` (series near 0).
    Tested against finite differences of the quaternions.
    """
    r = np.asarray(r, dtype=np.float64)
    a = np.linalg.norm(r, axis=-1)[..., None, None]
    K = np.zeros((*r.shape[:-1], 3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -r[..., 2], r[..., 1], -r[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = r[..., 2], -r[..., 1], r[..., 0]
    small = a < 1e-6
    a_safe = np.where(small, 1.0, a)
    c1 = np.where(small, 0.5 - a**2 / 24.0, (1 - np.cos(a_safe)) / a_safe**2)
    c2 = np.where(small, 1.0 / 6.0 - a**2 / 120.0, (a_safe - np.sin(a_safe)) / a_safe**3)
    return np.eye(3) + c1 * K + c2 * (K @ K)


class CartesianDMP:
    """A position DMP per axis and an orientation DMP in the goal's tangent space, on one phase.

    Parameters are those of :class:`~tadmp.core.dmp.DMP` (they apply to both parts). After
    :meth:`fit`: ``dmp`` (the 6-D DMP: x, y, z, r_x, r_y, r_z), ``start_orientation_`` and
    ``goal_orientation_`` (4,).
    """

    def __init__(self, **dmp_params: Any) -> None:
        self.dmp = DMP(**{"n_basis": LEARN.n_basis, **dmp_params})

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        t: FloatArray,
        position: FloatArray,
        orientation: FloatArray,
        *,
        goal: FloatArray | None = None,
        goal_orientation: FloatArray | None = None,
    ) -> CartesianDMP:
        """Learn from a demonstration: times (n,) (s), positions (n, 3) (m), orientations (n, 4)
        (x, y, z, w; signs may flip between samples). Goals default to the last sample."""
        t = as_float_array(t, "t", (None,))
        n = t.shape[0]
        p = as_float_array(position, "position", (n, 3))
        q = _unit_quaternions(orientation, "orientation", n)
        qg = (
            q[-1]
            if goal_orientation is None
            else _unit_quaternions(goal_orientation, "goal_orientation", None)
        )
        if float(q[-1] @ qg) < 0:  # the goal on the demonstration's side of the double cover
            qg = -qg
        r = tangent(q, qg)
        if float(np.max(np.linalg.norm(r, axis=1))) > np.pi - 1e-3:
            raise DataError("the demonstration turns 180 deg or more away from its goal "
                            "orientation: the tangent space cannot hold it")  # fmt: skip
        g = p[-1] if goal is None else as_float_array(goal, "goal", (3,))
        self.dmp.fit(t, np.hstack([p, r]), goal=np.concatenate([g, np.zeros(3)]))
        self.start_orientation_ = q[0].copy()
        self.goal_orientation_ = qg.copy()
        self._fit_t, self._fit_orientation = t - t[0], q
        return self

    @property
    def duration_(self) -> float:
        return self.dmp.duration_

    def position_dmp(self) -> DMP:
        """The position part alone: a 3-D :class:`~tadmp.core.dmp.DMP` with the first three
        dimensions' weights, start and goal (each dimension is fit on its own, so it equals a DMP
        fit on the positions alone)."""
        arrays = self.dmp.fitted_arrays()
        part = {k: (v[:3] if k in ("weights", "start", "goal") else v) for k, v in arrays.items()}
        return DMP.from_arrays(dict(self.dmp.get_params()), part)

    def orientation_rmse_deg(self) -> float:
        """RMSE (deg) of the rollout's orientation against the demonstration it was fit on
        (kept as the fit's ``_fit_orientation``; ``nan`` for a loaded model)."""
        q = getattr(self, "_fit_orientation", None)
        if q is None:
            return float("nan")
        ro, orientation = self._rollout()  # at the demonstration's mean sample period
        h = float(ro.t[1] - ro.t[0])
        at = np.clip(np.rint(self._fit_t / h).astype(np.int64), 0, len(ro.t) - 1)  # nearest sample
        err = np.linalg.norm(to_rotation_vector(multiply(orientation[at], conjugate(q))), axis=1)
        return float(np.degrees(np.sqrt(np.mean(err**2))))

    # ---------------------------------------------------------- persistence
    def get_params(self) -> dict[str, Any]:
        """Constructor parameters (those of its DMP; JSON-serialisable)."""
        return self.dmp.get_params()

    def fitted_arrays(self) -> dict[str, FloatArray]:
        """The fitted state as arrays, for the model file."""
        out = {f"dmp.{k}": v for k, v in self.dmp.fitted_arrays().items()}
        out["start_orientation"] = self.start_orientation_
        out["goal_orientation"] = self.goal_orientation_
        return out

    @classmethod
    def from_arrays(cls, params: dict[str, Any], arrays: dict[str, FloatArray]) -> CartesianDMP:
        """Rebuild a fitted Cartesian DMP from :meth:`get_params` and :meth:`fitted_arrays`."""
        out = cls(**params)
        sub = {k.split(".", 1)[1]: v for k, v in arrays.items() if k.startswith("dmp.")}
        out.dmp = DMP.from_arrays(params, sub)
        if out.dmp.n_dims_ != 6:
            raise DataError(f"a Cartesian DMP has 6 dimensions, this one {out.dmp.n_dims_}")
        out.start_orientation_ = _unit_quaternions(
            arrays["start_orientation"], "start_orientation", None
        )
        out.goal_orientation_ = _unit_quaternions(
            arrays["goal_orientation"], "goal_orientation", None
        )
        return out

    # -------------------------------------------------------------- rollout
    def _ends(
        self,
        start: FloatArray | None,
        goal: FloatArray | None,
        start_orientation: FloatArray | None,
        goal_orientation: FloatArray | None,
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        d = self.dmp
        p0 = d.start_[:3] if start is None else as_float_array(start, "start", (3,))
        g = d.goal_[:3] if goal is None else as_float_array(goal, "goal", (3,))
        qg = (self.goal_orientation_ if goal_orientation is None
              else _unit_quaternions(goal_orientation, "goal_orientation", None))  # fmt: skip
        if start_orientation is None:  # the demonstrated start, in the (new) goal's tangent space
            r0 = tangent(self.start_orientation_, qg)
        else:
            r0 = tangent(_unit_quaternions(start_orientation, "start_orientation", None), qg)
        return np.concatenate([p0, r0]), np.concatenate([g, np.zeros(3)]), qg

    def rollout(
        self,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        start_orientation: FloatArray | None = None,
        goal_orientation: FloatArray | None = None,
        tau: float | None = None,
        dt: float | None = None,
        extra_time: float = 0.0,
    ) -> Rollout:
        """Integrate open loop; the :class:`~tadmp.core.dmp.Rollout` of the position (n, 3) with
        ``orientation`` (n, 4; x, y, z, w) and ``angular_velocity`` (n, 3; rad/s, world frame)."""
        return self._rollout(start, goal, start_orientation, goal_orientation, tau, dt,
                             extra_time)[0]  # fmt: skip

    def _rollout(
        self,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        start_orientation: FloatArray | None = None,
        goal_orientation: FloatArray | None = None,
        tau: float | None = None,
        dt: float | None = None,
        extra_time: float = 0.0,
    ) -> tuple[Rollout, FloatArray]:
        """:meth:`rollout`, and its orientation (n, 4) apart (typed: never ``None``)."""
        x0, g, qg = self._ends(start, goal, start_orientation, goal_orientation)
        ro = self.dmp.rollout(start=x0, goal=g, tau=tau, dt=dt, extra_time=extra_time)
        self._qg = qg
        r, rd = ro.position[:, 3:], ro.velocity[:, 3:]
        orientation = continuous(from_tangent(r, qg))
        omega = np.einsum("nij,nj->ni", left_jacobian(r), rd)
        out = Rollout(ro.t, ro.position[:, :3], ro.velocity[:, :3], ro.acceleration[:, :3],
                      orientation=orientation, angular_velocity=omega)  # fmt: skip
        return out, orientation

    # --------------------------------------------------------------- online
    def reset(
        self,
        start: FloatArray | None = None,
        goal: FloatArray | None = None,
        start_orientation: FloatArray | None = None,
        goal_orientation: FloatArray | None = None,
        tau: float | None = None,
    ) -> None:
        """Start an online execution at rest at the start pose, towards the goal pose."""
        x0, g, qg = self._ends(start, goal, start_orientation, goal_orientation)
        self.dmp.reset(start=x0, goal=g, tau=tau)
        self._qg = qg

    def step(self, dt: float) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """One tick of ``dt`` s: position (3,), velocity (3,), orientation (4,), angular velocity
        (3,) (rad/s, world frame); held while paused."""
        x, v = self.dmp.step(dt)
        q = from_tangent(x[3:], self._qg)
        omega = left_jacobian(x[3:]) @ v[3:]
        return x[:3], v[:3], q, omega

    def pause(self) -> None:
        """Freeze the phase and hold the pose."""
        self.dmp.pause()

    def resume(
        self,
        position: FloatArray,
        orientation: FloatArray | None = None,
        *,
        goal_shift: FloatArray | None = None,
        time: float | None = None,
    ) -> None:
        """Resume from a measured pose (from rest), optionally shifting the position's goal (m)
        and restarting the phase at ``time`` (s, as :meth:`DMP.resume`)."""
        x = self.dmp.position.copy()
        x[:3] = as_float_array(position, "position", (3,))
        if orientation is not None:
            x[3:] = tangent(_unit_quaternions(orientation, "orientation", None), self._qg)
        shift = None if goal_shift is None else np.concatenate(
            [as_float_array(goal_shift, "goal_shift", (3,)), np.zeros(3)])  # fmt: skip
        self.dmp.resume(x, goal_shift=shift, time=time)

    @property
    def orientation(self) -> FloatArray:
        """Current online orientation (4,) (x, y, z, w)."""
        return from_tangent(self.dmp.position[3:], self._qg)

    @property
    def finished(self) -> bool:
        return self.dmp.finished

    @property
    def paused(self) -> bool:
        return self.dmp.paused
