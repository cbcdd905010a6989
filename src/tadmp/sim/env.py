"""PegInHoleEnv: the MuJoCo physics of the scene, stepped at 1 kHz under a position setpoint.

Physics only: it knows geometry, contacts and sensors, not stages of a model or the executor. It
reports a :class:`tadmp.Observation` (the robot's measured TCP pose, velocity and the tared
world-frame force of the flange sensor, with Gaussian noise and bias) and a :class:`GroundTruth`
per tick: the stage from contact and geometry (``approach`` until the first peg-fixture contact,
``alignment`` until the peg tip is below the hole's top surface, ``insertion`` after), the contact
state, the tip depth and the contact force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.config import SIM
from tadmp.core.kernels import jit
from tadmp.sim.scene import SceneParams, build_scene_xml
from tadmp.types import Observation

__all__ = ["STAGES", "GroundTruth", "PegInHoleEnv", "SensorParams", "hinge_angles"]

FloatArray = NDArray[np.float64]

STAGES = ("approach", "alignment", "insertion")

INSERTED_M = 0.0005
"""Tip depth below the top surface that counts as inside the hole (m); the rim's compliance lets
the tip sink about 0.4 mm into it at 60 N, which must not count."""


@dataclass(frozen=True)
class SensorParams:
    """Force sensor noise: standard deviation (N) and a constant bias (N, world frame), and the
    torque's standard deviation (N m)."""

    noise_n: float = SIM.noise_n
    bias_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_noise_nm: float = SIM.torque_noise_nm


@dataclass(frozen=True)
class GroundTruth:
    """What really happened on a tick (only a simulator knows it)."""

    stage: int
    contact: bool
    depth: float  # peg tip below the top surface (m); negative above it
    tip: FloatArray  # peg tip position, world (m)
    contact_force: float  # |force| from the sensor, noise-free (N)


BLOCK_TICKS = 4096
"""Ticks per block of sensor noise and observation buffers."""


@jit
def _sense(R, sensor, qpos, qvel, state, block, i, torque, ft, tcp, xquat, quat):  # type: ignore[no-untyped-def]
    """One measurement, into row ``i`` of ``block`` (6, BLOCK_TICKS, 3): position, velocity and
    force plus the noise ``block[0, i]`` (bias and Gaussian noise) in ``block[1:4, i]``, the
    torque about the TCP plus the noise ``block[4, i]`` in ``block[5, i]``, and the TCP's
    orientation (x, y, z, w from MuJoCo's w, x, y, z ``xquat``) in ``quat[i]``. The flange
    sensor's force and torque are rotated into the world and tared with ``state[0:3]`` and
    ``state[7:10]``; the torque is moved from the sensor's site ``ft`` (3,) to the ``tcp`` (3,)
    (m): ``tau_tcp = tau_s + (ft - tcp) x F``. The true force goes into ``state[3:6]`` and the largest
    ``|F|^2`` so far into ``state[6]``."""
    f2 = 0.0
    for j in range(3):
        f = state[j] - (R[j, 0] * sensor[0] + R[j, 1] * sensor[1] + R[j, 2] * sensor[2])
        state[3 + j] = f
        f2 += f * f
        block[1, i, j] = qpos[j]
        block[2, i, j] = qvel[j]
        block[3, i, j] = f + block[0, i, j]
    for j in range(3):
        tau = state[7 + j] - (R[j, 0] * torque[0] + R[j, 1] * torque[1] + R[j, 2] * torque[2])
        a, b = (j + 1) % 3, (j + 2) % 3
        tau += (ft[a] - tcp[a]) * state[3 + b] - (ft[b] - tcp[b]) * state[3 + a]
        block[5, i, j] = tau + block[4, i, j]
    quat[i, 0] = xquat[1]
    quat[i, 1] = xquat[2]
    quat[i, 2] = xquat[3]
    quat[i, 3] = xquat[0]
    if f2 > state[6]:
        state[6] = f2


