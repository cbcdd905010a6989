"""Rotations as tadmp stores them: unit quaternions x, y, z, w (scalar last, as in ROS).

This is the one module of rotation arithmetic; its names follow one rule. A function with a plain
name takes arrays of any leading shape (``(..., 4)`` quaternions, ``(..., 3)`` rotation vectors)
and is the reference; its ``_one`` twin takes a single quaternion in plain floats, cheap enough for
a control tick, and is tested equal to it. The compiled kernels' versions
(:mod:`tadmp.core.kernels`) are tested equal to the ``_one`` twins.

A recording's orientations come in with two ambiguities that this module removes: ``q`` and
``-q`` are one rotation (a driver may flip the sign from one sample to the next), and a stored
quaternion is only nearly unit (rounding). :func:`continuous` normalises and picks, sample by
sample, the sign nearer the previous one; :func:`first_non_unit` finds a quaternion that is no
rotation at all (zero, NaN, or a norm off by more than :data:`UNIT_TOLERANCE`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tadmp.errors import DataError

__all__ = [
    "UNIT_TOLERANCE",
    "about_z",
    "as_matrix",
    "conjugate",
    "continuous",
    "first_non_unit",
    "from_rotation_vector",
    "from_rotation_vector_one",
    "multiply",
    "multiply_one",
    "rotate_one",
    "search_turn",
    "to_rotation_vector",
]

FloatArray = NDArray[np.float64]

UNIT_TOLERANCE = 1e-2
"""A stored quaternion whose norm is further than this from 1 is refused, not normalised: it is
more likely not a quaternion (Euler angles, a wrong column order) than a rounded one."""


def first_non_unit(q: FloatArray, tolerance: float = UNIT_TOLERANCE) -> int | None:
    """Index of the first row of ``q`` (n, 4) that is not finite or whose norm is off 1 by more
    than ``tolerance``; ``None`` when every row is a unit quaternion."""
    q = np.asarray(q, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        norm = np.linalg.norm(q, axis=1)
    bad = ~np.isfinite(norm) | (np.abs(norm - 1.0) > tolerance)
    return int(np.argmax(bad)) if bad.any() else None


def continuous(q: FloatArray) -> FloatArray:
    """``q`` (n, 4) normalised, each row's sign chosen so that it is at most 90 deg (in the
    4-D sense: a non-negative dot product) from the row before; the first row keeps its sign.

    Two recordings of one motion whose drivers flip signs differently give the same result.
    """
    q = np.asarray(q, dtype=np.float64)
    out = q / np.linalg.norm(q, axis=1, keepdims=True)
    # the sign of row i relative to row i-1, accumulated: rows flip wherever the product is < 0
    flips = np.einsum("ij,ij->i", out[1:], out[:-1]) < 0.0
    sign = np.concatenate(([1.0], np.where(np.cumsum(flips) % 2 == 1, -1.0, 1.0)))
    return out * sign[:, None]


def multiply_one(a: FloatArray, b: FloatArray) -> FloatArray:
    """The Hamilton product ``a * b`` (4,) of two quaternions (4,) (x, y, z, w): the rotation
    ``b`` first, then ``a``. Plain floats: cheap enough for a control tick."""
    ax, ay, az, aw = (float(v) for v in a)
    bx, by, bz, bw = (float(v) for v in b)
    return np.array([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ])  # fmt: skip


_CONJUGATE = np.array([-1.0, -1.0, -1.0, 1.0])


def conjugate(q: FloatArray) -> FloatArray:
    """The inverse rotations (..., 4) of unit quaternions (..., 4) (x, y, z, w)."""
    return np.asarray(q, dtype=np.float64) * _CONJUGATE


def about_z(angle: float) -> FloatArray:
    """The rotation by ``angle`` (rad) about +z, (4,) (x, y, z, w)."""
    return np.array([0.0, 0.0, math.sin(0.5 * angle), math.cos(0.5 * angle)])


def from_rotation_vector_one(r: FloatArray) -> FloatArray:
    """The rotation by ``|r|`` (rad) about ``r`` (3,), (4,) (x, y, z, w)."""
    x, y, z = (float(v) for v in r)
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.array([0.5 * x, 0.5 * y, 0.5 * z, 1.0]) / math.sqrt(1 + 0.25 * angle * angle)
    s = math.sin(0.5 * angle) / angle
    return np.array([s * x, s * y, s * z, math.cos(0.5 * angle)])


def rotate_one(q: FloatArray, v: FloatArray) -> FloatArray:
    """The vector ``v`` (3,) rotated by the unit quaternion ``q`` (4,) (x, y, z, w):
    ``v + 2 w (u x v) + 2 u x (u x v)`` with ``u`` the vector part."""
    ux, uy, uz, w = (float(c) for c in q)
    vx, vy, vz = (float(c) for c in v)
    tx, ty, tz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    return np.array([
        vx + 2.0 * (w * tx + uy * tz - uz * ty),
        vy + 2.0 * (w * ty + uz * tx - ux * tz),
        vz + 2.0 * (w * tz + ux * ty - uy * tx),
    ])  # fmt: skip


def multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """The Hamilton products ``a * b`` (..., 4) of quaternions (..., 4) (x, y, z, w), broadcast:
    the vectorised :func:`multiply_one`."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)  # fmt: skip


def to_rotation_vector(q: FloatArray) -> FloatArray:
    """The rotation vectors (..., 3) (rad, at most pi long: the short way) of unit quaternions
    (..., 4) (x, y, z, w); a quaternion and its negative give one vector."""
    q = np.asarray(q, dtype=np.float64)
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    s = np.linalg.norm(q[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:4])
    small = s <= 1e-12
    scale = np.where(small, 2.0, angle / np.where(small, 1.0, s))  # 2 log(q) near the identity
    return np.asarray(q[..., :3] * scale)


def from_rotation_vector(r: FloatArray) -> FloatArray:
    """The unit quaternions (..., 4) (x, y, z, w) of rotation vectors (..., 3) (rad): the
    vectorised :func:`from_rotation_vector_one`."""
    r = np.asarray(r, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    small = angle < 1e-12
    s = np.where(small, 0.5, np.sin(0.5 * angle) / np.where(small, 1.0, angle))
    q = np.concatenate([s * r, np.cos(0.5 * angle)], axis=-1)
    return np.asarray(q / np.linalg.norm(q, axis=-1, keepdims=True))


def as_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), x, y, z, w (ROS order).

    Each quaternion is normalised first; a zero one is a :class:`DataError`. Tested equal to
    ``scipy.spatial.transform.Rotation.from_quat(q).as_matrix()``.
    """
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if q.shape[-1:] != (4,) or not np.all(norm > 1e-9):
        raise DataError(f"quaternions must be (..., 4) x, y, z, w with a non-zero norm, got shape "
                        f"{q.shape}")  # fmt: skip
    x, y, z, w = np.moveaxis(q / norm, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def search_turn(yaw: float, tilt: tuple[float, float] = (0.0, 0.0)) -> FloatArray:
    """A search's turn (4,) (x, y, z, w), world frame: ``yaw`` (rad) about +z, then the ``tilt``
    (rad, a rotation vector's components about x and y)."""
    turn = about_z(yaw)
    if tilt[0] != 0.0 or tilt[1] != 0.0:
        turn = multiply_one(from_rotation_vector_one(np.array([tilt[0], tilt[1], 0.0])), turn)
    return turn
