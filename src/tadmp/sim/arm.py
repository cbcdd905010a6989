"""ArmPegInHoleEnv: the peg-in-hole task on a robosuite arm (Panda, UR5e), under robosuite's own
operational-space controller, seen as tadmp sees a real robot.

The same physics-only interface as :class:`tadmp.sim.env.PegInHoleEnv` (``reset``, ``step``,
``observe``, the ground truth), so :class:`tadmp.sim.robot.SimRobot`, the teleoperated
demonstration and every experiment drive either. What differs is what a user's arm differs in:

- the arm has link dynamics and is driven by robosuite's OSC_POSE controller (absolute pose
  targets in the world frame), not by an ideal impedance; the environment identifies its
  stiffness at the TCP at the first start pose (:attr:`stiffness`), as a user would;
- the peg is held by the gripper's fingers by friction, not welded: where the fingers close on
  it sets the grasp offset and yaw, and under contact it may turn or slip (the ground truth
  reports it: :meth:`grasp_drift`);
- the wrench comes from the gripper's flange sensor (robosuite's ``force_ee`` and ``torque_ee``
  at ``ft_frame``), in the sensor's frame, with the weight of the gripper and the peg in it and
  Gaussian noise on it; tadmp's :class:`~tadmp.data.wrench.SensorModel` brings it to the world
  frame and tares it at rest, as the ROS 2 node does for a real sensor.

The TCP is the nominal peg tip, a fixed point of the hand (the robot does not know the grasp).
Its orientation is reported relative to the start's gripper-down pose (identity at the start,
as in tadmp's own scene). Ground truth (stage from contact and geometry, contact, tip depth)
as :class:`PegInHoleEnv`'s.

robosuite is an optional extra with its own environment (it needs MuJoCo 3 and numpy < 2):
building this environment without it is a :class:`~tadmp.errors.ConfigError` saying how to get it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.core.rotation import as_matrix
from tadmp.core.signal import minimum_jerk
from tadmp.data.wrench import SensorModel
from tadmp.errors import ConfigError
from tadmp.sim.arm_scene import (
    AIM_FEEDBACK_S,
    ARMS,
    GRASP_MOVE_M,
    GRASP_TILT_DEG,
    INSTALL,
    LOST_MOVE_M,
    LOST_TILT_DEG,
    PEG_CONTACT,
    PROBE_N,
    TABLE_TOP,
    ArmScene,
)
from tadmp.sim.env import INSERTED_M, GroundTruth
from tadmp.types import Observation

__all__ = ["ARMS", "PEG_CONTACT", "TABLE_TOP", "ArmPegInHoleEnv", "ArmScene", "arm_demonstration"]

FloatArray = NDArray[np.float64]


def _down(R: FloatArray) -> FloatArray:
    """The rotation nearest ``R`` (3, 3) whose z axis points straight down (-world z): ``R``
    turned by the smallest rotation that takes its z axis there."""
    z = R[:, 2]
    target = np.array([0.0, 0.0, -1.0])
    axis = np.cross(z, target)
    s, c = float(np.linalg.norm(axis)), float(z @ target)
    if s < 1e-12:
        return R.copy() if c > 0 else np.diag([1.0, -1.0, -1.0]) @ R
    k = axis / s
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    turn = np.eye(3) + s * K + (1 - c) * (K @ K)
    out: FloatArray = turn @ R
    return out


def _quat(R: FloatArray) -> FloatArray:
    """The unit quaternion (4,) (x, y, z, w) of the rotation ``R`` (3, 3)."""
    import mujoco

    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    return np.array([q[1], q[2], q[3], q[0]])


def _rotvec(R: FloatArray) -> FloatArray:
    """The rotation vector (3,) (rad) of ``R`` (3, 3): robosuite's absolute orientation input."""
    import mujoco

    q, r = np.empty(4), np.empty(3)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=np.float64).ravel())
    mujoco.mju_quat2Vel(r, q, 1.0)
    return r


