from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fake_robot import K
from synthetic import synthetic_demo
from tadmp import TaskModel

# With pytest-xdist (the README's test command runs two workers, --dist loadgroup), the tests of
# one group run one after another on one worker. One group holds every test that talks DDS and
# the two files that start a local Ray instance (and build the quick evaluation once): a loopback
# scenario's processes must keep 1 kHz, so they never share the cores with Ray's workers or with
# another scenario, and never share a domain.
GROUPS = {"tests/ros2/": "ros2+ray", "tests/eval/test_evaluate.py": "ros2+ray",
          "tests/eval/test_cluster.py": "ros2+ray"}  # fmt: skip


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        for prefix, group in GROUPS.items():
            if item.nodeid.startswith(prefix):
                item.add_marker(pytest.mark.xdist_group(group))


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
