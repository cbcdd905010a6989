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


def test_a_twist_is_integrated_into_the_setpoint_and_stops_when_stale(node):
    dt = node.env.control_dt
    start = node._follow(0.0).copy()
    node._on_twist(twist_msg(0.0, np.array([0.02, -0.01, 0.0])))
    wall = node._twist_at
    for i in range(10):  # ten physics steps while the twist is fresh
        p = node._follow(wall + i * 1e-3)
    np.testing.assert_allclose(p - start, 10 * dt * np.array([0.02, -0.01, 0.0]), atol=1e-12)
    held = node._follow(wall + TWIST_TIMEOUT_S + 1e-3).copy()  # stale: the setpoint stops
    np.testing.assert_allclose(held, p, atol=1e-15)
    np.testing.assert_allclose(node._follow(wall + 1.0), held, atol=1e-15)
    node._on_twist(twist_msg(0.0, np.array([0.0, 0.0, 0.01])))  # a fresh twist moves it again
    assert node._follow(node._twist_at)[2] == pytest.approx(held[2] + 0.01 * dt, abs=1e-12)


def test_a_pose_command_replaces_the_twist(node):
    node._on_twist(twist_msg(0.0, np.array([0.05, 0.0, 0.0])))
    target = np.array([-0.39, 0.01, 0.25])
    node._on_frame(pose_msg(0.0, target))
    for _ in range(5):  # the setpoint stays at the frame: the twist no longer integrates
        np.testing.assert_allclose(node._follow(node._twist_at), target, atol=1e-15)
    node._on_twist(twist_msg(0.0, np.array([np.nan, 0.0, 0.0])))  # non-finite: ignored
    np.testing.assert_allclose(node._follow(node._twist_at), target, atol=1e-15)
