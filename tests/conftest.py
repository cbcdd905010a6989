from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fake_robot import K
from synthetic import synthetic_demo
from tadmp import TaskModel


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
