"""One simulated execution of a model, from the command line's options."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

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
    executor_settings: tuple[tuple[str, Any], ...] = ()
    """The executor's other settings (:class:`tadmp.ExecutorConfig`), by name, over its
    defaults."""
    fault: str | None = None
    """``KIND[@START[:DURATION]]`` (:mod:`tadmp.sim.faults`)."""

    @classmethod
    def in_mm(
        cls, *, offset_mm: float = 0.0, goal_mm: Sequence[float] | None = None, **fields: Any
    ) -> SimCase:
        """The case of a grasp offset and a goal in millimetres (the command line's units); the
        other fields as :class:`SimCase` names them."""
        goal = None if goal_mm is None else tuple(1e-3 * float(v) for v in goal_mm)
        return cls(offset_m=1e-3 * offset_mm, goal=goal, **fields)  # type: ignore[arg-type]

    @property
    def offset_mm(self) -> float:
        """The grasp offset in mm (to the picometre: the millimetres it was given in)."""
        return round(1e3 * self.offset_m, 9)

    @property
    def goal_mm(self) -> tuple[float, ...] | None:
        """The goal in mm (to the picometre), or None: the model's."""
        return None if self.goal is None else tuple(round(1e3 * v, 9) for v in self.goal)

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
        "offset_mm": case.offset_mm,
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
