"""One simulated execution of a model, from the command line's options."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from tadmp.config import EXECUTOR, SIM
from tadmp.executor import Executor
from tadmp.model import TaskModel
from tadmp.sim.env import PegInHoleEnv, SensorParams
from tadmp.sim.faults import parse_fault
from tadmp.sim.robot import SimEnvironment, SimRobot, SimRun
from tadmp.sim.scene import SceneParams

if TYPE_CHECKING:
    from tadmp.sim.arm import ArmPegInHoleEnv

__all__ = ["SCENE_FAILURES", "SimCase", "arm_env", "run_case"]

SCENE_FAILURES = ("no_peg", "dropped", "slip", "blocked", "fixture_high", "fixture_low", "tilt",
                  "light_contact")  # fmt: skip
"""Failures of the scene rather than of the grasp's position: an empty gripper, a part that
drops from the gripper during the execution, a part that slides up in the fingers under the
press (a grasp by friction), a hole blocked by debris, a fixture higher or lower
than demonstrated, a tilted grasp, a part resting on the rim under a controller that clips its
force (:attr:`SimCase.failure`)."""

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
    fixture_dz_m: float = 1e-3 * SIM.fixture_dz_mm
    """The fixture's height from the demonstrated one (m, + up)."""
    debris_m: float | None = None
    """Debris blocks the hole this far below its top (m); None: a clear hole."""
    peg: bool = SIM.peg
    """The gripper holds the peg."""
    roll_deg: float = SIM.roll_deg
    pitch_deg: float = SIM.pitch_deg
    """The peg's grasp tilt about the tool's x and y axes (deg)."""
    robot: str = SIM.robot
    """``scene`` (tadmp's own) or a robosuite arm (:data:`tadmp.sim.arm_scene.ARMS`)."""
    press_limit_n: float | None = SIM.press_limit_n
    """The scene's controller clips its force along z at this (N); None: no limit."""
    drop_s: float | None = SIM.drop_s
    """The part drops from the gripper this long into the execution (s); None: it stays."""
    grip_n: float | None = SIM.grip_n
    """The fingers hold the part along its axis against this push beyond its weight (N); a harder
    one slides it up in them. None: a rigid grasp."""

    @classmethod
    def in_mm(
        cls,
        *,
        offset_mm: float = 0.0,
        goal_mm: Sequence[float] | None = None,
        fixture_dz_mm: float = 0.0,
        debris_mm: float | None = None,
        **fields: Any,
    ) -> SimCase:
        """The case of a grasp offset, a goal, a fixture height and a debris depth in millimetres
        (the command line's units); the other fields as :class:`SimCase` names them."""
        goal: tuple[float, float, float] | None = None
        if goal_mm is not None:
            x, y, z = (1e-3 * float(v) for v in goal_mm)
            goal = (x, y, z)
        debris = None if debris_mm is None else 1e-3 * debris_mm
        return cls(offset_m=1e-3 * offset_mm, goal=goal, fixture_dz_m=1e-3 * fixture_dz_mm,
                   debris_m=debris, **fields)  # fmt: skip

    @property
    def offset_mm(self) -> float:
        """The grasp offset in mm (to the picometre: the millimetres it was given in)."""
        return round(1e3 * self.offset_m, 9)

    @property
    def goal_mm(self) -> tuple[float, ...] | None:
        """The goal in mm (to the picometre), or None: the model's."""
        return None if self.goal is None else tuple(round(1e3 * v, 9) for v in self.goal)

    @property
    def failure(self) -> str | None:
        """The scene's failure class (:data:`SCENE_FAILURES`) from the case's fields, else None
        (a grasp offset and a grasp yaw are failures of their own that a search recovers)."""
        if not self.peg:
            return "no_peg"
        if self.drop_s is not None:
            return "dropped"
        if self.grip_n is not None:
            return "slip"
        if self.debris_m is not None:
            return "blocked"
        if self.fixture_dz_m > 0:
            return "fixture_high"
        if self.fixture_dz_m < 0:
            return "fixture_low"
        if self.roll_deg or self.pitch_deg:
            return "tilt"
        if self.press_limit_n is not None and self.offset_m > SceneParams().clearance:
            return "light_contact"  # on the rim, and pressing no harder than the limit
        return None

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
    On a robosuite arm (``case.robot``) the grasp tilt is not simulated (the fingers set the
    grasp) and ``scene`` does not apply; the summary then carries
    :attr:`~tadmp.types.RunSummary.grasp_drift`.
    """
    goal = tuple(float(v) for v in (model.goal if case.goal is None else case.goal))
    env: SimEnvironment
    if case.robot != "scene":
        env = arm = arm_env(case.robot, case, goal)
    else:
        sc = (scene or SceneParams()).with_(
            goal=goal, grasp_offset=case.grasp_offset, grasp_yaw=math.radians(case.yaw_deg),
            friction=case.friction, fixture_dz=case.fixture_dz_m, debris_depth=case.debris_m,
            peg_present=case.peg, press_limit_n=case.press_limit_n, drop_at_s=case.drop_s, grip_n=case.grip_n,
            grasp_tilt=(math.radians(case.roll_deg), math.radians(case.pitch_deg)))  # fmt: skip
        env = scene_env = PegInHoleEnv(sc, SensorParams(noise_n=case.noise_n), seed=case.seed)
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
        "fixture_dz_mm": round(1e3 * case.fixture_dz_m, 9),
        "debris_mm": None if case.debris_m is None else round(1e3 * case.debris_m, 9),
        "peg": case.peg,
        "roll_deg": case.roll_deg,
        "pitch_deg": case.pitch_deg,
        "press_limit_n": case.press_limit_n,
        "drop_s": case.drop_s,
        "grip_n": case.grip_n,
        "scene_failure": case.failure,
        "robot": case.robot,
    }
    if case.robot != "scene":  # the peg is held by friction: how far it moved in the fingers
        axial, lateral, turned = arm.grasp_drift()
        run.summary["grasp_drift"] = {"axial_mm": 1e3 * axial, "lateral_mm": 1e3 * lateral,
                                      "yaw_deg": math.degrees(turned)}  # fmt: skip
    elif case.grip_n is not None:  # the peg slides along its axis only
        run.summary["grasp_drift"] = {"axial_mm": 1e3 * scene_env.slipped(), "lateral_mm": 0.0,
                                      "yaw_deg": 0.0}  # fmt: skip
    return run


def arm_env(robot: str, case: SimCase, goal: Sequence[float]) -> ArmPegInHoleEnv:
    """The robosuite arm ``robot``'s scene under ``case``, its fixture under ``goal`` (3,) (m):
    the hole's centre at the goal's x and y, the fixture's height such that full insertion puts
    the TCP at its z."""
    from tadmp.errors import ConfigError
    from tadmp.sim.arm import ArmPegInHoleEnv
    from tadmp.sim.arm_scene import TABLE_TOP, ArmScene

    if case.roll_deg or case.pitch_deg:
        raise ConfigError("a tilted grasp is not simulated on an arm: the fingers set the grasp")
    if case.press_limit_n is not None:
        raise ConfigError("press_limit_n is tadmp's own scene's: an arm's force is robosuite's "
                          "controller's")  # fmt: skip
    if case.grip_n is not None:
        raise ConfigError("grip_n is tadmp's own scene's: on an arm the fingers' friction holds "
                          "the part, and how it slips is robosuite's physics")  # fmt: skip
    if case.drop_s is not None:
        raise ConfigError("drop_s is tadmp's own scene's: on an arm the fingers hold the part, "
                          "and what they drop is robosuite's physics")  # fmt: skip
    base = ArmScene.for_robot(robot)
    height = float(goal[2]) + base.insertion_depth - TABLE_TOP
    scene = base.with_(hole_xy=(float(goal[0]), float(goal[1])), fixture_height=height,
                       grasp_offset=case.grasp_offset, grasp_yaw=math.radians(case.yaw_deg),
                       friction=case.friction, fixture_dz=case.fixture_dz_m,
                       debris_depth=case.debris_m, peg_present=case.peg,
                       noise_n=case.noise_n)  # fmt: skip
    return ArmPegInHoleEnv(scene, seed=case.seed)
