"""A scripted fake robot for executor tests: a few lines of kinematics and a contact model.

The end effector follows the position setpoint through a Cartesian spring (stiffness ``K``) with
first-order lag. The world has free space, a rim at ``z_top`` around a square hole whose centre is
offset laterally by ``hole_offset`` from the demonstrated one, and the hole (1 mm clearance per
side). On the rim the peg cannot go below ``z_top`` and the force is ``K (z_top - z_set)``.

The scene's failures that no force threshold sees: ``fixture_dz`` (m) moves the whole fixture
along +z (rim and bottom), ``debris`` (m above the bottom) blocks the hole at that height, and
``peg=False`` leaves the gripper empty: nothing touches anything. ``press_limit`` (N) caps the
force on the rim, as a controller that clips its force: a part there presses no harder than that.
``drop_at`` (s) drops the part then: the tared force reads its weight, ``weight`` (N), upward, and
nothing touches any more. ``grip`` (N) holds the part by friction: on the rim a press beyond it
slides the part up in the gripper, and the tool goes on down pressing with ``grip``.
"""

from __future__ import annotations

import numpy as np

from synthetic import GOAL, Z_TOP
from tadmp import Executor, Observation

K = np.array([3000.0, 3000.0, 2000.0])
CLEARANCE = 1e-3


class FakeRobot:
    def __init__(self, start, hole_offset=(0.0, 0.0), dt=1e-3, lag_s=0.01, seed=0,
                 fixture_dz=0.0, debris=None, peg=True, press_limit=None, drop_at=None,
                 weight=1.8, grip=None):
        self.z_top = Z_TOP + fixture_dz
        self.bottom = GOAL[2] + fixture_dz + (0.0 if debris is None else debris)
        self.peg = peg
        self.press_limit = np.inf if press_limit is None else float(press_limit)
        self.p = np.array(start, dtype=float)
        self.v = np.zeros(3)
        self.hole = GOAL[:2] + np.asarray(hole_offset, dtype=float)
        self.dt = dt
        self.alpha = dt / lag_s
        self.t = 0.0
        self.rng = np.random.default_rng(seed)
        self.force = np.zeros(3)
        self.drop_at = np.inf if drop_at is None else float(drop_at)
        self.lighter = np.array([0.0, 0.0, weight])
        self.grip = np.inf if grip is None else float(grip)
        self.slip = 0.0  # how far the part has slid up in the gripper (m)

    def over_hole(self, xy):
        return bool(np.all(np.abs(xy - self.hole) <= CLEARANCE))

    def apply(self, setpoint):
        prev = self.p.copy()
        target = self.p + self.alpha * (setpoint - self.p)
        f = np.zeros(3)
        # the tool's heights with the part's tip on the rim and at the bottom
        z_top, bottom = self.z_top - self.slip, self.bottom - self.slip
        if target[2] < z_top and self.peg:
            if self.p[2] >= z_top - 1e-9 and not self.over_hole(target[:2]):
                # on the rim: blocked at z_top, pressing with the spring force
                press = max(K[2] * (z_top - setpoint[2]), 0.0)
                if press > self.grip:  # the part slides up in the gripper; the tool goes on
                    target[2] = setpoint[2] + self.grip / K[2]
                    self.slip += z_top - target[2]
                    f[2] = self.grip
                else:
                    target[2] = z_top
                    f[2] = min(press, self.press_limit)
                f[:2] = -0.3 * f[2] * np.tanh((target[:2] - prev[:2]) / 1e-5)
            elif self.p[2] < z_top:
                # in the hole: lateral walls
                lo, hi = self.hole - CLEARANCE, self.hole + CLEARANCE
                clipped = np.clip(target[:2], lo, hi)
                f[:2] = K[:2] * (clipped - setpoint[:2]) * (clipped != target[:2])
                target[:2] = clipped
                if target[2] < bottom:
                    target[2] = bottom
                    f[2] = max(K[2] * (bottom - setpoint[2]), 0.0)
        self.p = target
        self.t += self.dt
        self.v = (self.p - prev) / self.dt
        if self.t >= self.drop_at:  # the part is gone: the tool is lighter by its weight
            self.peg = False
            f = f + self.lighter
        self.force = f + self.rng.normal(0, 0.1, 3)
        return self.observe()

    def observe(self):
        return Observation(self.t, self.p.copy(), self.v.copy(), self.force.copy())


def run(executor: Executor, robot: FakeRobot, max_time=120.0):
    obs = robot.observe()
    cmds = []
    while robot.t < max_time:
        cmd = executor.step(obs)
        cmds.append(cmd)
        if executor.finished and executor.motion.retract_target is None:
            break
        if executor.finished and np.allclose(cmd.position, executor.motion.retract_target, atol=1e-9):
            break
        obs = robot.apply(cmd.position)
    return cmds