class ArmPegInHoleEnv:
    """The task on a robosuite arm; see the module docstring.

    Parameters
    ----------
    scene : ArmScene
    seed : int or numpy.random.Generator
        Seeds the sensor noise.
    """

    def __init__(
        self, scene: ArmScene | None = None, seed: int | np.random.Generator | None = 0
    ) -> None:
        self.scene = (scene or ArmScene()).validated()
        self.rng = np.random.default_rng(seed)
        try:
            import mujoco
            import robosuite.macros as macros
            from robosuite.controllers import load_composite_controller_config

            from tadmp.sim.arm_task import PegHoleTask
        except ImportError as exc:
            raise ConfigError(f"{INSTALL} ({exc})") from None
        self._mj = mujoco
        self.control_dt = 1.0 / self.scene.control_freq
        macros.SIMULATION_TIMESTEP = self.control_dt  # one physics step per control step
        name = ARMS[self.scene.robot]
        cfg = load_composite_controller_config(controller="BASIC", robot=name)
        cfg["body_parts"]["right"].update(input_type="absolute", input_ref_frame="world",
                                          kp=float(self.scene.kp),
                                          damping_ratio=float(self.scene.damping_ratio))  # fmt: skip
        self.task = PegHoleTask(name, self.scene.geometry(), controller_configs=cfg,
                                gripper_types=self.scene.gripper,
                                has_renderer=False, has_offscreen_renderer=False,
                                use_camera_obs=False, control_freq=self.scene.control_freq,
                                horizon=10**9, ignore_done=True, hard_reset=False)  # fmt: skip
        self.task.reset()
        sim = self.task.sim
        # robosuite's MjSim wraps MuJoCo's MjModel and MjData without a public accessor, and
        # MuJoCo's functions (Jacobians, the mass matrix, velocities) need the structs themselves
        self.model, self.data = sim.model._model, sim.data._data  # noqa: SLF001
        self.model.opt.noslip_iterations = int(self.scene.noslip_iterations)
        if self.scene.grip_force is not None:
            self._set_grip_force(float(self.scene.grip_force))
        m = sim.model
        self._grip = m.site_name2id("gripper0_right_grip_site")
        self._ft = m.site_name2id("gripper0_right_ft_frame")
        self._f_adr = int(m.sensor_adr[m.sensor_name2id("gripper0_right_force_ee")])
        self._t_adr = int(m.sensor_adr[m.sensor_name2id("gripper0_right_torque_ee")])
        self._ft_body = int(m.site_bodyid[self._ft])
        self._peg_geoms = {m.geom_name2id(g) for g in self.task.peg.contact_geoms}
        self._fixture_geoms = {m.geom_name2id(g) for g in self.task.fixture.contact_geoms}
        self._peg_body = self.task.peg_body
        self._vel = np.zeros(6)
        self.t = 0.0
        self._stage = 0
        self._max_f2 = 0.0
        self._f2 = 0.0
        self.sensor = SensorModel()
        self.stiffness = np.zeros(3)
        self._identified = False

    def _set_grip_force(self, force_n: float) -> None:
        """Scale the gripper's finger actuators (position servos: gain, bias and force range)
        so that each finger's force limit is ``force_n`` (N); the kept hard reset of robosuite
        keeps the change."""
        mj, m = self._mj, self.model
        fingers = [i for i in range(m.nu)
                   if (mj.mj_id2name(m, mj.mjtObj.mjOBJ_ACTUATOR, i) or "").startswith("gripper0_")]  # fmt: skip
        limits = [float(np.abs(m.actuator_forcerange[i]).max()) for i in fingers]
        if not fingers or not all(m.actuator_forcelimited[i] for i in fingers) or min(limits) <= 0:
            raise ConfigError(f"grip_force needs a gripper whose fingers have a force limit; "
                              f"{self.scene.gripper!r} on the {self.scene.robot} has none")  # fmt: skip
        for i, limit in zip(fingers, limits, strict=True):
            k = force_n / limit
            m.actuator_gainprm[i, 0] *= k
            m.actuator_biasprm[i, 1:3] *= k
            m.actuator_forcerange[i] *= k

    # ------------------------------------------------------------ geometry
    @property
    def _tcp_in_grip(self) -> FloatArray:
        """The TCP (the nominal peg tip) in the grip site's frame (m)."""
        return np.array([0.0, 0.0, self.scene.peg_length - self.scene.grip_depth])

    @property
    def peg_body(self) -> int:
        """The peg's body id in :attr:`model` (for forces applied to it)."""
        return int(self._peg_body)

    def grip_pose(self) -> tuple[FloatArray, FloatArray]:
        """The grip site's position (3,) (m) and rotation (3, 3), world frame."""
        d = self.data
        return d.site_xpos[self._grip].copy(), d.site_xmat[self._grip].reshape(3, 3).copy()

    def _tcp_pose(self) -> tuple[FloatArray, FloatArray]:
        """TCP position (3,) (m, world) and rotation (3, 3), relative to the start's
        gripper-down orientation."""
        p, R = self.grip_pose()
        return p + R @ self._tcp_in_grip, R @ self._R_down.T

    def _action(self, tcp: FloatArray, R_tcp: FloatArray, grip: float) -> FloatArray:
        """robosuite's action for the TCP at ``tcp`` (3,) with rotation ``R_tcp`` (3, 3)."""
        R = R_tcp @ self._R_down
        return np.concatenate([tcp - R @ self._tcp_in_grip, _rotvec(R), [grip]])

    def _hold(
        self,
        tcp: FloatArray,
        R_tcp: FloatArray,
        grip: float,
        steps: int,
        peg: Callable[[], tuple[FloatArray, FloatArray]] | None = None,
    ) -> None:
        """Hold the TCP at ``tcp`` (3,) with rotation ``R_tcp`` and the gripper at ``grip`` (-1
        open, 1 closed) for ``steps`` control periods; ``peg()`` gives the peg's pose to pin it
        to on each (it follows the script, not the physics, until the fingers have it)."""
        a = self._action(tcp, R_tcp, grip)
        for _ in range(steps):
            if peg is not None:
                self.task.place_peg(*peg())
            self.task.step(a)

    def _peg_in_hand(self) -> tuple[FloatArray, FloatArray]:
        """The peg's centre (3,) and orientation (w, x, y, z) where the fingers close on it:
        along the gripper's axis, ``grip_depth`` of it between the fingers, off the TCP by the
        grasp offset and turned by the grasp yaw, both in the TCP frame."""
        p, R = self.grip_pose()
        R_tcp = R @ self._R_down.T
        ox, oy = self.scene.grasp_offset
        centre = (p + R @ np.array([0.0, 0.0, self.scene.peg_length / 2 - self.scene.grip_depth])
                  + R_tcp @ np.array([ox, oy, 0.0]))  # fmt: skip
        x, y, z, w = _quat(R_tcp @ _yaw(self.scene.grasp_yaw))
        return centre, np.array([w, x, y, z])

    # ------------------------------------------------------------------ run
    def reset(self, start: FloatArray) -> Observation:
        """Move the TCP to ``start`` (3,) (m), gripper down, close the fingers on the peg, let it
        settle, tare the sensor at rest and return the first observation (t = 0)."""
        start = np.asarray(start, dtype=np.float64)
        self.task.reset()
        for name in self.task.observation_names:  # tadmp reads the state itself: no observables
            self.task.modify_observable(name, "enabled", False)
        self._R_down = _down(self.grip_pose()[1])
        p0, _ = self.grip_pose()
        tcp0 = p0 + self._R_down @ self._tcp_in_grip
        n_move = int(1.5 * self.scene.control_freq)
        for i in range(n_move):  # a minimum-jerk move, gripper open
            u = (i + 1) / n_move
            s = minimum_jerk(u)
            self._hold(tcp0 + s * (start - tcp0), np.eye(3), -1.0, 1, peg=self._park)
        self._hold(start, np.eye(3), -1.0, int(0.3 * self.scene.control_freq), peg=self._park)
        if self.scene.peg_present:  # close on the peg, held in place until the fingers have it
            self._hold(start, np.eye(3), 1.0, int(0.4 * self.scene.control_freq),
                       peg=self._peg_in_hand)  # fmt: skip
            placed = self._peg_relative()
        self._hold(start, np.eye(3), 1.0, int(0.6 * self.scene.control_freq),
                   peg=None if self.scene.peg_present else self._park)  # fmt: skip
        if not self._identified and self.scene.peg_present:
            self.stiffness = self._identify_stiffness(start)
            self._identified = True
        if self.scene.peg_present:
            self._check_grasp(placed)
        self._grasp0 = self._peg_relative()
        self.sensor = self._sensor_model()
        reads = []
        for _ in range(200):
            self._hold(start, np.eye(3), 1.0, 1, peg=None if self.scene.peg_present else self._park)
            reads.append(self._raw())
        f, tau = np.array([r[0] for r in reads]), np.array([r[1] for r in reads])
        q = _quat(self._tcp_pose()[1])
        self.sensor = self.sensor.tare(f, tau, np.broadcast_to(q, (len(reads), 4)))
        self._target = (start.copy(), np.eye(3))
        self.t = 0.0
        self._stage = 0
        self._max_f2 = 0.0
        self._f2 = 0.0
        return self.observe()

    def _check_grasp(self, placed: tuple[FloatArray, float]) -> None:
        """Refuse a grasp the fingers did not keep: the peg, let go by the script, turned more
        than :data:`GRASP_TILT_DEG` from the gripper's axis or moved more than
        :data:`GRASP_MOVE_M` in the fingers (a ConfigError naming both)."""
        (c0, yaw0), (c, yaw) = placed, self._peg_relative()
        tilt = self.peg_tilt()
        moved = float(np.linalg.norm(c - c0))
        if tilt > GRASP_TILT_DEG or moved > GRASP_MOVE_M:
            raise ConfigError(
                f"the {self.scene.robot}'s gripper did not keep the peg where it closed on it: "
                f"tilted {tilt:.1f} deg, moved {1e3 * moved:.1f} mm, turned "
                f"{math.degrees(yaw - yaw0):.1f} deg in the fingers (grasp offset "
                f"{1e3 * self.scene.grasp_offset[0]:.1f}, {1e3 * self.scene.grasp_offset[1]:.1f} "
                f"mm, yaw {math.degrees(self.scene.grasp_yaw):.1f} deg): this grasp cannot hold "
                "the peg"
            )

    def _park(self) -> tuple[FloatArray, FloatArray]:
        """An empty gripper's peg, out of the way on the table's corner."""
        return np.array([0.3, 0.3, TABLE_TOP + self.scene.peg_length / 2 + 0.001]), np.array(
            [1.0, 0, 0, 0]
        )

    def _identify_stiffness(self, start: FloatArray) -> FloatArray:
        """The arm's translational stiffness at the TCP (3,) (N/m), identified as a user would
        identify their controller's: a force of +-``PROBE_N`` at the TCP along each axis in turn,
        applied to the hand (not through the grasp), held until the arm settles, and the TCP's
        displacement between the two. (robosuite's
        OSC is ``kp`` times the operational-space inertia at the grip site, but its static
        stiffness at the TCP comes out lower than that predicts, :meth:`osc_prediction`.)"""
        b, d = self._ft_body, self.data
        hold = int(0.6 * self.scene.control_freq)
        k = np.zeros(3)
        for axis in range(3):
            ends = []
            for sign in (1.0, -1.0):
                f = np.zeros(3)
                f[axis] = sign * PROBE_N
                for _ in range(hold):
                    tcp = self._tcp_pose()[0]
                    d.xfrc_applied[b, :3] = f
                    d.xfrc_applied[b, 3:] = np.cross(tcp - d.xipos[b], f)
                    self.task.step(self._action(start, np.eye(3), 1.0))
                ends.append(self._tcp_pose()[0][axis])
            d.xfrc_applied[b] = 0.0
            k[axis] = 2 * PROBE_N / (ends[0] - ends[1])
        self._hold(start, np.eye(3), 1.0, hold)
        return k

    def closing_axis(self) -> FloatArray:
        """The unit direction (3,) the fingers close along (world frame, horizontal): from one
        finger pad to the other."""
        m, d = self.model, self.data
        pads = [i for i in range(m.ngeom) if "pad" in (self._mj.mj_id2name(m, self._mj.mjtObj.mjOBJ_GEOM, i) or "")
                and m.geom_contype[i] | m.geom_conaffinity[i]]  # fmt: skip
        if len(pads) != 2:
            raise ConfigError(f"the gripper has {len(pads)} finger pads, expected 2")
        a = d.geom_xpos[pads[0]] - d.geom_xpos[pads[1]]
        a[2] = 0.0
        out: FloatArray = a / np.linalg.norm(a)
        return out

    def osc_prediction(self) -> FloatArray:
        """The stiffness (3,) (N/m) robosuite's OSC gains predict at the grip site: ``kp`` times
        the diagonal of the operational-space inertia ``(J M^-1 J^T)^-1`` at the present pose
        (what :meth:`reset` identifies at the TCP is lower: ``benchmarks/arm_grasp.py``)."""
        mj, m, d = self._mj, self.model, self.data
        jac = np.zeros((3, m.nv))
        mj.mj_jacSite(m, d, jac, None, self._grip)
        M = np.zeros((m.nv, m.nv))
        mj.mj_fullM(m, M, d.qM)
        names = self.task.robots[0].robot_joints
        idx = [int(m.jnt_dofadr[self.task.sim.model.joint_name2id(j)]) for j in names]
        J = jac[:, idx]
        lam = np.linalg.inv(J @ np.linalg.solve(M[np.ix_(idx, idx)], J.T))
        return float(self.scene.kp) * np.diag(lam).copy()

    def _sensor_model(self) -> SensorModel:
        """What a user configures for the flange sensor: its frame in the TCP frame, and the mass
        below it (the gripper's, and the peg's when held) with its centre of mass."""
        m, d = self.model, self.data
        p_tcp, R_tcp = self._tcp_pose()
        R_ft = d.site_xmat[self._ft].reshape(3, 3)
        p_ft = d.site_xpos[self._ft]
        b = self._ft_body
        mass = float(m.body_subtreemass[b])
        com = mass * d.subtree_com[b]
        if self.scene.peg_present:
            mass += float(m.body_mass[self._peg_body])
            com = com + float(m.body_mass[self._peg_body]) * d.xipos[self._peg_body]
        com = com / mass
        return SensorModel(frame="tool", rotation=_quat(R_tcp.T @ R_ft),
                           offset_m=R_tcp.T @ (p_ft - p_tcp), tool_mass_kg=mass,
                           tool_com_m=R_ft.T @ (com - p_ft))  # fmt: skip

    def _raw(self) -> tuple[FloatArray, FloatArray]:
        """The flange sensor's force and torque in its own frame, noise-free. MuJoCo's force
        sensor gives what the child side exerts on the sensor's body, the opposite of a
        flange sensor's convention (the tool's load on the flange), hence the sign."""
        s = self.data.sensordata
        return -s[self._f_adr : self._f_adr + 3].copy(), -s[self._t_adr : self._t_adr + 3].copy()

    def step(self, setpoint: FloatArray, orientation: FloatArray | None = None) -> Observation:
        """Hold the TCP ``setpoint`` (3,) (m) and ``orientation`` (4,) (x, y, z, w; None: the
        last) for one control period; return the new observation."""
        R = self._target[1] if orientation is None else as_matrix(np.asarray(orientation))
        self._target = (np.asarray(setpoint, dtype=np.float64), R)
        self.task.step(self._action(self._target[0], R, 1.0))
        self.t += self.control_dt
        return self.observe()

    def observe(self) -> Observation:
        """The robot's measurement: TCP position (m), velocity (m/s), the compensated, tared
        world-frame force with the sensor's noise (N), the TCP orientation (x, y, z, w) and the
        torque about the TCP (N m)."""
        p, R = self._tcp_pose()
        q = _quat(R)
        self._mj.mj_objectVelocity(self.model, self.data, self._mj.mjtObj.mjOBJ_SITE, self._grip,
                                   self._vel, 0)  # fmt: skip
        w, v = self._vel[:3], self._vel[3:]
        grip = self.data.site_xpos[self._grip]
        vel = v + np.cross(w, p - grip)
        f_raw, t_raw = self._raw()
        qt = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        f_true = self.sensor.force_one(f_raw, qt)
        f2 = float(f_true @ f_true)
        self._f2 = f2
        if f2 > self._max_f2:
            self._max_f2 = f2
        f_s = f_raw + self.rng.normal(0.0, self.scene.noise_n, 3)
        t_s = t_raw + self.rng.normal(0.0, self.scene.torque_noise_nm, 3)
        f = self.sensor.force_one(f_s, qt)
        return Observation(self.t, p, vel, f, q, self.sensor.torque_one(t_s, qt, f))

    @property
    def max_force(self) -> float:
        """Largest noise-free compensated ``|F|`` since the reset (N)."""
        return math.sqrt(self._max_f2)

    # ---------------------------------------------------------- ground truth
    def _peg_relative(self) -> tuple[FloatArray, float]:
        """The peg's centre in the grip site's frame (m) and its yaw about the gripper's axis
        (rad)."""
        p, R = self.grip_pose()
        d = self.data
        c = R.T @ (d.xpos[self._peg_body] - p)
        Rp = R.T @ d.xmat[self._peg_body].reshape(3, 3)
        return c, math.atan2(Rp[1, 0], Rp[0, 0])

    def peg_tilt(self) -> float:
        """The peg's tilt from the gripper's axis (deg)."""
        R = self.grip_pose()[1]
        Rp = R.T @ self.data.xmat[self._peg_body].reshape(3, 3)
        return math.degrees(math.acos(min(1.0, abs(float(Rp[2, 2])))))

    @property
    def holding(self) -> bool:
        """The gripper holds the peg: one was there, and it has neither turned past
        :data:`LOST_TILT_DEG` from the gripper's axis nor moved past :data:`LOST_MOVE_M` in the
        fingers since the grasp."""
        if not self.scene.peg_present:
            return False
        along, across, _ = self.grasp_drift()
        return self.peg_tilt() <= LOST_TILT_DEG and math.hypot(along, across) <= LOST_MOVE_M

    def grasp_drift(self) -> tuple[float, float, float]:
        """How far the peg has moved in the fingers since the grasp: along the gripper's axis
        and across it (m), and turned about it (rad)."""
        (c0, y0), (c, y) = self._grasp0, self._peg_relative()
        dc = c - c0
        return float(dc[2]), float(math.hypot(dc[0], dc[1])), float(y - y0)

    def in_contact(self) -> bool:
        """Any contact between the peg and the fixture."""
        d = self.data
        for i in range(d.ncon):
            g1, g2 = int(d.contact[i].geom1), int(d.contact[i].geom2)
            if (g1 in self._peg_geoms and g2 in self._fixture_geoms) or (
                g2 in self._peg_geoms and g1 in self._fixture_geoms
            ):
                return True
        return False

    def tip(self) -> FloatArray:
        """The peg's tip (the centre of its lower face) (3,) (m), world frame."""
        d = self.data
        R = d.xmat[self._peg_body].reshape(3, 3)
        tip: FloatArray = d.xpos[self._peg_body] + R @ np.array(
            [0.0, 0.0, -self.scene.peg_length / 2]
        )
        return tip

    def wrist_yaw(self) -> float:
        """The tool's yaw about +z since the start (rad)."""
        R = self._tcp_pose()[1]
        return math.atan2(R[1, 0], R[0, 0])

    def truth_row(self) -> tuple[int, bool, float, float, float, float]:
        """Stage, contact, depth (m) and tip position (m), as :class:`PegInHoleEnv`'s."""
        x, y, z = self.tip().tolist()
        depth = self.scene.z_top - z
        contact = self.in_contact()
        if self._stage == 0 and contact:
            self._stage = 1
        if depth > INSERTED_M:
            self._stage = 2
        return self._stage, contact, depth, x, y, z

    def ground_truth(self) -> GroundTruth:
        stage, contact, depth, x, y, z = self.truth_row()
        # the contact force of this tick, noise-free (not the largest so far)
        return GroundTruth(stage, contact, depth, np.array([x, y, z]), math.sqrt(self._f2))


