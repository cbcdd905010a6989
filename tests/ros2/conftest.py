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
def sim_model(tmp_path_factory):
    """A model learnt from the simulated teleoperated demonstration (seed 0), saved."""
    import numpy as np

    from tadmp import TaskModel
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    demo = teleop_demonstration(0)
    model = TaskModel.learn(demo, stiffness=np.array(SceneParams().stiffness))
    path = tmp_path_factory.mktemp("ros2") / "model.npz"
    model.save(path)
    return model, path
