"""The simulated robot node in-process: how it follows target_frame and target_twist."""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("mujoco")

from rclpy.context import Context  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402

from tadmp.ros2.messages import pose_msg, twist_msg  # noqa: E402
from tadmp.ros2.sim_node import TWIST_TIMEOUT_S, SimNode  # noqa: E402


@pytest.fixture
def node():
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    n = SimNode(context=ctx)  # the publish thread is not started: the test steps it
    yield n
    n.destroy_node()
    ctx.try_shutdown()


def test_a_twist_is_integrated_from_its_stamp_and_stops_after_the_timeout(node):
    start, _ = node._follow(0.0)
    v1, v2 = np.array([0.02, -0.01, 0.0]), np.array([0.0, 0.0, 0.01])
    node._on_twist(twist_msg(100.0, v1))
    for k in range(10):  # physics steps at any time after the stamp
        x, _ = node._follow(100.0 + k * 1e-3)
        np.testing.assert_allclose(x - start, k * 1e-3 * v1, atol=1e-12)
    stopped, _ = node._follow(100.0 + TWIST_TIMEOUT_S + 0.2)  # no newer twist: it stops
    np.testing.assert_allclose(stopped - start, TWIST_TIMEOUT_S * v1, atol=1e-12)
    node._on_twist(twist_msg(100.02, v2))  # the next one takes over from its own stamp
    x, _ = node._follow(100.05)
    np.testing.assert_allclose(x - start, 0.02 * v1 + 0.03 * v2, atol=1e-12)
    node._on_twist(twist_msg(100.01, 10 * v1))  # older than the one it follows: ignored
    np.testing.assert_allclose(node._follow(100.05)[0], x, atol=1e-15)


def test_a_twists_angular_part_turns_the_orientation_setpoint(node):
    msg = twist_msg(50.0, np.zeros(3))
    msg.twist.angular.z = 0.5  # rad/s
    node._on_twist(msg)
    _, q = node._follow(50.02)
    np.testing.assert_allclose(q, [0.0, 0.0, np.sin(0.005), np.cos(0.005)], atol=1e-12)
    _, q = node._follow(51.0)  # at most the timeout
    half = 0.25 * TWIST_TIMEOUT_S
    np.testing.assert_allclose(q, [0.0, 0.0, np.sin(half), np.cos(half)], atol=1e-12)


def test_twists_start_from_the_orientation_setpoint_a_pose_command_left(node):
    # a pose command turned the tool 60 deg about z; a linear twist keeps that orientation
    # setpoint, an angular one turns on from it (not from the identity)
    from geometry_msgs.msg import Quaternion

    from tadmp.core.rotation import from_rotation_vector_one, multiply_one

    half = np.pi / 6
    node._on_frame(pose_msg(0.0, np.array([-0.4, 0.0, 0.25]),
                            Quaternion(x=0.0, y=0.0, z=np.sin(half), w=np.cos(half))))  # fmt: skip
    _, q0 = node._follow(0.5)
    assert q0 is not None and abs(q0[3]) < 0.99  # turned
    node._on_twist(twist_msg(1.0, np.array([0.01, 0.0, 0.0])))
    _, q = node._follow(1.01)
    np.testing.assert_allclose(q, q0, atol=1e-15)
    msg = twist_msg(2.0, np.zeros(3))
    msg.twist.angular.z = 0.5  # rad/s
    node._on_twist(msg)
    _, q = node._follow(2.02)  # 0.01 rad more about z
    expected = multiply_one(from_rotation_vector_one(np.array([0.0, 0.0, 0.01])), q0)
    np.testing.assert_allclose(q, expected, atol=1e-12)
    assert not np.allclose(q, from_rotation_vector_one(np.array([0.0, 0.0, 0.01])), atol=1e-3)


def test_commands_that_arrive_while_the_robot_process_stalls_are_not_lost(node):
    # this process shares the cores: it may step the physics 150 ms late, and the twists sent
    # meanwhile arrive in a burst; a real-time controller would have integrated every one
    start, _ = node._follow(0.0)
    rng = np.random.default_rng(1)
    sent = [(200.0 + 1e-3 * i, rng.normal(0.0, 0.02, 3)) for i in range(150)]
    for t, v in sent:
        node._on_twist(twist_msg(t, v))
    x, _ = node._follow(200.15)
    expected = start + sum(v * 1e-3 for _, v in sent)
    np.testing.assert_allclose(x, expected, atol=1e-12)


def test_a_pose_command_replaces_the_twist(node):
    node._on_twist(twist_msg(0.0, np.array([0.05, 0.0, 0.0])))
    target = np.array([-0.39, 0.01, 0.25])
    node._on_frame(pose_msg(0.0, target))
    for k in range(5):  # the setpoint stays at the frame: the twist no longer integrates
        np.testing.assert_allclose(node._follow(1e-3 * k)[0], target, atol=1e-15)
    node._on_twist(twist_msg(1.0, np.array([np.nan, 0.0, 0.0])))  # non-finite: ignored
    np.testing.assert_allclose(node._follow(1.01)[0], target, atol=1e-15)
