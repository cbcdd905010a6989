"""The paper's peg-in-hole scene as MuJoCo XML, built from parameters.

A 33 x 33 mm square peg (an 8-vertex convex mesh: a box geom flickers between 1 and 4 contacts)
into a square hole of 33 + 2 * clearance mm, ``hole_depth`` deep, with no chamfer, in a rigid
fixture centred under the goal. The tool frame (TCP) is the nominal peg tip: at full insertion the
TCP is at the goal and the tip is ``insertion_depth`` below the hole's top surface. The peg is held
with a grasp offset (dx, dy) and a yaw error, which the robot does not know: the failure cause.

The end effector hangs on three slide joints (and optionally three hinges for rotational compliance)
driven by position actuators with gravity compensation: a Cartesian impedance controller whose
setpoint is the actuator's ``ctrl``. The wrist's own weight is compensated; the peg's is held by
the controller as a robot told its payload holds it (the environment applies ``m g`` to the
wrist), so that the flange sensor reads the part's weight, as a real one does. The environment's
tare at rest removes it, and a part that leaves the gripper shows as the tool growing lighter. Contact
settings come from a feasibility study of this scene: ``implicitfast``, elliptic cones,
multi-CCD, zero margin, ``solref 0.01 1``, ``solimp 0.95 0.99 0.001``. Constraint islands are
off: the scene has one moving body, so there is one island and the solution is the same bit for
bit without the search for islands (``benchmarks/contact_instructions.py`` measures the step).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive, check_range
from tadmp.config import SIM
from tadmp.errors import ConfigError

__all__ = ["SceneParams", "build_scene_xml"]

FloatArray = NDArray[np.float64]

PAPER_GOAL = (-0.400, 0.000, 0.200)


@dataclass(frozen=True)
class SceneParams:
    """Geometry, robot and contact parameters of the simulated set-up (SI units).

    Attributes
    ----------
    goal : (3,) tuple
        TCP position at full insertion (m); the fixture follows it.
    peg_size : float
        Side of the square peg (m), 33 mm in the paper.
    clearance : float
        Gap per side between peg and hole (m), 1 mm in the paper.
    hole_depth, insertion_depth : float
        Depth of the hole and of full insertion below the top surface (m).
    peg_length : float
        Peg length below the flange (m).
    grasp_offset : (2,) tuple
        Peg displacement in the gripper, x and y (m).
    grasp_yaw : float
        Peg rotation about z in the gripper (rad).
    friction : float
        Sliding friction coefficient.
    stiffness, damping : (3,) tuple
        Translational impedance (N/m, N s/m).
    rot_stiffness, rot_damping : float or None
        Rotational compliance about x, y, z (N m/rad, N m s/rad); ``None`` holds orientation rigid.
    peg_mass : float
        Peg mass (kg).
    timestep : float
        Physics step (s); the controller runs at 1 kHz.
    fixture_dz : float
        The fixture's height from where the goal puts it (m, + up): a fixture displaced from
        the demonstrated one, which the robot does not know.
    debris_depth : float or None
        Debris fills the hole from its floor up to this depth below the top surface (m): a
        blocked hole; ``None``: a clear hole.
    peg_present : bool
        The gripper holds the peg; ``False``: an empty gripper (the peg is drawn, but nothing
        touches it).
    grasp_tilt : (2,) tuple
        The peg's roll and pitch in the gripper (rad, about the tool's x and y): a tilted grasp.
    press_limit_n : float or None
        The controller's force along z saturates at this (N, either way), as a robot's whose
        Cartesian controller clips its force (a cobot's contact-force limit, a soft impedance):
        a part on the rim then presses no harder than this however far its setpoint goes;
        ``None``: no limit.
    drop_at_s : float or None
        The part leaves the gripper this long after the reset (s, the execution's time): from
        then on its weight no longer loads the flange sensor and nothing touches it, as when a
        part falls from the fingers; ``None``: held throughout.
    grip_n : float or None
        The fingers hold the part along its axis against a push of up to this (N) beyond its
        weight: a harder push slides it up into the gripper (dry friction), by at most
        ``slip_range``; it stays where it slid. MuJoCo's dry friction is a soft constraint: under
        a push below the grip the part creeps (3.6 mm in 1 s of a 20 N press on a 100 N grip).
        ``None``: a rigid grasp.
    slip_range : float
        How far the part can slide up in the fingers (m), until it meets the palm.
    """

    goal: tuple[float, float, float] = PAPER_GOAL
    peg_size: float = 0.033
    clearance: float = 0.001
    hole_depth: float = 0.032
    insertion_depth: float = 0.030
    peg_length: float = 0.060
    grasp_offset: tuple[float, float] = (0.0, 0.0)
    grasp_yaw: float = 0.0
    friction: float = SIM.friction
    stiffness: tuple[float, float, float] = (3000.0, 3000.0, 2000.0)
    damping: tuple[float, float, float] = (120.0, 120.0, 100.0)
    rot_stiffness: float | None = 100.0
    rot_damping: float = 1.0
    peg_mass: float = 0.18
    timestep: float = 0.001
    fixture_dz: float = 0.0
    debris_depth: float | None = None
    peg_present: bool = True
    grasp_tilt: tuple[float, float] = (0.0, 0.0)
    press_limit_n: float | None = None
    drop_at_s: float | None = None
    grip_n: float | None = None
    slip_range: float = 0.025

    def validated(self) -> SceneParams:
        """Check ranges; raise ConfigError naming the parameter."""
        check_positive(self.peg_size, "peg_size")
        check_range(self.clearance, "clearance", 0.0, 0.02)
        check_positive(self.hole_depth, "hole_depth")
        check_range(self.insertion_depth, "insertion_depth", 0.0, self.hole_depth)
        check_range(self.friction, "friction", 0.0, 3.0)
        check_positive(self.timestep, "timestep")
        if len(self.goal) != 3 or len(self.grasp_offset) != 2:
            raise ConfigError("goal must have 3 values and grasp_offset 2")
        for k in (*self.stiffness, *self.damping):
            check_positive(k, "stiffness/damping")
        check_range(self.fixture_dz, "fixture_dz", -0.02, 0.02)
        if self.debris_depth is not None:
            check_range(self.debris_depth, "debris_depth", 0.0, self.hole_depth)
        if len(self.grasp_tilt) != 2:
            raise ConfigError("grasp_tilt must have 2 values (roll, pitch)")
        for a in self.grasp_tilt:
            check_range(a, "grasp_tilt", -0.2, 0.2)
        if self.press_limit_n is not None:
            check_positive(self.press_limit_n, "press_limit_n")
        if self.drop_at_s is not None:
            check_range(self.drop_at_s, "drop_at_s", 0.0, 3600.0)
        if self.grip_n is not None:
            check_positive(self.grip_n, "grip_n")
        check_range(self.slip_range, "slip_range", 0.0, self.peg_length / 2)
        lim = self.peg_size / 2
        if max(abs(self.grasp_offset[0]), abs(self.grasp_offset[1])) > lim:
            raise ConfigError(f"grasp_offset must be within +-{lim} m, got {self.grasp_offset}")
        return self

    def with_(self, **changes: object) -> SceneParams:
        return replace(self, **changes)  # type: ignore[arg-type]

    @property
    def z_top(self) -> float:
        """Height of the hole's top surface (m)."""
        return self.goal[2] + self.insertion_depth + self.fixture_dz

    @property
    def hole_size(self) -> float:
        return self.peg_size + 2 * self.clearance


def build_scene_xml(p: SceneParams) -> str:
    """MuJoCo XML of the scene (see the module docstring)."""
    p = p.validated()
    h = p.peg_size / 2
    L = p.peg_length
    verts = " ".join(f"{x:.6f} {y:.6f} {z:.6f}" for x in (-h, h) for y in (-h, h) for z in (0.0, L))
    half_hole = p.hole_size / 2
    wall = 0.035  # wall thickness: room for an 8 mm spiral around the hole
    top = p.z_top
    floor_z = top - p.hole_depth
    gx, gy, _ = p.goal
    wh = (top - floor_z) / 2  # wall half height above the floor
    wz = floor_z + wh
    span = half_hole + wall
    walls = [
        ("wall_px", (gx + half_hole + wall / 2, gy), (wall / 2, span)),
        ("wall_nx", (gx - half_hole - wall / 2, gy), (wall / 2, span)),
        ("wall_py", (gx, gy + half_hole + wall / 2), (half_hole, wall / 2)),
        ("wall_ny", (gx, gy - half_hole - wall / 2), (half_hole, wall / 2)),
    ]
    if p.debris_depth is not None:  # a block from the floor up to debris_depth below the top
        dh = (p.hole_depth - p.debris_depth) / 2
        walls_debris = (f'      <geom name="debris" type="box" pos="{gx:.6f} {gy:.6f} '
                        f'{floor_z + dh:.6f}" size="{half_hole:.6f} {half_hole:.6f} {dh:.6f}" '
                        'class="fixture" rgba=".55 .4 .3 1"/>\n')  # fmt: skip
    else:
        walls_debris = ""
    wall_xml = walls_debris + "\n".join(
        f'      <geom name="{n}" type="box" pos="{x:.6f} {y:.6f} {wz:.6f}" '
        f'size="{sx:.6f} {sy:.6f} {wh:.6f}" class="fixture"/>'
        for n, (x, y), (sx, sy) in walls
    )
    kx, ky, kz = p.stiffness
    dx, dy, dz = p.damping
    hinges = ""
    rot_act = ""
    if p.rot_stiffness is not None:
        hinges = "\n".join(
            f'      <joint name="r{a}" type="hinge" axis="{ax}" damping="0"/>'
            for a, ax in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1"))
        )
        rot_act = "\n".join(
            f'    <position name="ar{a}" joint="r{a}" kp="{p.rot_stiffness}" kv="{p.rot_damping}"/>'
            for a in "xyz"
        )
    ox, oy = p.grasp_offset
    press = ("" if p.press_limit_n is None else
             f' forcelimited="true" forcerange="{-p.press_limit_n} {p.press_limit_n}"')  # fmt: skip
    friction = f"{p.friction} 0.005 0.0001"
    roll, pitch = p.grasp_tilt
    # a grasp by friction: the peg slides up its own axis past the grip (from 0: it cannot fall)
    slip = ("" if p.grip_n is None else
            f'        <joint name="slip" type="slide" axis="0 0 1" range="0 {p.slip_range}" '
            f'frictionloss="{p.grip_n}" damping="5" armature="0.01" '
            'solreflimit="0.002 1" solreffriction="0.0005 1"/>\n')  # fmt: skip
    # an empty gripper: the peg is drawn faintly and nothing touches it
    peg_look = (
        'rgba=".2 .4 .9 1"' if p.peg_present else 'rgba=".2 .4 .9 .15" contype="0" conaffinity="0"'
    )

    return f"""<mujoco model="tadmp_peg_in_hole">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{p.timestep}" integrator="implicitfast" cone="elliptic" impratio="1"
          solver="Newton" iterations="50" tolerance="1e-8">
    <flag multiccd="enable" island="disable"/>
  </option>
  <asset><mesh name="pegmesh" vertex="{verts}"/></asset>
  <default>
    <geom condim="3" friction="{friction}" solref="0.01 1" solimp="0.95 0.99 0.001"
          margin="0" gap="0"/>
    <default class="fixture"><geom rgba=".75 .75 .78 1"/></default>
    <default class="visual"><geom contype="0" conaffinity="0" group="2"/></default>
  </default>
  <worldbody>
    <light pos="{gx} {gy} 1.0"/>
    <geom name="table" type="plane" pos="{gx} {gy} {floor_z - 0.01:.6f}" size="0.4 0.4 0.01"
          rgba=".85 .85 .85 1"/>
    <body name="fixture" pos="0 0 0">
      <geom name="floor" type="box" pos="{gx} {gy} {floor_z - 0.005:.6f}"
            size="{span:.6f} {span:.6f} 0.005" class="fixture"/>
{wall_xml}
    </body>
    <body name="ee" pos="0 0 0" gravcomp="1">
      <joint name="x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0"/>
      <joint name="z" type="slide" axis="0 0 1" damping="0"/>
{hinges}
      <site name="tcp" pos="0 0 0" size="0.002"/>
      <geom class="visual" type="cylinder" pos="0 0 {L + 0.02}" size="0.03 0.02" mass="1.0"/>
      <body name="peg" pos="{ox} {oy} 0" euler="{roll} {pitch} {p.grasp_yaw}">
{slip}        <site name="ft" pos="0 0 {L}" size="0.003"/>
        <site name="tip" pos="0 0 0" size="0.002"/>
        <geom name="peg" type="mesh" mesh="pegmesh" mass="{p.peg_mass}" {peg_look}/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <position name="ax" joint="x" kp="{kx}" kv="{dx}" ctrllimited="false"/>
    <position name="ay" joint="y" kp="{ky}" kv="{dy}" ctrllimited="false"/>
    <position name="az" joint="z" kp="{kz}" kv="{dz}" ctrllimited="false"{press}/>
{rot_act}
  </actuator>
  <sensor>
    <force name="F" site="ft"/>
    <torque name="T" site="ft"/>
  </sensor>
</mujoco>
"""
