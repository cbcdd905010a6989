"""Quaternion helpers (tadmp.core.quaternion) against scipy's rotations."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation as R

from tadmp.core.quaternion import (
    about_z,
    from_rotation_vector,
    multiply,
    product,
    rotate,
    rotation_vector,
    rotation_vector_quaternion,
)


def test_the_vectorised_helpers_equal_scipy_and_the_plain_ones():
    a, b = R.random(200, random_state=1), R.random(200, random_state=2)
    qa, qb = a.as_quat(), b.as_quat()
    ab = product(qa, qb)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", ab, (a * b).as_quat())), 1.0, atol=1e-12)
    np.testing.assert_allclose(ab[7], multiply(qa[7], qb[7]), atol=1e-15)
    np.testing.assert_allclose(rotation_vector(qa), a.as_rotvec(), atol=1e-12)
    np.testing.assert_allclose(rotation_vector(-qa), a.as_rotvec(), atol=1e-12)  # sign-free
    rv = a.as_rotvec()
    back = rotation_vector_quaternion(rv)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", back, qa)), 1.0, atol=1e-12)
    np.testing.assert_allclose(back[3], from_rotation_vector(rv[3]), atol=1e-15)
    np.testing.assert_allclose(rotate(qa[5], [0.1, -0.2, 0.3]), a[5].apply([0.1, -0.2, 0.3]), atol=1e-15)
    np.testing.assert_allclose(about_z(0.4), R.from_rotvec([0, 0, 0.4]).as_quat(), atol=1e-15)


def test_the_identity_and_tiny_turns():
    np.testing.assert_array_equal(rotation_vector(np.array([0.0, 0.0, 0.0, 1.0])), 0.0)
    tiny = np.array([1e-9, -2e-9, 3e-9])
    np.testing.assert_allclose(rotation_vector(rotation_vector_quaternion(tiny)), tiny, rtol=1e-9)
    np.testing.assert_allclose(rotation_vector_quaternion(np.zeros(3)), [0.0, 0.0, 0.0, 1.0])