def _yaw(a: float) -> FloatArray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def arm_demonstration(robot: str, seed: int = 0, scene: ArmScene | None = None) -> Any:
    """A simulated teleoperated demonstration on the robosuite arm ``robot`` (the script of
    :mod:`tadmp.sim.teleop`, the operator correcting the aim for the arm's lag), labelled by
    ground truth; ``scene`` sets the task (default: the paper's sizes on robosuite's table,
    with the arm's gripper, :meth:`ArmScene.for_robot`).

    The goal is the ground truth's, the scene's full insertion, where the simulated fixture
    is placed for any goal (:func:`tadmp.sim.case.arm_env`). The arm's tool comes to rest about
    1 mm below it (robosuite's OSC settles below its setpoint), and its replays go in as deep:
    the done test counts a tool past the goal as in. The demonstration carries the setpoints it
    sent (``command``), which the model learns: the arm's offset from its setpoint in free space
    and its contact stiffness, neither what the identified stiffness predicts, are then in them."""
    from tadmp.sim.teleop import demonstrate

    rng = np.random.default_rng(seed)
    env = ArmPegInHoleEnv(scene or ArmScene.for_robot(robot), seed=rng)
    return demonstrate(env, rng, source=f"simulated teleoperation on the {robot} (seed {seed})",
                       aim_feedback_s=AIM_FEEDBACK_S)  # fmt: skip
