"""One simulated execution of a model, from the command line's options."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tadmp.config import EXECUTOR, SIM
from tadmp.executor import Executor
from tadmp.model import TaskModel
from tadmp.sim.env import PegInHoleEnv, SensorParams
from tadmp.sim.faults import parse_fault
from tadmp.sim.robot import SimRobot, SimRun
from tadmp.sim.scene import SceneParams

__all__ = ["SimCase", "run_case"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class SimCase:
    """A simulated execution: grasp offset (m) at an angle (deg), grasp yaw (deg, about the
    insertion axis), goal, friction, noise, seed, the executor's recovery strategy rule."""

    offset_m: float = 0.0
    direction_deg: float = 0.0
    yaw_deg: float = 0.0
    goal: tuple[float, float, float] | None = None
    friction: float = SIM.friction
    noise_n: float = SIM.noise_n
    seed: int = SIM.seed
    recovery: bool = True
    recovery_params: tuple[tuple[str, object], ...] = ()
    strategy: str = EXECUTOR.strategy
    executor_settings: tuple[tuple[str, object], ...] = ()
    """The executor's other settings (:class:`tadmp.ExecutorConfig`), by name, over its
    defaults."""
    fault: str | None = None
    """``KIND[@START[:DURATION]]`` (:mod:`tadmp.sim.faults`)."""

    @property
    def grasp_offset(self) -> tuple[float, float]:
        a = math.radians(self.direction_deg)
        return (self.offset_m * math.cos(a), self.offset_m * math.sin(a))


def run_case(
    model: TaskModel,
    case: SimCase,
    *,
    start: FloatArray | None = None,
    scene: SceneParams | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimRun:
    """Run ``model`` in the simulator under ``case``; the fixture follows the case's goal.

    ``start`` defaults to the DMP's demonstrated start (the same home pose for any goal).
    """
    base = scene or SceneParams()
    goal = tuple(model.goal) if case.goal is None else case.goal
    sc = base.with_(goal=tuple(float(v) for v in goal), grasp_offset=case.grasp_offset,
                    grasp_yaw=math.radians(case.yaw_deg), friction=case.friction)  # fmt: skip
    env = PegInHoleEnv(sc, SensorParams(noise_n=case.noise_n), seed=case.seed)
    fault = None if case.fault is None else parse_fault(case.fault)
    p0 = model.dmp.start_ if start is None else np.asarray(start, dtype=np.float64)
    workspace = None
    if fault is not None and fault.kind == "workspace":  # a box that ends 10 mm above the goal
        workspace = np.array([[-2.0, -2.0, goal[2] + 0.01], [2.0, 2.0, 2.0]])
    ex = Executor(model, goal=np.array(goal), recovery=case.recovery, recovery_params=dict(case.recovery_params),
                  workspace=workspace, strategy=case.strategy,
                  **dict(case.executor_settings))  # fmt: skip
    injector = None if fault is None or fault.kind == "workspace" else fault.injector()
    run = SimRobot(env, fault=injector).run(ex, p0, progress=progress)
    run.summary["case"] = {
        "offset_mm": 1e3 * case.offset_m,
        "direction_deg": case.direction_deg,
        "yaw_deg": case.yaw_deg,
        "strategy": case.strategy,
        "goal_mm": [1e3 * v for v in goal],
        "friction": case.friction,
        "noise_n": case.noise_n,
        "seed": case.seed,
        "recovery": case.recovery,
        "fault": None if fault is None else str(fault),
    }
    return run
