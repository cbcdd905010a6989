from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fake_robot import K
from synthetic import synthetic_demo
from tadmp import TaskModel

# The README's test command runs the suite in three passes: everything but tests/ros2 on two
# pytest-xdist workers (--dist loadgroup), then tests/ros2 in one process, alone, so that a
# loopback scenario's processes keep their 1 kHz on this 2-core machine (next to another worker
# they lost messages), then tests/sim/test_arm.py in the arm's environment (robosuite). In the
# first pass the two files that start a local Ray instance of 2 CPUs run one after another on one
# worker.
RAY_FILES = ("tests/eval/test_evaluate.py", "tests/eval/test_cluster.py")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if item.nodeid.startswith(RAY_FILES):
            item.add_marker(pytest.mark.xdist_group("ray"))


@pytest.fixture(scope="session")
def demo():
    return synthetic_demo(seed=0)


@pytest.fixture(scope="session")
def model(demo):
    return TaskModel.learn(demo, stiffness=K)


@pytest.fixture(scope="session")
def teleop_model():
    """A model learnt from the simulated teleoperated demonstration (seed 0), as `tadmp demo` does."""
    pytest.importorskip("mujoco")
    import numpy as np

    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    return TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness))
