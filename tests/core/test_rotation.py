"""Quaternion helpers (tadmp.core.rotation) against scipy's rotations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation as R

from tadmp.core.rotation import (
    about_z,
    from_rotation_vector,
    from_rotation_vector_one,
    multiply,
    multiply_one,
    rotate_one,
    to_rotation_vector,
)


def test_the_vectorised_helpers_equal_scipy_and_the_plain_ones():
    a, b = R.random(200, random_state=1), R.random(200, random_state=2)
    qa, qb = a.as_quat(), b.as_quat()
    ab = multiply(qa, qb)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", ab, (a * b).as_quat())), 1.0, atol=1e-12)
    np.testing.assert_allclose(ab[7], multiply_one(qa[7], qb[7]), atol=1e-15)
    np.testing.assert_allclose(to_rotation_vector(qa), a.as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(to_rotation_vector(-qa), a.as_rotvec(), atol=1e-12)  # sign-free
    rv = a.as_rotvec()
    back = from_rotation_vector(rv)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", back, qa)), 1.0, atol=1e-12)
    np.testing.assert_allclose(back[3], from_rotation_vector_one(rv[3]), atol=1e-15)
    np.testing.assert_allclose(rotate_one(qa[5], [0.1, -0.2, 0.3]), a[5].apply([0.1, -0.2, 0.3]), atol=1e-15)
    np.testing.assert_allclose(about_z(0.4), R.from_rotvec([0, 0, 0.4]).as_quat(), atol=1e-15)


def test_the_identity_and_tiny_turns():
    np.testing.assert_array_equal(to_rotation_vector(np.array([0.0, 0.0, 0.0, 1.0])), 0.0)
    tiny = np.array([1e-9, -2e-9, 3e-9])
    np.testing.assert_allclose(to_rotation_vector(from_rotation_vector(tiny)), tiny, rtol=1e-9)
    np.testing.assert_allclose(from_rotation_vector(np.zeros(3)), [0.0, 0.0, 0.0, 1.0])


def test_the_compiled_twins_equal_the_plain_ones():
    """kernels' Hamilton product and exponential (the fused orientation command's) against the
    module's single-quaternion functions."""
    from tadmp.core import kernels

    a, b = R.random(50, random_state=3).as_quat(), R.random(50, random_state=4).as_quat()
    for qa, qb in zip(a, b, strict=True):
        np.testing.assert_allclose(kernels._qmul(*qa, *qb), multiply_one(qa, qb), atol=1e-15)
    for r in (np.array([0.3, -0.2, 0.1]), np.array([1e-13, 0.0, -1e-13]), np.array([2.0, 1.0, -0.5])):
        np.testing.assert_allclose(kernels._exp_half(*r), from_rotation_vector_one(r), atol=1e-15)


def test_as_matrix_rotates_as_rotate_one():
    from tadmp.core.rotation import as_matrix

    q = R.random(20, random_state=5).as_quat()
    v = np.array([0.1, -0.4, 0.25])
    np.testing.assert_allclose(as_matrix(q) @ v, [rotate_one(qi, v) for qi in q], atol=1e-14)
