"""Motion: the demonstrated motion of one execution and the setpoint it commands.

The DMP (paper eq. 1) replays the demonstration in a frame that starts at this execution's start
and moves smoothly to its goal (or, without the ramp, heads for the shifted goal at once); after
a search it may hold the lateral position the search found. Every setpoint step is bounded
(``max_speed * dt_nominal``, the retraction's speed after an abort that retracts) and clipped to
the workspace. The done test reads the measured position against the goal once the phase is over.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from tadmp.core.recovery import ResumePlan

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["Motion"]

FloatArray = NDArray[np.float64]


class Motion:
    """The DMP of one execution (a private copy of the model's), its frame and its setpoint.

    Parameters
    ----------
    model : TaskModel
    goal : ndarray, shape (P,)
        This execution's goal (m).
    tau, goal_ramp_s, max_speed, goal_tolerance_m, lateral_tolerance_m, done_speed, settle_s,
    retract_speed, workspace
        As :class:`~tadmp.executor.Executor` documents them (``goal_ramp_s`` resolved: s).
    dt_nominal : float
        The model's sample period (s).
    """

    def __init__(
        self,
        model: TaskModel,
        goal: FloatArray,
        *,
        tau: float,
        goal_ramp_s: float,
        dt_nominal: float,
        max_speed: float,
        goal_tolerance_m: float,
        lateral_tolerance_m: float,
        done_speed: float,
        settle_s: float,
        retract_speed: float,
        workspace: FloatArray | None,
    ) -> None:
        P = model.position_dim
        model.dmp.demonstrated_velocity(0.0)  # its rollout, once per model: not in the loop
        self.dmp = copy.copy(model.dmp)
        self.tau = tau
        self.dt_nominal = dt_nominal
        self.max_step = max_speed * dt_nominal
        self._retract_step = retract_speed * dt_nominal
        self.goal_tolerance_m = goal_tolerance_m
        self.lateral_tolerance_m = lateral_tolerance_m
        self.done_speed = done_speed
        self.settle_s = settle_s
        self.workspace = workspace
        self._demo_start = model.dmp.start_
        self.inward = float(np.sign(model.dmp.goal_[2] - model.dmp.start_[2]))
        """The way the demonstration went along z (-1, 0 or 1): a tool past the goal that way
        is in."""
        # Frames: world = DMP frame + frame. With a ramp the DMP keeps the demonstrated goal and
        # the frame moves by the goal shift; without, the DMP's goal moves at once.
        self.goal_ramp_s = goal_ramp_s
        self._shift = goal - model.goal
        self.moving_frame = goal_ramp_s > 0
        self.ramp = self.moving_frame
        self.frame0 = np.zeros(P)  # the start's offset from the demonstrated start (at begin)
        self.frame = np.zeros(P)
        self.frame_rate = np.zeros(P)
        self._dmp_goal = model.dmp.goal_ + (0.0 if self.moving_frame else self._shift)
        # the DMP's goal is the equilibrium's; the features use the measured one
        self._eq_offset = model.dmp.goal_ - model.goal
        self.feature_goal = goal.copy()
        """The goal of the features (P,), world frame: the DMP's, moved by the frame, as measured."""
        self.hold_xy: FloatArray | None = None
        """The lateral position (2,) held after a search, if its resume plan holds one."""
        self.cmd = np.zeros(P)
        """The commanded position (P,) (m)."""
        self.vel = np.zeros(P)
        """The commanded velocity (P,) (m/s)."""
        self.retract_target: FloatArray | None = None
        """Where an abort that retracts backs off to; ``None`` holds."""
        self._up = np.eye(P)[2]  # the approach axis, +z: retracting backs off along it

    # ---------------------------------------------------------------------- the replay
    def begin(self, position: FloatArray) -> None:
        """Start at the measured ``position`` (P,): the setpoint there, the DMP from rest."""
        self.cmd = np.array(position, dtype=np.float64)
        if self.moving_frame:  # the DMP replays the demonstration; its frame carries the shift
            self.frame0 = self.cmd - self._demo_start
            self.frame = self.frame0.copy()
            if float(np.max(np.abs(self._shift - self.frame0))) < 1e-6:  # a pure translation
                self.ramp = False
        self.dmp.reset(start=self.cmd - self.frame, goal=self._dmp_goal, tau=self.tau)
        self._sync_feature_goal()

    @property
    def following(self) -> bool:
        """The DMP runs: not paused, and its phase is not over."""
        return not self.dmp.paused and not self.dmp.finished

    def target(self, dt: float) -> FloatArray:
        """One DMP step of ``dt`` (s) in the moving frame: the setpoint it asks for (P,)."""
        if self.ramp:
            self._move_frame()
        x = self.dmp.step(dt)[0] + self.frame
        if self.hold_xy is not None:
            x = x.copy()
            x[:2] = self.hold_xy
        return x

    def pause(self) -> None:
        self.dmp.pause()

    def resume_after_stall(self) -> None:
        """The streams came back: the DMP restarts from rest at the held setpoint (the
        controller held the tool there), at the phase where it stopped."""
        if not self.dmp.paused:
            self.dmp.resume(self.cmd - self.frame)

    def continue_from_setpoint(self) -> None:
        """The DMP, paused, restarts from rest at the setpoint, at the phase where it paused,
        towards the same goal."""
        self.dmp.resume(self.cmd - self.frame)

    def in_dmp_frame(self, p: FloatArray) -> FloatArray:
        """A world position (P,) in the DMP's frame."""
        return p - self.frame

    def resume(self, p_dmp: FloatArray, plan: ResumePlan) -> None:
        """Restart the DMP as a resume policy planned it (tadmp.core.recovery.resume). A plan
        that replays a stage restarts it at the demonstrated velocity at its time, so that it
        continues the demonstrated path from where the tool is; any other, from rest."""
        v = None
        if plan.replays and plan.time is not None:
            v = self.dmp.demonstrated_velocity(plan.time) / self.tau
        self.dmp.resume(p_dmp, velocity=v, goal_shift=plan.goal_shift, time=plan.time)
        self._sync_feature_goal()
        if plan.hold_xy is not None:
            self.hold_xy = plan.hold_xy

    @property
    def phase_s(self) -> float:
        """Where the replay is, in demonstration seconds."""
        return self.dmp.time / self.tau

    def at_depth(self, p: FloatArray) -> bool:
        """The tool at ``p`` (3,) (m) is at the goal's depth: short of it (z, the way the
        demonstration went) by less than ``goal_tolerance_m``, or past it that way."""
        dz = float(p[2] - self.feature_goal[2])
        short = -dz * self.inward if self.inward else abs(dz)
        return short < self.goal_tolerance_m

    def end_test(self, p: FloatArray, v: FloatArray) -> tuple[str, float] | None:
        """Once the phase has run out: ``("done", miss)`` at the goal and at rest,
        ``("goal_not_reached", miss)`` ``settle_s`` after it, else ``None``; ``miss`` is the
        distance (m) from the goal.

        At the goal: short of it in depth (z, the way the demonstration went from its start to
        its goal) by less than ``goal_tolerance_m``, or past it that way (an arm whose
        controller settles below its setpoint goes in deeper than the goal, and is in), and
        within ``lateral_tolerance_m`` of it in x and y. A demonstration without travel in z
        is judged both ways."""
        miss = p - self.feature_goal
        err = float(np.linalg.norm(miss))
        speed = math.sqrt(float(v @ v))
        if (
            self.at_depth(p)
            and math.hypot(miss[0], miss[1]) < self.lateral_tolerance_m
            and speed < self.done_speed
        ):
            return "done", err
        if self.dmp.time > self.tau * self.dmp.duration_ + self.settle_s:
            return "goal_not_reached", err
        return None

    def _move_frame(self) -> None:
        """Minimum-jerk motion of the DMP frame towards the goal shift, in the DMP's time."""
        T = self.tau * self.goal_ramp_s
        span = self._shift - self.frame0
        u = min(self.dmp.time / T, 1.0)
        self.frame = self.frame0 + (u**3 * (10 - 15 * u + 6 * u * u)) * span
        self.frame_rate = (30 * u * u * (1 - u) ** 2 / T) * span  # zero at u = 1
        self._sync_feature_goal()
        if u >= 1.0:
            self.ramp = False

    def _sync_feature_goal(self) -> None:
        self.feature_goal[:] = self.dmp.goal + self.frame - self._eq_offset

    # ---------------------------------------------------------------------- the setpoint
    def retract(self, distance: float) -> None:
        """From now on, back off ``distance`` (m) along +z from the current setpoint."""
        self.retract_target = self.cmd + distance * self._up

    def advance(self, target: FloatArray, dt: float, retracting: bool) -> None:
        """Move the setpoint towards ``target`` (P,) by at most one bounded step (towards the
        retraction's target instead while ``retracting`` and one is set); the velocity over
        ``dt`` (s), at least the nominal period, so bounded by the speed however close the
        stamps."""
        if retracting and self.retract_target is not None:
            target, step = self.retract_target, self._retract_step
        else:
            step = self.max_step
        dt_v = max(dt, self.dt_nominal)
        new = self._limit(target, step)
        self.vel = (new - self.cmd) / dt_v
        self.cmd = new

    def _limit(self, target: FloatArray, max_step: float) -> FloatArray:
        """Bound the setpoint step to ``max_step`` (m); never pass a non-finite target on."""
        if not np.all(np.isfinite(target)):
            return self.cmd.copy()
        delta = target - self.cmd
        n = float(np.sqrt(delta @ delta))
        if n > max_step:
            delta *= max_step / n
        out = self.cmd + delta
        if self.workspace is not None:
            out = np.clip(out, self.workspace[0], self.workspace[1])
        return out

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float | FloatArray]:
        """The DMP's constants and the setpoint's bounds, by the fused layout's names."""
        P = self.cmd.shape[0]
        return {**self.dmp.compiled_constants(), "max_step": self.max_step,
                "dt_nominal": self.dt_nominal, "has_workspace": float(self.workspace is not None),
                "ws": np.zeros((2, P)) if self.workspace is None else self.workspace}  # fmt: skip

    def packed_state(self) -> dict[str, float | FloatArray]:
        """The online state and the inputs constant while packed, by the fused layout's names."""
        st = self.dmp.get_online_state()
        return {
            "time": st["time"], "x": st["x"], "v": st["v"], "ramp": float(self.ramp),
            "goal_f": self.feature_goal, "frame": self.frame, "rate": self.frame_rate,
            "cmd": self.cmd,
            "t_dmp": st["t_dmp"], "t_ramp": self.tau * self.goal_ramp_s,
            "hold_flag": float(self.hold_xy is not None), "frame0": self.frame0,
            "span": self._shift - self.frame0, "eq": self._eq_offset, "goal": st["goal"],
            "amp": st["amp"], "hold": np.zeros(2) if self.hold_xy is None else self.hold_xy,
        }  # fmt: skip

    def unpack_state(self, state: dict[str, Any]) -> None:
        """Continue from the state the fused tick reached (its ``state`` names and ``vel``)."""
        self.dmp.set_online_state(time=float(state["time"]), x=state["x"], v=state["v"])
        self.ramp = float(state["ramp"]) > 0.0
        self.feature_goal[:] = state["goal_f"]
        self.frame, self.frame_rate = state["frame"], state["rate"]
        self.cmd, self.vel = state["cmd"], state["vel"]
