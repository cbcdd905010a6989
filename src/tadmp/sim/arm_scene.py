"""The robosuite arm scene's parameters: which arm, the task's sizes on robosuite's table, the
grasp, robosuite's controller gains, and the physics settings tadmp chooses (see
:mod:`tadmp.sim.arm`, which builds the environment from them)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

from tadmp._validation import check_positive, check_range
from tadmp.config import SIM
from tadmp.errors import ConfigError
from tadmp.sim.scene import SceneParams

__all__ = [
    "AIM_FEEDBACK_S",
    "ARMS",
    "ARM_GRIPPERS",
    "FIXTURE_CONTACT",
    "GRASP_MOVE_M",
    "GRASP_TILT_DEG",
    "INSTALL",
    "LOST_MOVE_M",
    "LOST_TILT_DEG",
    "PEG_CONTACT",
    "PROBE_N",
    "TABLE_TOP",
    "ArmScene",
]

ARMS = {"panda": "Panda", "ur5e": "UR5e"}
"""The arms tadmp runs on in robosuite: its name here (``SimConfig.robot``'s choices but
``scene``) and robosuite's."""

ARM_GRIPPERS: dict[str, tuple[str, float | None]] = {
    "panda": ("default", None),
    "ur5e": ("PandaGripper", 60.0),
}
"""Each arm's gripper and grip force (N per finger; None: robosuite's model's), as
:meth:`ArmScene.for_robot` sets them. The Panda keeps its own hand at robosuite's 20 N. robosuite's
model of the UR5e's Robotiq 2F-85 does not hold the 33 mm peg: it turns 1.8-3.3 deg in its
fingers under a 1 N push at the tip, and with a stronger grip the closing linkage tilts it by
10 deg before the task starts; the UR5e carries robosuite's Panda hand instead, at 60 N a
finger, with which its demonstration's peg stays within 0.2 deg of where the fingers closed."""

AIM_FEEDBACK_S = 1.0
"""How fast the simulated operator corrects the aim for the arm's lag (s,
:func:`tadmp.sim.teleop.demonstrate`)."""

TABLE_TOP = 0.8
"""robosuite's table top height (m), where the fixture stands."""

PROBE_N = 3.0
"""The force (N) that identifies the arm's stiffness at the TCP."""

GRASP_TILT_DEG = 3.0
GRASP_MOVE_M = 0.003
"""How far the peg may turn (deg) and move (m) in the fingers once they close on it; beyond,
the grasp is refused (:meth:`ArmPegInHoleEnv.reset`)."""

LOST_TILT_DEG = 30.0
LOST_MOVE_M = 0.02
"""Past this turn from the gripper's axis (deg) or this move in the fingers (m, more than the
Panda hand's 16 mm pads), the fingers have lost the peg (:attr:`ArmPegInHoleEnv.holding`)."""

INSTALL = (
    "the arm scenes need robosuite, in an environment of their own (it needs MuJoCo 3 and numpy "
    '< 2): python3 -m venv .venv-arm && . .venv-arm/bin/activate && pip install -e ".[arm]"'
)


PEG_CONTACT = {"solref": (0.002, 1.0), "solimp": (0.99, 0.999, 0.001), "solmix": 1000.0}
"""The peg's contact parameters (MuJoCo's ``solref``, ``solimp``; ``solmix`` makes them the
peg's in every pair): a 2 ms time constant (the shortest a 1 ms step allows) and a hard
impedance, a metal peg in metal fingers. With softer ones the peg held by the Panda's two 16 mm
finger pads turned in them under the rim's friction over a demonstration's search of 20 s, so that
the tool reached the hole and the peg's tip did not; short pushes do not show it
(``python benchmarks/arm_grasp.py`` holds each force 0.3 s)."""

FIXTURE_CONTACT = {"solref": (0.01, 1.0), "solimp": (0.95, 0.99, 0.001), "solmix": 1e6}
"""The fixture's contact parameters, tadmp's own scene's (``solmix`` makes them the fixture's
in its pairs with the peg): the peg's hard contact is for the fingers; against the fixture it
made the first touch of a demonstration a spike several times the demonstrated press, which
then set the force margin."""


