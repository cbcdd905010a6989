"""Stage features (tadmp.core.features): the paper's set and the optional blocks, against scipy's
rotations and known angular velocities."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

from tadmp import ConfigError, DataError
from tadmp.core.features import (
    PAPER,
    angular_velocity,
    feature_names,
    feature_set,
    orientation_error,
    stage_features,
)


def test_feature_sets_are_named_in_one_order():
    assert feature_set("paper") == PAPER == ("position", "force", "velocity")
    assert feature_set("paper+torque") == (*PAPER, "torque")
    assert feature_set(["angular_velocity", "torque"]) == (*PAPER, "torque", "angular_velocity")
    assert feature_set("all") == feature_set("paper+orientation+angular_velocity+torque")
    assert feature_names(feature_set("paper+torque"))[-3:] == ("tx", "ty", "tz")
    assert len(feature_names()) == 9
    with pytest.raises(ConfigError, match="unknown feature block 'tilt'.*paper\\+torque"):
        feature_set("paper+tilt")


def test_the_orientation_error_is_the_rotation_vector_of_the_goal_inverse_times_q():
    q = R.random(50, random_state=1).as_quat()
    goal = R.random(random_state=2).as_quat()
    expected = (R.from_quat(goal).inv() * R.from_quat(q)).as_rotvec()
    np.testing.assert_allclose(orientation_error(q, goal), expected, atol=1e-12)
    np.testing.assert_allclose(orientation_error(-q, goal), expected, atol=1e-12)  # sign-free
    np.testing.assert_allclose(orientation_error(goal, goal), 0.0, atol=1e-12)


def test_the_angular_velocity_of_a_recording():
    t = np.arange(0.0, 2.0, 1e-3)
    axis = np.array([0.2, -0.5, 0.8]) / np.linalg.norm([0.2, -0.5, 0.8])
    base = R.from_rotvec([0.3, 0.1, -0.2])
    q = (R.from_rotvec(np.outer(0.7 * t, axis)) * base).as_quat()
    q[::7] *= -1  # a driver's sign flips change nothing
    w = angular_velocity(t, q)
    np.testing.assert_allclose(w[100:-100], np.tile(0.7 * axis, (len(t) - 200, 1)), atol=1e-9)
    # a turn whose rate changes: central differences of scipy's rotations (world frame)
    rv = np.column_stack([0.4 * np.sin(t), 0.3 * t**2, 0.2 * t])
    rot = R.from_rotvec(rv)
    fd = (rot[2:] * rot[:-2].inv()).as_rotvec() / 2e-3
    np.testing.assert_allclose(angular_velocity(t, rot.as_quat())[1:-1][60:-60], fd[60:-60], atol=2e-3)


def test_a_block_without_its_data_is_refused():
    z = np.zeros((4, 3))
    u = stage_features(z, z, z, np.zeros(3), features=feature_set("paper+torque"), torque=z + 1)
    assert u.shape == (4, 12) and np.all(u[:, 9:] == 1)
    with pytest.raises(DataError, match="'torque' needs torque"):
        stage_features(z, z, z, np.zeros(3), features=feature_set("paper+torque"))
    with pytest.raises(DataError, match="'orientation' needs an orientation"):
        stage_features(z, z, z, np.zeros(3), features=feature_set("paper+orientation"))


def test_every_block_lands_where_its_names_say():
    rng = np.random.default_rng(3)
    p, f, v, tq, w = (rng.normal(size=(5, 3)) for _ in range(5))
    goal = np.array([0.1, -0.2, 0.3])
    q = R.random(5, random_state=4).as_quat()
    qg = R.random(random_state=5).as_quat()
    u = stage_features(p, f, v, goal, features=feature_set("all"), torque=tq, orientation=q,
                       goal_orientation=qg, angular_velocity=w)  # fmt: skip
    names = feature_names(feature_set("all"))
    col = {n: i for i, n in enumerate(names)}
    np.testing.assert_array_equal(u[:, col["dx"] : col["dz"] + 1], p - goal)
    np.testing.assert_array_equal(u[:, col["fx"] : col["fz"] + 1], f)
    np.testing.assert_array_equal(u[:, col["vx"] : col["vz"] + 1], v)
    np.testing.assert_array_equal(u[:, col["tx"] : col["tz"] + 1], tq)
    np.testing.assert_allclose(u[:, col["rx"] : col["rz"] + 1],
                               (R.from_quat(qg).inv() * R.from_quat(q)).as_rotvec(), atol=1e-12)
    np.testing.assert_array_equal(u[:, col["wx"] : col["wz"] + 1], w)
    with pytest.raises(DataError, match="'orientation' needs an orientation"):
        stage_features(p, f, v, goal, features=feature_set("paper+orientation"), orientation=q)
    with pytest.raises(DataError, match="'angular_velocity' needs angular velocity"):
        stage_features(p, f, v, goal, features=feature_set("paper+angular_velocity"), torque=tq)
    tiny = np.array([5e-14, 0.0, 0.0, 1.0])  # the small-angle branch: r = 2 (x, y, z)
    np.testing.assert_allclose(orientation_error(tiny, np.array([0.0, 0.0, 0.0, 1.0])),
                               [1e-13, 0.0, 0.0], rtol=1e-9, atol=0)  # fmt: skip
    with pytest.raises(DataError, match="at least two"):
        angular_velocity(np.zeros(1), q[:1])
