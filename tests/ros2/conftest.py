"""Network rule for every ROS 2 test: discovery on this host only, and a domain of our own.

Set before rclpy is imported anywhere in the test process; the subprocesses inherit it (each
loopback scenario picks a domain of its own on top of this).
"""

from __future__ import annotations

import os

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(100 + os.getpid() % 60)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture(scope="session")
def sim_model(teleop_model, tmp_path_factory):
    """The teleoperation model and its saved file."""
    path = tmp_path_factory.mktemp("ros2") / "model.npz"
    teleop_model.save(path)
    # compile the online tick here, into numba's cache: the node processes then load it, and no
    # scenario's start waits for a compilation (a fresh clone has no cache)
    from tadmp import Executor

    Executor(teleop_model)
    return teleop_model, path
