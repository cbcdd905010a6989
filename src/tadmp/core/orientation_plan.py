"""The orientation an execution commands: the Cartesian DMP's orientation part, on the position
DMP's clock.

The orientation part of a :class:`~tadmp.core.orientation.CartesianDMP` is eq. (1) in the goal's
tangent space, ``r = 2 log(q q_g^-1)``, with goal ``r = 0``. That system is linear in its start
``r0`` (at rest): with the paper's forcing term (no amplitude factor)

.. math::

    r(t) = h(t) \\, r_0 + a \\odot r_f(t), \\qquad a = 1

where ``h`` is the spring's free response from 1 (no forcing) and ``r_f`` the forced response
from 0; with ``scaled_forcing`` the amplitude is ``a = 0 - r_0`` per axis, as in
:meth:`tadmp.core.dmp.DMP.reset`. Both responses are rolled out once, when an executor is built
(:class:`OrientationPlan`); the start orientation, known at the first observation, then only
scales them. At the DMP's phase time ``time`` the plan gives the orientation
``q = exp(r / 2) q_g`` and its angular velocity ``J(r) dr/dt`` (world frame;
:func:`~tadmp.core.orientation.left_jacobian`), the same numbers as
:meth:`CartesianDMP.rollout <tadmp.core.orientation.CartesianDMP.rollout>` from that start.

The executor reads the plan on the position DMP's clock, so the two parts cannot drift apart:
a pause (a search) freezes both, and a resume at an earlier phase takes both back. Its command
is the plan's orientation turned about +z by a search's yaw, and each step is bounded
(:func:`bounded_turn`). :func:`tadmp.core.kernels.orientation_command` is the compiled version of
:meth:`OrientationPlan.command`, tested equal to it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive
from tadmp.core.dmp import DMP
from tadmp.core.orientation import CartesianDMP, left_jacobian, tangent
from tadmp.core.rotation import (
    conjugate,
    from_rotation_vector_one,
    multiply_one,
    rotate_one,
    search_turn,
)
from tadmp.errors import DataError

__all__ = ["PARAMS", "OrientationPlan", "bounded_turn"]

FloatArray = NDArray[np.float64]

PARAMS = ("r0_x", "r0_y", "r0_z", "a_x", "a_y", "a_z", "goal_x", "goal_y", "goal_z", "goal_w",
          "yaw_x", "yaw_y", "yaw_z", "yaw_w", "yaw_rate", "max_angle", "min_dt", "moving",
          "dt", "tilt_rate_x", "tilt_rate_y")  # fmt: skip
"""The entries of :attr:`OrientationPlan.params`, in order."""


def bounded_turn(
    q_prev: FloatArray, q_target: FloatArray, omega: FloatArray, max_angle: float, dt: float
) -> tuple[FloatArray, FloatArray]:
    """The orientation (4,) after one tick from ``q_prev`` towards ``q_target`` (x, y, z, w), and
    its angular velocity (3,) (rad/s, world frame).

    Within ``max_angle`` (rad) of ``q_prev``: ``q_target`` (on ``q_prev``'s side of the double
    cover) and ``omega``. Further: ``q_prev`` turned by ``max_angle`` about the axis to the
    target, at ``max_angle / dt`` about that axis.
    """
    q_target = np.asarray(q_target, dtype=np.float64)
    if float(q_prev @ q_target) < 0.0:
        q_target = -q_target
    rel = multiply_one(q_target, conjugate(q_prev))  # the turn from q_prev to q_target, w >= 0
    sin_half = math.sqrt(float(rel[:3] @ rel[:3]))
    angle = 2.0 * math.atan2(sin_half, float(rel[3]))
    if angle <= max_angle:
        return q_target, np.asarray(omega, dtype=np.float64)
    axis = rel[:3] / sin_half
    # a turn of less than 180 deg from q_prev: on q_prev's side of the double cover
    q = multiply_one(from_rotation_vector_one(axis * max_angle), q_prev)
    return q, axis * (max_angle / dt)


class OrientationPlan:
    """The orientation part of a fitted :class:`CartesianDMP`, rolled out for one execution.

    Parameters
    ----------
    dmp : CartesianDMP
    tau : float
        The execution's temporal scale (that of the position DMP).
    dt : float
        The table's step (s): the executor's nominal control period.
    extra_time : float
        How long past the phase's end (s) the table goes on (the spring converging); later times
        read its last row.

    Attributes
    ----------
    table : ndarray, shape (n, 8)
        At times ``i dt``: ``h``, ``dh/dt``, ``r_f`` (3,) (rad) and ``dr_f/dt`` (3,) (rad/s).
    params : ndarray, shape (21,)
        What the compiled command reads (:data:`PARAMS` names the entries): ``r0`` (3,), ``a``
        (3,) and the goal orientation (4,) (:meth:`start`), the search's turn (4,)
        (:meth:`set_yaw`), then the tick's ``yaw_rate``, ``max_angle``, ``min_dt``, ``moving``,
        the table's ``dt``, and the tick's tilt rates about x and y.
    """

    def __init__(self, dmp: CartesianDMP, *, tau: float, dt: float, extra_time: float) -> None:
        full = dmp.dmp
        self.dt = check_positive(dt, "dt")
        self.scaled = bool(full.scaled_forcing)
        arrays = full.fitted_arrays()
        part = {k: (v[3:] if k in ("weights", "start", "goal") else v) for k, v in arrays.items()}
        rot = DMP.from_arrays(dict(full.get_params()), part)
        zero = np.zeros(3)
        forced = rot.rollout(start=zero, goal=zero, tau=tau, dt=self.dt, extra_time=extra_time)
        rot.weights_ = np.zeros_like(rot.weights_)
        free = rot.rollout(start=np.ones(3), goal=zero, tau=tau, dt=self.dt, extra_time=extra_time)
        self.table = np.column_stack([free.position[:, 0], free.velocity[:, 0],
                                      forced.position, forced.velocity])  # fmt: skip
        self.goal_orientation = dmp.goal_orientation_.copy()
        self.params = np.zeros(len(PARAMS))
        self.params[3:6] = 1.0
        self.params[6:10] = self.goal_orientation
        self.params[13] = 1.0
        self.params[PARAMS.index("dt")] = self.dt

    @property
    def r0(self) -> FloatArray:
        return self.params[0:3]

    def start(self, orientation: FloatArray, goal_orientation: FloatArray | None = None) -> None:
        """Set the start (4,) (the first observed orientation) and, optionally, a goal (4,)
        (default: the demonstrated one). Both within 180 deg of each other."""
        qg = self.goal_orientation if goal_orientation is None else np.asarray(goal_orientation)
        qg = qg / np.linalg.norm(qg)
        r0 = tangent(np.asarray(orientation, dtype=np.float64), qg)
        if float(np.linalg.norm(r0)) > math.pi - 1e-3:
            raise DataError("the start orientation is 180 deg from the goal orientation: the way "
                            "to turn is undefined")  # fmt: skip
        self.params[0:3] = r0
        self.params[3:6] = np.where(np.abs(r0) > 1e-9, -r0, 1.0) if self.scaled else 1.0
        self.params[6:10] = qg

    def set_yaw(self, yaw: float, tilt: tuple[float, float] = (0.0, 0.0)) -> None:
        """Turn the plan by ``yaw`` (rad) about +z, then by the ``tilt`` (rad, a rotation vector's
        components about x and y), in the world frame: a search's finding."""
        self.params[10:14] = search_turn(yaw, tilt)

    def index(self, time: float) -> int:
        """The table row of phase time ``time`` (s): the nearest, clamped to the table."""
        return min(max(int(time / self.dt + 0.5), 0), self.table.shape[0] - 1)

    def target(self, time: float) -> tuple[FloatArray, FloatArray]:
        """The plan at ``time`` (s), before the yaw: orientation (4,), angular velocity (3,)."""
        h, hv, *rest = self.table[self.index(time)]
        a = self.params[3:6]
        r = h * self.r0 + a * np.array(rest[:3])
        rd = hv * self.r0 + a * np.array(rest[3:])
        return multiply_one(from_rotation_vector_one(r), self.params[6:10]), left_jacobian(r) @ rd

    def command(
        self,
        time: float,
        q_prev: FloatArray,
        *,
        yaw_rate: float,
        max_angle: float,
        dt: float,
        moving: bool,
        tilt_rate: tuple[float, float] = (0.0, 0.0),
    ) -> tuple[FloatArray, FloatArray]:
        """The commanded orientation (4,) and angular velocity (3,) of one tick at phase time
        ``time`` (s): the plan turned by the search's turn (:meth:`set_yaw`), at the plan's
        angular velocity (when ``moving``: the phase runs) plus ``yaw_rate`` (rad/s) about +z
        and ``tilt_rate`` (rad/s) about x and y, within
        ``max_angle`` (rad) of the last command ``q_prev`` (:func:`bounded_turn`), over a tick of
        ``dt`` (s)."""
        q_plan, w_plan = self.target(time)
        turn = self.params[10:14]
        q = multiply_one(turn, q_plan)
        omega = rotate_one(turn, w_plan) if moving else np.zeros(3)
        omega[0] += tilt_rate[0]
        omega[1] += tilt_rate[1]
        omega[2] += yaw_rate
        return bounded_turn(np.asarray(q_prev, dtype=np.float64), q, omega, max_angle, dt)
