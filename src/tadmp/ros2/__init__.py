"""ROS 2 adapters: the executor as an rclpy node, the MuJoCo simulator as a robot
node, and a bag recorder. They need the ``ros2`` extra (the ROS 2 Jazzy wheels from PyPI).

Bag reading and writing, which needs no ROS, lives in :mod:`tadmp.data.bag`.
"""

from __future__ import annotations

__all__ = ["DEFAULT_RMW"]

DEFAULT_RMW = "rmw_fastrtps_cpp"
"""Middleware used when ``RMW_IMPLEMENTATION`` is not set (the one the ``ros2`` extra installs)."""