def hinge_angles(q: FloatArray) -> tuple[float, float, float]:
    """The angles (rad) of the wrist's hinges x, y, z in series, ``R = Rx(a) Ry(b) Rz(c)``, that
    give the orientation ``q`` (4,) (x, y, z, w) from the identity."""
    x, y, z, w = (float(v) for v in q)
    r02 = 2 * (x * z + y * w)
    r12 = 2 * (y * z - x * w)
    r22 = 1 - 2 * (x * x + y * y)
    r01 = 2 * (x * y - z * w)
    r00 = 1 - 2 * (y * y + z * z)
    b = math.asin(max(-1.0, min(1.0, r02)))
    return math.atan2(-r12, r22), b, math.atan2(-r01, r00)


def _set_mass(model: object, body: int, mass: float) -> None:
    """Give ``body`` (a leaf) of the compiled MuJoCo ``model`` the mass ``mass`` (kg), with the
    subtree masses of it and its ancestors to match (what ``mj_setConst`` would recompute)."""
    m: Any = model
    change = mass - float(m.body_mass[body])
    m.body_mass[body] = mass
    b = body
    while True:
        m.body_subtreemass[b] += change
        if b == 0:
            return
        b = int(m.body_parentid[b])


class PegInHoleEnv:
    """The scene under a Cartesian impedance controller, at 1 kHz.

    Parameters
    ----------
    scene : SceneParams
    sensor : SensorParams
    seed : int or numpy.random.Generator
        Seeds the sensor noise; the same seed gives the same run, bit for bit.
    control_dt : float
        Controller period (s); physics substeps of ``scene.timestep`` run inside it.
    """

    def __init__(
        self,
        scene: SceneParams | None = None,
        sensor: SensorParams | None = None,
        seed: int | np.random.Generator | None = 0,
        control_dt: float = 0.001,
    ) -> None:
        import mujoco

        self._mj = mujoco
        self.scene = (scene or SceneParams()).validated()
        self.sensor = sensor or SensorParams()
        self.rng = np.random.default_rng(seed)
        # the torque's noise has its own stream: the force's is the same with or without it
        self._rng_t = np.random.default_rng(self.rng.bit_generator.seed_seq.spawn(1)[0])  # type: ignore[attr-defined]
        self.model = mujoco.MjModel.from_xml_string(build_scene_xml(self.scene))
        self.data = mujoco.MjData(self.model)
        self.n_sub = max(1, int(round(control_dt / self.scene.timestep)))
        self.control_dt = self.n_sub * self.scene.timestep
        self._adr = int(self.model.sensor("F").adr[0])
        self._adr_t = int(self.model.sensor("T").adr[0])
        self._site = int(self.model.site("ft").id)
        self._tcp = int(self.model.site("tcp").id)
        self._ee = int(self.model.body("ee").id)
        self._rot = self.model.nu == 6  # the wrist's hinges take orientation setpoints
        self._tip = int(self.model.site("tip").id)
        self._table = int(self.model.geom("table").id)
        self._bias = np.asarray(self.sensor.bias_n, dtype=np.float64)
        # tare (3), true force (3), largest |F|^2 (1), torque tare (3); noise and observations
        # come in blocks
        self._state = np.zeros(10)
        self._tare, self._force, self._max_f2 = self._state[0:3], self._state[3:6], self._state[6:7]
        self._tare_t = self._state[7:10]
        self._block = np.zeros((6, 0, 3))
        self._quat = np.zeros((0, 4))
        self._obs_p, self._obs_v, self._obs_f = self._block[1], self._block[2], self._block[3]
        self._obs_t = self._block[5]
        self._block_i = 0
        # views into MjData's buffers (fixed for the data's lifetime): no lookup per tick
        d = self.data
        self._step_fn = mujoco.mj_step
        self._ctrl3 = d.ctrl[:3]
        self._qpos3 = d.qpos[:3]
        self._qvel3 = d.qvel[:3]
        self._sensor = d.sensordata[self._adr : self._adr + 3]
        self._sensor_t = d.sensordata[self._adr_t : self._adr_t + 3]
        self._R = d.site_xmat[self._site].reshape(3, 3)
        self._ft_xyz = d.site_xpos[self._site]
        self._tcp_xyz = d.site_xpos[self._tcp]
        self._xquat = d.xquat[self._ee]
        self._rot3 = d.ctrl[3:6]
        self._rot_set: FloatArray | None = None
        self._tip_xyz = d.site_xpos[self._tip]
        self._z_top = self.scene.z_top
        # above this height the peg's tip (its lowest point, but for a tilt) is far off the table
        self._table_clear_z = float(self.model.geom_pos[self._table][2]) + 0.005
        # the part in the gripper, as compiled: what a drop takes away and a reset gives back
        self._peg_body = int(self.model.body("peg").id)
        self._peg_geom = int(self.model.geom("peg").id)
        m = self.model
        self._peg_held = (float(m.body_mass[self._peg_body]), m.body_inertia[self._peg_body].copy(),
                          int(m.geom_contype[self._peg_geom]), int(m.geom_conaffinity[self._peg_geom]),
                          float(m.geom_rgba[self._peg_geom, 3]))  # fmt: skip
        self._drop_t = math.inf
        self._slip = int(m.joint("slip").qposadr[0]) if self.scene.grip_n is not None else None
        # the controller holds the part's weight, as a robot told its payload does
        self._payload_n = -float(m.opt.gravity[2]) * self._peg_held[0]
        self.reset(np.array(self.scene.goal) + np.array([0.0, 0.0, 0.06]))

    # ------------------------------------------------------------------ run
    def reset(self, start: FloatArray) -> Observation:
        """Put the TCP at rest at ``start`` (3,) (m), tare the sensor, return the observation."""
        mj = self._mj
        self._hold_part()
        mj.mj_resetData(self.model, self.data)
        self.data.xfrc_applied[self._ee, 2] = self._payload_n
        self._qpos3[:] = start
        self._ctrl3[:] = start
        mj.mj_forward(self.model, self.data)
        for _ in range(50):  # settle, then tare at rest in free space
            mj.mj_step(self.model, self.data)
        self._state[:] = 0.0
        self._tare[:] = self._raw_force()
        self._tare_t[:] = self._R @ self._sensor_t
        self._rot_set = None
        self.t = 0.0
        self._stage = 0
        return self.observe()

    @property
    def stiffness(self) -> FloatArray:
        """The impedance controller's translational stiffness (3,) (N/m)."""
        return np.array(self.scene.stiffness, dtype=np.float64)

    def _raw_force(self) -> FloatArray:
        """The sensor's force, rotated from the flange frame into the world (N)."""
        return self._R @ self._sensor

    def true_force(self) -> FloatArray:
        """Tared force the environment applies to the tool, world frame, no noise (N)."""
        return self._force.copy()

    @property
    def max_force(self) -> float:
        """Largest noise-free ``|F|`` since the reset (N)."""
        return math.sqrt(float(self._max_f2[0]))

    def step(self, setpoint: FloatArray, orientation: FloatArray | None = None) -> Observation:
        """Hold ``setpoint`` (3,) (m), and ``orientation`` (4,) (x, y, z, w) when given, for one
        control period and return the new observation. The wrist holds the orientation on its
        rotational compliance (:class:`SceneParams` ``rot_stiffness``; rigid without it: then
        orientation setpoints are ignored)."""
        self._ctrl3[...] = setpoint
        if orientation is not None and self._rot and orientation is not self._rot_set:
            # the executor shares one array until the orientation changes
            self._rot3[:] = hinge_angles(orientation)
            self._rot_set = orientation
        for _ in range(self.n_sub):
            self._step_fn(self.model, self.data)
        self.t += self.control_dt
        if self.t >= self._drop_t:
            self._release_part()
        return self.observe()

    def slipped(self) -> float:
        """How far the part has slid up in the fingers since the reset (m); 0 for a rigid grasp."""
        return 0.0 if self._slip is None else float(self.data.qpos[self._slip])

    @property
    def holding(self) -> bool:
        """The gripper holds the part: one was there, and it has not dropped."""
        return self.scene.peg_present and self._peg_held[0] == self.model.body_mass[self._peg_body]

    def _hold_part(self) -> None:
        """The part as compiled, in the gripper; a drop scheduled at ``scene.drop_at_s``."""
        m, b, g = self.model, self._peg_body, self._peg_geom
        mass, inertia, contype, conaffinity, alpha = self._peg_held
        _set_mass(m, b, mass)
        m.body_inertia[b] = inertia
        m.geom_contype[g], m.geom_conaffinity[g], m.geom_rgba[g, 3] = contype, conaffinity, alpha
        at = self.scene.drop_at_s
        self._drop_t = math.inf if at is None else at

    def _release_part(self) -> None:
        """The part leaves the gripper: its weight and its contacts are gone (it is drawn
        faintly where it was; where it falls is not simulated)."""
        m, b, g = self.model, self._peg_body, self._peg_geom
        _set_mass(m, b, 0.0)
        m.body_inertia[b] = 0.0
        m.geom_contype[g] = m.geom_conaffinity[g] = 0
        m.geom_rgba[g, 3] = 0.15
        self._drop_t = math.inf
        self._slip = int(m.joint("slip").qposadr[0]) if self.scene.grip_n is not None else None
        # the controller holds the part's weight, as a robot told its payload does
        self._payload_n = -float(m.opt.gravity[2]) * self._peg_held[0]

    def observe(self) -> Observation:
        """The robot's measurement now: TCP position (m), velocity (m/s), the tared world-frame
        force with the sensor's bias and Gaussian noise (N), the TCP's orientation (x, y, z, w)
        and the tared world-frame torque about the TCP with Gaussian noise (N m)."""
        i = self._block_i
        if i >= self._block.shape[1]:  # a new block: the same noise sequence, less overhead
            self._block = np.empty((6, BLOCK_TICKS, 3))
            self._block[0] = self.rng.normal(0.0, self.sensor.noise_n, (BLOCK_TICKS, 3))
            self._block[0] += self._bias
            self._block[4] = self._rng_t.normal(0.0, self.sensor.torque_noise_nm, (BLOCK_TICKS, 3))
            self._quat = np.empty((BLOCK_TICKS, 4))
            self._obs_p, self._obs_v, self._obs_f = self._block[1], self._block[2], self._block[3]
            self._obs_t = self._block[5]
            i = 0
        self._block_i = i + 1
        _sense(self._R, self._sensor, self._qpos3, self._qvel3, self._state, self._block, i,
               self._sensor_t, self._ft_xyz, self._tcp_xyz, self._xquat, self._quat)  # fmt: skip
        # rows of the block: each observation keeps its own values (the block is never reused)
        return Observation(self.t, self._obs_p[i], self._obs_v[i], self._obs_f[i],
                           self._quat[i], self._obs_t[i])  # fmt: skip

    # ---------------------------------------------------------- ground truth
    def in_contact(self) -> bool:
        """Any contact between the peg and the fixture."""
        d = self.data
        if d.ncon == 0:
            return False
        if self._tip_xyz[2] > self._table_clear_z:  # the peg cannot reach the table from here
            return True
        # only the peg moves: every contact involves it, and the table is the one non-fixture geom
        geoms = d.contact.geom[: d.ncon]
        return bool(np.any((geoms != self._table).all(axis=1)))

    def wrist_yaw(self) -> float:
        """The tool's yaw about +z (rad): the wrist's z hinge (0 when the wrist is rigid)."""
        return float(self.data.qpos[5]) if self._rot else 0.0

    def truth_row(self) -> tuple[int, bool, float, float, float, float]:
        """:meth:`ground_truth` as a plain tuple, for a loop that records every tick: stage,
        contact, depth (m), tip position (m)."""
        x, y, z = self._tip_xyz.tolist()
        depth = self._z_top - z
        contact = self.in_contact()
        if self._stage == 0 and contact:
            self._stage = 1
        if depth > INSERTED_M:  # also straight from approach when the peg never touched the rim
            self._stage = 2
        return self._stage, contact, depth, x, y, z

    def ground_truth(self) -> GroundTruth:
        """Stage from contact and geometry; it only moves forward."""
        stage, contact, depth, x, y, z = self.truth_row()
        f = self._force
        return GroundTruth(stage, contact, depth, np.array([x, y, z]), math.sqrt(float(f @ f)))