@dataclass(frozen=True)
class ArmScene:
    """The task on an arm (SI units). Sizes as :class:`~tadmp.sim.scene.SceneParams`' (the
    paper's: a 33 mm square peg, 1 mm clearance per side, a hole 32 mm deep, full insertion at
    30 mm); the hole's centre at ``hole_xy`` on robosuite's table, its top ``fixture_height``
    above it.

    Attributes
    ----------
    robot : str
        ``panda`` or ``ur5e`` (:data:`ARMS`).
    gripper : str
        robosuite's gripper on it (``default``: the arm's own, the Panda's parallel gripper, the
        UR5e's Robotiq 2F-85).
    grasp_offset : (2,) tuple
        Where the fingers close on the peg, off its centre, in the TCP frame's x and y at the
        start (m): the peg sits that far off the TCP.
    grasp_yaw : float
        The peg's rotation about the gripper's axis (rad).
    peg_length, grip_depth : float
        The peg's length and how much of it is between the fingers (m).
    kp, damping_ratio : float
        robosuite's OSC_POSE gains (its defaults: kp 150 1/s^2, critically damped); with the
        arm's operational-space inertia they make a stiffness of a few thousand N/m at the
        task's pose, as tadmp's own scene has.
    control_freq : int
        Control rate (Hz); the physics steps at the same period (robosuite's
        ``SIMULATION_TIMESTEP``).
    noise_n, torque_noise_nm : float
        Standard deviation of the flange sensor's Gaussian noise (N, N m).
    fixture_dz, debris_depth, peg_present : as :class:`~tadmp.sim.scene.SceneParams`' (a
        fixture higher or lower than taught, a blocked hole, an empty gripper).
    peg_contact, fixture_contact : dict
        The contact parameters of the peg (:data:`PEG_CONTACT`) and of the fixture
        (:data:`FIXTURE_CONTACT`).
    grip_force : float or None
        The fingers' force limit (N per finger): the gain and force range of robosuite's
        gripper model's finger actuators, scaled to it; None: robosuite's own (the Panda hand's
        is 20 N). A gripper without a force limit takes None only.
    noslip_iterations : int
        MuJoCo's no-slip pass after each step's solve (0: off, MuJoCo's and robosuite's
        default). Soft friction lets a grasp creep under a load below its friction limit: without
        the pass the peg, pressed on the rim by a few newtons during the search, crept across
        the Panda's fingers by millimetres, so that the TCP reached the hole and the peg did
        not.
    """

    robot: str = "panda"
    gripper: str = "default"
    hole_xy: tuple[float, float] = (0.0, 0.0)
    fixture_height: float = 0.04
    # the paper's task, as tadmp's own scene declares it
    peg_size: float = SceneParams.peg_size
    clearance: float = SceneParams.clearance
    hole_depth: float = SceneParams.hole_depth
    insertion_depth: float = SceneParams.insertion_depth
    peg_length: float = 0.08
    grip_depth: float = 0.02
    grasp_offset: tuple[float, float] = SceneParams.grasp_offset
    grasp_yaw: float = SceneParams.grasp_yaw
    friction: float = SceneParams.friction
    peg_mass: float = SceneParams.peg_mass
    kp: float = 150.0
    damping_ratio: float = 1.0
    control_freq: int = 1000
    noise_n: float = SIM.noise_n
    torque_noise_nm: float = SIM.torque_noise_nm
    fixture_dz: float = 0.0
    debris_depth: float | None = None
    peg_present: bool = True
    peg_contact: dict[str, Any] = field(default_factory=lambda: dict(PEG_CONTACT))
    fixture_contact: dict[str, Any] = field(default_factory=lambda: dict(FIXTURE_CONTACT))
    grip_force: float | None = None
    noslip_iterations: int = 5

    @classmethod
    def for_robot(cls, robot: str, **changes: Any) -> ArmScene:
        """The scene on ``robot`` with its gripper and grip force (:data:`ARM_GRIPPERS`), and
        ``changes`` over them."""
        if robot not in ARM_GRIPPERS:
            raise ConfigError(f"robot must be one of {list(ARMS)}, got {robot!r}")
        gripper, force = ARM_GRIPPERS[robot]
        return cls(robot=robot, gripper=gripper, grip_force=force).with_(**changes)

    def validated(self) -> ArmScene:
        """Check ranges; raise ConfigError naming the parameter."""
        if self.robot not in ARMS:
            raise ConfigError(f"robot must be one of {list(ARMS)}, got {self.robot!r}")
        check_positive(self.peg_size, "peg_size")
        check_range(self.clearance, "clearance", 0.0, 0.02)
        check_range(self.insertion_depth, "insertion_depth", 0.0, self.hole_depth)
        check_range(self.hole_depth, "hole_depth", 0.0, self.fixture_height)
        check_range(self.fixture_height, "fixture_height", self.hole_depth, 0.3)
        for v in self.hole_xy:  # on robosuite's 0.8 m table, within the arm's reach
            check_range(v, "hole_xy", -0.25, 0.25)
        check_range(self.grip_depth, "grip_depth", 0.005, self.peg_length - self.hole_depth)
        check_range(self.friction, "friction", 0.0, 3.0)
        check_positive(self.kp, "kp")
        check_positive(self.damping_ratio, "damping_ratio")
        check_range(float(self.control_freq), "control_freq", 20.0, 2000.0)
        check_range(self.fixture_dz, "fixture_dz", -0.02, 0.02)
        if self.debris_depth is not None:
            check_range(self.debris_depth, "debris_depth", 0.0, self.hole_depth)
        lim = self.peg_size / 2
        if max(abs(self.grasp_offset[0]), abs(self.grasp_offset[1])) > lim:
            raise ConfigError(f"grasp_offset must be within +-{lim} m, got {self.grasp_offset}")
        check_range(self.grasp_yaw, "grasp_yaw", -math.pi / 4, math.pi / 4)
        if self.grip_force is not None:
            check_range(self.grip_force, "grip_force", 1.0, 200.0)
        return self

    def with_(self, **changes: object) -> ArmScene:
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def z_top(self) -> float:
        """Height of the hole's top surface (m), where the fixture really is."""
        return TABLE_TOP + self.fixture_height + self.fixture_dz

    @property
    def hole_size(self) -> float:
        return self.peg_size + 2 * self.clearance

    @property
    def goal(self) -> tuple[float, float, float]:
        """The TCP at full insertion into the fixture where it was taught (m)."""
        x, y = self.hole_xy
        return (x, y, TABLE_TOP + self.fixture_height - self.insertion_depth)

    def geometry(self) -> dict[str, Any]:
        """The task's sizes for :class:`tadmp.sim.arm_task.PegHoleTask`."""
        return {"peg_size": self.peg_size, "peg_length": self.peg_length,
                "hole_size": self.hole_size, "hole_depth": self.hole_depth,
                "fixture_xy": self.hole_xy, "fixture_height": self.fixture_height + self.fixture_dz,
                "friction": self.friction, "peg_mass": self.peg_mass,
                "debris_depth": self.debris_depth, "peg_contact": self.peg_contact,
                "fixture_contact": self.fixture_contact, "table_top": TABLE_TOP}  # fmt: skip
