"""Goal-relative stage features: the paper's ``u = [p - p_g, F, v]`` (eq. 4, 9-D), and more.

A feature set is a tuple of block names in a fixed order. :data:`PAPER` is eq. (4); the optional
blocks (:data:`EXTRA_BLOCKS`) add, 3 each:

- ``torque``: the wrench's torque about the TCP (N m, the force's frame and convention);
- ``orientation``: the goal-relative orientation error, the rotation vector (rad) of
  ``q_g^-1 q`` (the TCP's orientation seen from the goal's);
- ``angular_velocity``: the TCP's angular velocity (rad/s, world frame).

``tadmp.TaskModel.learn(features=...)`` takes a set (``"paper"``, ``"paper+torque"``, ``"all"``
or a sequence of block names); the model stores it and the executor builds the same features
online. The paper's set is the default (``benchmarks/feature_sets.py`` compares the others).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from tadmp.core.rotation import conjugate, multiply, to_rotation_vector
from tadmp.core.signal import smooth_derivatives
from tadmp.errors import ConfigError, DataError

__all__ = [
    "BLOCKS",
    "EXTRA_BLOCKS",
    "FEATURE_NAMES",
    "N_FEATURES",
    "PAPER",
    "angular_velocity",
    "feature_names",
    "feature_set",
    "orientation_error",
    "stage_features",
    "words",
]

FloatArray = NDArray[np.float64]

BLOCKS = {
    "position": ("dx", "dy", "dz"),
    "force": ("fx", "fy", "fz"),
    "velocity": ("vx", "vy", "vz"),
    "torque": ("tx", "ty", "tz"),
    "orientation": ("rx", "ry", "rz"),
    "angular_velocity": ("wx", "wy", "wz"),
}
"""Every feature block and the names of its components, in the order a feature vector holds
them."""

PAPER = ("position", "force", "velocity")
"""The paper's features (eq. 4): ``[p - p_g, F, v]``."""

EXTRA_BLOCKS = ("torque", "orientation", "angular_velocity")

FEATURE_NAMES = tuple(n for b in PAPER for n in BLOCKS[b])
N_FEATURES = len(FEATURE_NAMES)


def words(spec: str | Sequence[str]) -> list[str]:
    """The names of a feature set's spelling: ``"a+b"`` (or ``"a,b"``) or a sequence of names."""
    if isinstance(spec, str):
        return [w.strip() for w in spec.replace(",", "+").split("+") if w.strip()]
    return [str(w) for w in spec]


def feature_set(spec: str | Sequence[str]) -> tuple[str, ...]:
    """The feature set named by ``spec``: ``"paper"``, ``"all"``, ``"paper+torque+..."`` or a
    sequence of block names. The paper's blocks are always in; the result is a tuple of block
    names in :data:`BLOCKS`' order, so two spellings of one set compare equal."""
    chosen = set(PAPER)
    for w in words(spec):
        if w == "paper":
            continue
        if w == "all":
            chosen.update(EXTRA_BLOCKS)
        elif w in BLOCKS:
            chosen.add(w)
        else:
            raise ConfigError(f"unknown feature block {w!r}; the paper's set is 'paper' "
                              f"({', '.join(PAPER)}), add any of {list(EXTRA_BLOCKS)} "
                              "(e.g. 'paper+torque') or 'all'")  # fmt: skip
    return tuple(b for b in BLOCKS if b in chosen)


def feature_names(features: Sequence[str] = PAPER) -> tuple[str, ...]:
    """The component names of a feature set, in order (``("dx", ..., "vz")`` for the paper's)."""
    return tuple(n for b in features for n in BLOCKS[b])


def orientation_error(orientation: FloatArray, goal_orientation: FloatArray) -> FloatArray:
    """The rotation vector (..., 3) (rad) of ``q_g^-1 q`` for quaternions (..., 4) (x, y, z, w)
    and the goal (4,); the short way round (a quaternion and its negative give one vector)."""
    return to_rotation_vector(multiply(conjugate(np.asarray(goal_orientation)), orientation))


def angular_velocity(t: FloatArray, orientation: FloatArray, window_s: float = 0.05) -> FloatArray:
    """The angular velocity (n, 3) (rad/s, world frame) of a recording's orientations (n, 4):
    the rotation vectors of ``q[i] q[0]^-1`` differentiated as the linear velocity is
    (:func:`tadmp.core.signal.smooth_derivatives`, the same window), exact for a rotation about
    a fixed axis and within the window's error otherwise."""
    q = np.asarray(orientation, dtype=np.float64)
    if q.shape[0] < 2:
        raise DataError("an angular velocity needs at least two orientations")
    # world-frame increments between neighbours, accumulated: a continuous rotation-vector path
    step = to_rotation_vector(multiply(q[1:], conjugate(q[:-1])))  # (n-1, 3): q[i+1] q[i]^-1
    path = np.vstack([np.zeros(3), np.cumsum(step, axis=0)])
    return smooth_derivatives(np.asarray(t, dtype=np.float64), path, window_s)[1]


def stage_features(
    position: FloatArray,
    force: FloatArray,
    velocity: FloatArray,
    goal: FloatArray,
    *,
    features: Sequence[str] = PAPER,
    torque: FloatArray | None = None,
    orientation: FloatArray | None = None,
    goal_orientation: FloatArray | None = None,
    angular_velocity: FloatArray | None = None,
) -> FloatArray:
    """Stack the features of eq. (4), and the extra blocks of ``features``.

    Parameters
    ----------
    position, force, velocity : ndarray, shape (n, 3) or (3,)
        End-effector position (m), contact force (N) and velocity (m/s).
    goal : ndarray, shape (3,)
        Goal position ``p_g`` (m).
    features : sequence of str
        The blocks (:func:`feature_set`); the paper's by default.
    torque, orientation, goal_orientation, angular_velocity : ndarray, optional
        What the extra blocks need: torque (n, 3) (N m), orientation (n, 4) and the goal's (4,)
        (x, y, z, w), angular velocity (n, 3) (rad/s).

    Returns
    -------
    u : ndarray, shape (n, d) or (d,), ``d = 3 len(features)``
    """
    parts = [np.asarray(position) - goal, force, velocity]
    for block in features[3:]:
        if block == "torque":
            value = torque
        elif block == "orientation":
            if orientation is None or goal_orientation is None:
                value = None
            else:
                value = orientation_error(orientation, goal_orientation)
        else:
            value = angular_velocity
        if value is None:
            need = "an orientation and a goal orientation" if block == "orientation" else block
            raise DataError(f"the feature block {block!r} needs {need.replace('_', ' ')}")
        parts.append(value)
    return np.concatenate(parts, axis=-1)
