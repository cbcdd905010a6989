"""A simulated teleoperator that demonstrates the insertion once, like the paper's operator.

The operator moves the impedance setpoint (as a haptic master in velocity mode would): a slow
minimum-jerk approach from a home pose to just above the hole with an imperfect lateral aim, a slow
descent until the peg touches the rim, then a search under contact (pressing a few newtons and
sliding towards the hole with a side-to-side wobble) until the peg drops in, and after a reaction
time the insertion to full depth. Hand tremor (6-11 Hz, tens of micrometres) and a slow drift ride
on the setpoint. Stage labels come from the simulator's ground truth, not from the script's clock.
Timing and aim vary with the seed; about 17 s approach, 16 s alignment and 5 s insertion.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from tadmp.core.signal import minimum_jerk
from tadmp.data.demonstration import Demonstration
from tadmp.sim.env import STAGES, GroundTruth, PegInHoleEnv, SensorParams
from tadmp.sim.scene import SceneParams
from tadmp.types import Observation

__all__ = ["TeleopEnv", "demonstrate", "teleop_demonstration"]

FloatArray = NDArray[np.float64]


class TeleopEnv(Protocol):
    """What the teleoperator needs of a simulated set-up: its scene's goal (3,) (m), hole top
    ``z_top`` (m) and ``clearance`` (m), the controller's translational ``stiffness`` (3,)
    (N/m), the clock ``t`` and its step ``control_dt`` (s), and ``reset``, ``step`` and
    ``ground_truth``."""

    scene: Any
    t: float
    control_dt: float

    @property
    def stiffness(self) -> FloatArray: ...

    def reset(self, start: FloatArray) -> Observation: ...

    def step(self, setpoint: FloatArray, orientation: FloatArray | None = None) -> Observation: ...

    def ground_truth(self) -> GroundTruth: ...


class _Tremor:
    """Band-limited tremor plus slow drift on each axis (m)."""

    def __init__(self, rng: np.random.Generator, amp: float = 3e-5, drift: float = 1e-4) -> None:
        self.freqs = rng.uniform(6.0, 11.0, (3, 3))
        self.phases = rng.uniform(0, 2 * math.pi, (3, 3))
        self.amp = amp * rng.uniform(0.7, 1.3, 3)
        self.drift_f = rng.uniform(0.1, 0.3, 3)
        self.drift_p = rng.uniform(0, 2 * math.pi, 3)
        self.drift = drift

    def __call__(self, t: float, scale: float = 1.0) -> FloatArray:
        fast = np.sum(np.sin(2 * math.pi * self.freqs * t + self.phases), axis=1) / 3
        slow = np.sin(2 * math.pi * self.drift_f * t + self.drift_p)
        return scale * (self.amp * fast + self.drift * slow)


def teleop_demonstration(
    seed: int = 0,
    scene: SceneParams | None = None,
    sensor: SensorParams | None = None,
    max_time: float = 60.0,
    *,
    record_wrench_and_pose: bool = False,
) -> Demonstration:
    """Record one simulated teleoperated demonstration in tadmp's own scene at 1 kHz, labelled
    by ground truth.

    Parameters
    ----------
    seed : int
        Varies the home pose, aim error, timing, tremor and sensor noise.
    scene, sensor : optional
        The set-up (default: the paper's peg and hole at the nominal goal, no grasp offset).
    record_wrench_and_pose : bool
        Keep the simulated sensor's torque about the TCP and the TCP's orientation too (the
        recording then has ``torque`` and ``orientation``, as a real 6-DoF one).
    """
    rng = np.random.default_rng(seed)
    env = PegInHoleEnv(scene or SceneParams(), sensor, seed=rng)
    return demonstrate(env, rng, max_time, record_wrench_and_pose=record_wrench_and_pose,
                       source=f"simulated teleoperation (seed {seed})")  # fmt: skip


def demonstrate(
    env: TeleopEnv,
    rng: np.random.Generator,
    max_time: float = 60.0,
    *,
    record_wrench_and_pose: bool = False,
    source: str = "simulated teleoperation",
    aim_feedback_s: float | None = None,
) -> Demonstration:
    """The teleoperator's demonstration in any simulated set-up ``env`` (tadmp's scene or an
    arm's, :mod:`tadmp.sim.arm`): the script of the module docstring, drawn from ``rng``, on
    the set-up's goal, hole and stiffness, labelled by its ground truth.

    ``aim_feedback_s``: during the search the operator watches where the tool is and keeps
    moving the setpoint until the tool reaches the aim, with this time constant (s): on an arm
    whose lateral stiffness is lower than its press makes friction, the tool lags the setpoint
    by millimetres, and an operator who only moved the setpoint would stop short of the hole.
    ``None``: the setpoint alone (tadmp's scene, whose stiffness keeps the lag under the
    clearance).

    The demonstration carries the setpoint in effect at each sample (``Demonstration.command``,
    what the teleoperation sent, its tremor included), which
    :meth:`TaskModel.learn <tadmp.model.TaskModel.learn>` learns rather than the equilibrium."""
    scene = env.scene
    goal = np.array(scene.goal, dtype=np.float64)
    ang = rng.uniform(0, 2 * math.pi)
    home = goal + np.array([0.08 * math.cos(ang), 0.05 * math.sin(ang), rng.uniform(0.10, 0.13)])
    aim_dir = rng.uniform(0, 2 * math.pi)
    aim = goal[:2] + rng.uniform(1.8e-3, 2.6e-3) * np.array([math.cos(aim_dir), math.sin(aim_dir)])
    hover = np.array([aim[0], aim[1], scene.z_top + rng.uniform(0.004, 0.006)])
    t_move = rng.uniform(13.8, 15.0)
    descent_speed = rng.uniform(1.5e-3, 2.5e-3)
    press_n = rng.uniform(4.0, 6.0)
    t_search = rng.uniform(20.0, 23.0)
    wobble = rng.uniform(0.2e-3, 0.4e-3)
    wobble_f = rng.uniform(0.15, 0.3)
    react_s = rng.uniform(0.15, 0.3)
    t_insert = rng.uniform(4.3, 5.0)
    tremor = _Tremor(rng)

    obs = env.reset(home)
    kz = float(env.stiffness[2])  # an arm's is its controller's at the start pose
    rows_t, rows_p, rows_v, rows_f, labels = [], [], [], [], []
    rows_q: list[FloatArray | None] = []
    rows_m: list[FloatArray | None] = []
    rows_c: list[FloatArray] = []
    sent = home.copy()  # the setpoint in effect: reset holds the home pose
    phase = "move"
    t_phase = 0.0
    sp = home.copy()
    contact_sp = sp.copy()
    drop_t = 0.0
    insert_from = sp.copy()
    lead = np.zeros(2)  # the operator's correction of the aim for the tool's lag (m)
    while env.t < max_time:
        t = env.t
        gt = env.ground_truth()
        rows_t.append(t)
        rows_p.append(obs.position)
        rows_v.append(obs.velocity)
        rows_f.append(obs.force)
        if record_wrench_and_pose:
            rows_q.append(obs.orientation)
            rows_m.append(obs.torque)
        labels.append(gt.stage)
        rows_c.append(sent)
        if phase == "move":
            sp = home + minimum_jerk(t / t_move) * (hover - home)
            if t >= t_move:
                phase, t_phase = "descend", t
        elif phase == "descend":
            sp = hover - np.array([0, 0, descent_speed * (t - t_phase)])
            if gt.contact and obs.force[2] > 1.0:
                phase, t_phase, contact_sp = "search", t, sp.copy()
        elif phase == "search":
            u = (t - t_phase) / t_search
            press = contact_sp[2] - press_n / kz * minimum_jerk((t - t_phase) / 0.5)
            # slide from the aim point towards the hole, to 0.4 mm inside the clearance edge
            d = goal[:2] - aim
            dist = float(np.linalg.norm(d))
            edge = max(dist - scene.clearance * 0.6, 0.0) / dist
            along = aim + d * edge * minimum_jerk(u)
            side = (
                np.array([-d[1], d[0]])
                / dist
                * wobble
                * math.sin(2 * math.pi * wobble_f * (t - t_phase))
            )
            target = along + side * (1 - minimum_jerk(u))
            if gt.stage == 2:
                phase, drop_t = "react", t
            elif u > 1.2:  # the search drags on: push straight over the hole
                target = goal[:2].copy()
            if aim_feedback_s is not None:
                lead += env.control_dt / aim_feedback_s * (target - obs.position[:2])
            sp = np.array([*(target + lead), press])
        elif phase == "react":
            if t - drop_t >= react_s:
                phase, t_phase, insert_from = "insert", t, sp.copy()
        elif phase == "insert":
            u = minimum_jerk((t - t_phase) / t_insert)
            sp = insert_from + u * (goal - insert_from)
            if t - t_phase >= t_insert + 0.3:
                break
        sent = sp + tremor(t, 1.0 if phase != "insert" else 0.5)
        obs = env.step(sent)
    return Demonstration(
        t=np.array(rows_t),
        position=np.array(rows_p),
        velocity=np.array(rows_v),
        force=np.array(rows_f),
        labels=np.array(labels, dtype=np.int64),
        stage_names=STAGES,
        goal=goal,
        source=source,
        stiffness=np.array(env.stiffness),  # the simulated controller's, for TaskModel.learn
        orientation=np.array(rows_q) if record_wrench_and_pose else None,
        torque=np.array(rows_m) if record_wrench_and_pose else None,
        command=np.array(rows_c),
    )
