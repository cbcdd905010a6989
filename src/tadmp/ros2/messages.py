"""Conversions between ROS 2 messages and the executor's arrays, and the rclpy import."""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.errors import ConfigError

__all__ = [
    "SENSOR_QOS",
    "import_rclpy",
    "node_class",
    "pose_msg",
    "position_of",
    "stamp_msg",
    "stamp_s",
    "twist_applied_s",
    "twist_msg",
    "vector_of",
    "wrench_msg",
]

FloatArray = NDArray[np.float64]


def import_rclpy() -> Any:
    """Import rclpy with the middleware named (``RMW_IMPLEMENTATION`` defaults to Fast DDS)."""
    from tadmp.ros2 import DEFAULT_RMW

    os.environ.setdefault("RMW_IMPLEMENTATION", DEFAULT_RMW)
    try:
        import rclpy
    except ImportError as exc:
        raise ConfigError(
            "the ROS 2 nodes need rclpy: pip install 'tadmp[ros2]' (ROS 2 Jazzy wheels)"
        ) from exc
    return rclpy


SENSOR_QOS = ("reliable", "best_effort")


def sensor_qos(kind: str) -> Any:
    """QoS of the sensor streams: ``reliable`` (depth 10, what most drivers publish; measured
    here, a best-effort subscription lost about a quarter of a 1 kHz stream on loopback) or
    ``best_effort`` (``qos_profile_sensor_data``, for drivers that publish best effort)."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

    if kind == "reliable":
        return QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    if kind == "best_effort":
        return qos_profile_sensor_data
    raise ConfigError(f"sensor_qos must be one of {list(SENSOR_QOS)}, got {kind!r}")


def node_class() -> Any:
    """``rclpy.node.Node``, imported with the middleware named: the base of tadmp's nodes."""
    import_rclpy()
    from rclpy.node import Node

    return Node


def stamp_s(msg: Any) -> float:
    """Header stamp of a stamped message (s)."""
    st = msg.header.stamp
    return float(st.sec) + 1e-9 * float(st.nanosec)


def stamp_msg(time_s: float) -> Any:
    """``builtin_interfaces/Time`` for ``time_s`` seconds."""
    from builtin_interfaces.msg import Time

    ns = int(round(time_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def position_of(msg: Any) -> FloatArray:
    """Position (3,) of a PoseStamped (m)."""
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def vector_of(v: Any) -> FloatArray:
    """A geometry_msgs Vector3 as an array (3,)."""
    return np.array([v.x, v.y, v.z])


def _stamped(cls: Any, time_s: float, frame: str) -> Any:
    m = cls()
    m.header.stamp = stamp_msg(time_s)
    m.header.frame_id = frame
    return m


def _fill(vector: Any, values: FloatArray) -> None:
    vector.x, vector.y, vector.z = (float(c) for c in values)


def pose_msg(
    time_s: float, position: FloatArray, orientation: Any = None, frame: str = "world"
) -> Any:
    """PoseStamped at ``position`` (m); ``orientation`` a Quaternion message (identity if None)."""
    from geometry_msgs.msg import PoseStamped

    m = _stamped(PoseStamped, time_s, frame)
    _fill(m.pose.position, position)
    if orientation is not None:
        m.pose.orientation = orientation
    return m


def twist_applied_s(t: float, stamp: float, timeout_s: float) -> float:
    """How long (s) a velocity controller has applied, by time ``t`` (s), the twist stamped
    ``stamp`` (s) if no newer one arrived: from the stamp on, for at most ``timeout_s`` (its
    command timeout; then its setpoint stops). The simulated robot integrates its twists so, and
    the node dead-reckons the controller's setpoint so."""
    return min(max(t - stamp, 0.0), timeout_s)


def twist_msg(time_s: float, linear: FloatArray, frame: str = "world") -> Any:
    """TwistStamped with linear velocity ``linear`` (m/s) and no rotation."""
    from geometry_msgs.msg import TwistStamped

    m = _stamped(TwistStamped, time_s, frame)
    _fill(m.twist.linear, linear)
    return m


def wrench_msg(
    time_s: float, force: FloatArray, frame: str = "world", torque: FloatArray | None = None
) -> Any:
    """WrenchStamped with force ``force`` (N) and torque ``torque`` (N m; none if None)."""
    from geometry_msgs.msg import WrenchStamped

    m = _stamped(WrenchStamped, time_s, frame)
    _fill(m.wrench.force, force)
    if torque is not None:
        _fill(m.wrench.torque, torque)
    return m
