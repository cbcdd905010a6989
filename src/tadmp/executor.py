"""The online loop: one tick from observation to command, and the mode state machine.

``DMP -> RECOVERY (spiral) -> DMP (resumed) -> DONE``, or ``ABORTED`` with a reason. The executor
never emits a NaN or a setpoint step larger than ``max_speed * dt_nominal``; on bad input it holds
position (sensor faults) or retracts (force limit, failed recovery, goal not reached) and says why.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_float_array, check_positive
from tadmp.config import EXECUTOR
from tadmp.core.features import orientation_error
from tadmp.core.modes import ABORT_REASONS, HandBack, Mode, transition
from tadmp.core.orientation_plan import PARAMS, OrientationPlan
from tadmp.core.quaternion import about_z, multiply
from tadmp.core.recovery import (
    ALIGNED,
    STRATEGIES,
    RecoveryStrategy,
    ResumePlan,
    ResumePolicy,
    RotationalSearch,
    make_strategy,
)
from tadmp.data.log import ExecutionLog
from tadmp.errors import ConfigError, DataError, RecoveryFailed
from tadmp.model import TaskModel

__all__ = ["ABORT_REASONS", "Command", "Executor", "ExecutorStatus", "Observation"]

FloatArray = NDArray[np.float64]

DMP, RECOVERY, DONE, ABORTED = (m.label for m in Mode)
_RUNNING = (DMP, RECOVERY)
_MODE = {m.label: m for m in Mode}  # status.mode (a name) -> Mode


def _frozen(a: FloatArray) -> FloatArray:
    """``a``, read-only: commands share it, and a new array replaces it when it changes."""
    a.flags.writeable = False
    return a


_STILL = _frozen(np.zeros(3))
"""The angular velocity of a command that does not turn."""

_PAR_YAW_RATE, _PAR_MOVING = PARAMS.index("yaw_rate"), PARAMS.index("moving")


def _no_fused_tick(*args: object) -> int:
    raise RuntimeError("the fused tick is not available (numba is not installed)")


class Observation(NamedTuple):
    """What the robot measured at time ``t`` (s): position (m) and velocity (m/s), each
    (:attr:`TaskModel.position_dim <tadmp.model.TaskModel.position_dim>`,), force (N)
    (:attr:`~tadmp.model.TaskModel.force_dim`,); 3 each, x, y, z.

    Force is the wrench force the environment applies to the tool, world frame, tared. Optional:
    ``orientation`` (4,), the TCP's unit quaternion x, y, z, w in the frame of the position, and
    ``torque`` (3,) (N m), the wrench's torque about the TCP in the same frame and convention as
    the force, and ``angular_velocity`` (3,) (rad/s, world frame). A rotational search
    (:class:`~tadmp.core.recovery.RotationalSearch`) centres the part from the torque; the
    commands carry an orientation once the observations do. A model learnt with more than the
    paper's features (``TaskModel.features``) needs what they name in every observation.
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    force: FloatArray
    orientation: FloatArray | None = None
    torque: FloatArray | None = None
    angular_velocity: FloatArray | None = None


class Command(NamedTuple):
    """Setpoint for the Cartesian controller: ``position`` (m), ``velocity`` (m/s), each
    (:attr:`TaskModel.position_dim <tadmp.model.TaskModel.position_dim>`,); once the observations
    carry an orientation, ``orientation`` (4,) (unit quaternion x, y, z, w) and
    ``angular_velocity`` (3,) (rad/s, world frame), else ``None``. The orientation is the
    model's learnt one (its :class:`~tadmp.core.orientation.CartesianDMP`, from the first
    observed orientation) or, for a model without one, the first observed; either turned about
    +z by a rotational search."""

    t: float
    position: FloatArray
    velocity: FloatArray
    mode: str
    stage: str
    orientation: FloatArray | None = None
    angular_velocity: FloatArray | None = None


@dataclass
class ExecutorStatus:
    """Where the execution stands, in words and numbers."""

    mode: str = DMP
    stage: str = ""
    abort_reason: str | None = None
    message: str = "waiting for the first observation"
    failure_detected: bool = False
    detection_time_s: float | None = None
    recovery_strategy: str = "spiral"
    recovery_attempts: int = 0
    recovery_succeeded: bool = False
    recovery_duration_s: float = 0.0
    recovery_radius_m: float = 0.0
    """Lateral distance from where the search started to the hole, or the radius a failed
    search reached (m)."""
    recovery_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    recovery_yaw_deg: float = 0.0
    """The yaw about +z (deg) the last successful search turned the tool by (0 for a spiral)."""
    stalls: int = 0
    """Stalls of the sensor streams (longer than ``sensor_timeout_s``) the execution held through
    and resumed after."""
    error: RecoveryFailed | None = None
    """The evidence of a failed search (reason, radius, duration, last force)."""

    def as_dict(self) -> dict[str, object]:
        out = dict(self.__dict__)
        out["error"] = None if self.error is None else str(self.error)
        return out


class Executor:
    """Run a :class:`TaskModel` online, one :meth:`step` per control tick.

    Parameters
    ----------
    model : TaskModel
    goal : ndarray, shape (3,), optional
        Goal of this execution (m); the model's when not given. No retraining is needed: the
        classifier's features are goal-relative.
    tau : float
        Temporal scale of the DMP (2 = half speed).
    recovery : bool
        Run the model's recovery strategy (the spiral search) on a detected failure (else the DMP
        goes on and the failure is only reported).
    sensor_timeout_s : float
        Longest gap between valid observations (s) that the execution rides out as if nothing
        happened. Non-finite data for longer gives ``sensor_fault`` (hold position).
    resume_timeout_s : float
        A stall longer than ``sensor_timeout_s`` holds position; if the streams come back within
        ``resume_timeout_s`` (s) the execution resumes where it held (event ``resumed``), else it
        ends ``sensor_timeout`` (hold position). While no sample arrives, the adapter says how long
        the streams have been silent with :meth:`silent`. ``resume_timeout_s = sensor_timeout_s``
        turns resuming off.
    force_limit_n : float
        ``|F|`` over this aborts with ``force_limit`` and retracts.
    max_speed : float
        Bound on the setpoint speed (m/s); the step per tick is at most ``max_speed * dt_nominal``.
    goal_tolerance_m, lateral_tolerance_m : float
        Once the DMP's phase has finished, the execution is done when the depth is within
        ``goal_tolerance_m`` of the goal and the lateral position within ``lateral_tolerance_m``
        (the part's clearance lets the peg sit off the hole axis), and the tool has come to rest.
    done_speed : float
        The speed (m/s) under which the tool is at rest for ``done``.
    settle_s : float
        Time allowed after the phase ends to reach the goal before ``goal_not_reached``.
    retract_m, retract_speed : float
        How far (m) and how fast (m/s) to back off along +z after an abort that retracts.
    max_recoveries : int
        Failures beyond this many recoveries abort with ``repeated_failure``.
    grace_s : float
        After a search has found the hole, failures are not acted on for this long (s): the peg
        dropping in gives a short force transient that is not a new jam.
    goal_ramp_s : float or None
        Beyond the paper: the DMP replays the demonstration in a frame that starts at the offset of
        this execution's start from the demonstrated one and moves smoothly (minimum jerk) to the
        goal's offset over this time (s). The classifier sees the features in that moving frame
        (position relative to the moving goal, velocity relative to the frame's motion), so they
        stay like the demonstrated ones. Default: 80 % of the demonstrated first stage. ``0`` uses
        the paper's adaptation instead: the DMP of eq. (1) starts at the measured start and heads
        for the new goal, whose fast lateral motion leaves the demonstrated velocities.
    strategy : str
        The recovery strategy: ``"auto"`` (default) runs the rotational search
        (:class:`~tadmp.core.recovery.RotationalSearch`: centring by the contact torque and a yaw
        sweep) when the observation at the failure carries a finite torque, else the model's
        strategy; ``"model"`` always the model's; or a name of
        :data:`~tadmp.core.recovery.STRATEGIES`. Measured in simulation (``tadmp evaluate``,
        section "rotational"): the rotational search recovers lateral offsets in about a tenth of
        the spiral's time, and yaw errors that the spiral never recovers.
    spiral : dict, optional
        Parameters of the model's recovery strategy that override the model's (for the spiral:
        ``k``, ``omega``, ``max_radius``, ``pattern``, ...; see :class:`SpiralSearch`).
    rotational : dict, optional
        Parameters of the rotational search (``max_yaw``, ``yaw_period_s``, ...), over the
        model's ``rotational_params``.
    max_angular_speed : float
        Bound on the commanded orientation's rate (rad/s); the rotation per tick is at most
        ``max_angular_speed * dt_nominal``.
    follow_orientation : bool
        With a model that has an orientation part and observations that carry an orientation:
        command the learnt orientation (:class:`~tadmp.core.orientation_plan.OrientationPlan`: the
        orientation DMP from the first observed orientation to ``goal_orientation``, on the
        position DMP's clock, so a search's pause holds both). ``False`` (or a position-only
        model) holds the first observed orientation.
    goal_orientation : ndarray, shape (4,), optional
        Goal orientation of this execution (x, y, z, w); the demonstrated one when not given.
    workspace : ndarray, shape (2, P), optional
        Lower and upper bound of the allowed setpoints (m); a goal outside aborts with ``workspace``.
    log : bool
        Keep an :class:`ExecutionLog` (``executor.log``).
    log_pose : bool, optional
        Log the measured orientation and torque and the commanded orientation and angular
        velocity too (:data:`tadmp.data.log.POSE_COLUMNS`, NaN where there is none); default:
        when the model has an orientation part.
    fast : bool
        While the execution follows its DMP or runs a compiled recovery strategy, run each tick as
        one compiled call (:mod:`tadmp.core.tick`, when numba is installed; compiled here, in the
        constructor, never in the first tick). Every other tick, and every tick with ``False``,
        runs the numpy reference below, which the compiled tick is tested equal to.

    Every default is :data:`tadmp.config.EXECUTOR`'s; ``Executor(model, **cfg.kwargs())`` takes an
    :class:`~tadmp.config.ExecutorConfig` whole. The modes and their transitions are the table
    :data:`tadmp.core.modes.TRANSITIONS`; every mode change goes through :meth:`_go`, which
    follows it.
    """

    def __init__(
        self,
        model: TaskModel,
        goal: FloatArray | None = None,
        *,
        tau: float = EXECUTOR.tau,
        recovery: bool = EXECUTOR.recovery,
        sensor_timeout_s: float = EXECUTOR.sensor_timeout_s,
        resume_timeout_s: float = EXECUTOR.resume_timeout_s,
        force_limit_n: float = EXECUTOR.force_limit_n,
        max_speed: float = EXECUTOR.max_speed,
        goal_tolerance_m: float = EXECUTOR.goal_tolerance_m,
        lateral_tolerance_m: float = EXECUTOR.lateral_tolerance_m,
        done_speed: float = EXECUTOR.done_speed,
        settle_s: float = EXECUTOR.settle_s,
        retract_m: float = EXECUTOR.retract_m,
        retract_speed: float = EXECUTOR.retract_speed,
        max_recoveries: int = EXECUTOR.max_recoveries,
        grace_s: float = EXECUTOR.grace_s,
        goal_ramp_s: float | None = EXECUTOR.goal_ramp_s,
        workspace: FloatArray | None = None,
        strategy: str = EXECUTOR.strategy,
        spiral: dict[str, object] | None = None,
        rotational: dict[str, object] | None = None,
        max_angular_speed: float = EXECUTOR.max_angular_speed,
        follow_orientation: bool = EXECUTOR.follow_orientation,
        goal_orientation: FloatArray | None = None,
        log: bool = True,
        log_pose: bool | None = None,
        extra_log_columns: tuple[tuple[str, int], ...] = (),
        fast: bool = True,
    ) -> None:
        self.model = model
        # private copies: the online state of one execution never leaks into another
        self.dmp = copy.copy(model.dmp)
        self.classifier = copy.copy(model.classifier)
        self.detector = copy.copy(model.detector)
        self.dims = {"P": model.position_dim, "F": model.force_dim}  # the packed layout's too
        P = self.dims["P"]
        self.goal = model.goal.copy() if goal is None else as_float_array(goal, "goal", (P,))
        self.tau = check_positive(tau, "tau")
        self.recovery = bool(recovery)
        self.sensor_timeout_s = check_positive(sensor_timeout_s, "sensor_timeout_s")
        self.resume_timeout_s = check_positive(resume_timeout_s, "resume_timeout_s")
        if self.resume_timeout_s < self.sensor_timeout_s:
            raise ConfigError(f"resume_timeout_s ({self.resume_timeout_s} s) must be at least "
                              f"sensor_timeout_s ({self.sensor_timeout_s} s)")  # fmt: skip
        self.force_limit_n = check_positive(force_limit_n, "force_limit_n")
        self.max_speed = check_positive(max_speed, "max_speed")
        self.goal_tolerance_m = check_positive(goal_tolerance_m, "goal_tolerance_m")
        self.lateral_tolerance_m = check_positive(lateral_tolerance_m, "lateral_tolerance_m")
        self.done_speed = check_positive(done_speed, "done_speed")
        self.settle_s = float(settle_s)
        self.retract_m = float(retract_m)
        self.retract_speed = check_positive(retract_speed, "retract_speed")
        self.max_recoveries = int(max_recoveries)
        self.grace_s = float(grace_s)
        self.workspace = None if workspace is None else np.asarray(workspace, dtype=np.float64)
        if self.workspace is not None and self.workspace.shape != (2, P):
            raise ConfigError(f"workspace must be (2, {P}): lower and upper bound (m), got shape "
                              f"{self.workspace.shape}")  # fmt: skip
        params = {**model.recovery_params, **(spiral or {})}
        params.setdefault("force_limit_n", self.force_limit_n)
        if strategy not in ("auto", "model", *STRATEGIES):
            raise ConfigError(f"unknown recovery strategy {strategy!r}; choose 'auto', 'model' "
                              f"or one of {sorted(STRATEGIES)}")  # fmt: skip
        self.strategy_rule = strategy
        # the model's strategy, and the rotational search that 'auto' may choose at a failure
        self._strategies = {model.recovery_strategy: make_strategy(model.recovery_strategy, params)}
        rot = {"force_limit_n": self.force_limit_n, **model.rotational_params, **(rotational or {})}
        if model.recovery_strategy == RotationalSearch.name:
            rot = {**params, **(rotational or {})}
        self._strategies[RotationalSearch.name] = make_strategy(RotationalSearch.name, rot)
        if strategy not in ("auto", "model") and strategy not in self._strategies:
            self._strategies[strategy] = make_strategy(
                strategy, {"force_limit_n": self.force_limit_n}
            )
        chosen = model.recovery_strategy if strategy in ("auto", "model") else strategy
        self.strategy = self._strategies[chosen]
        self.max_angular_speed = check_positive(max_angular_speed, "max_angular_speed")
        self.resume_policy = ResumePolicy(model.resume_stage, self.grace_s)
        self.dt_nominal = float(model.info.get("sample_period_s", model.dmp.dt_))
        self.max_step = self.max_speed * self.dt_nominal
        self.max_yaw_step = self.max_angular_speed * self.dt_nominal
        self.follow_orientation = bool(follow_orientation)
        self._plan: OrientationPlan | None = None
        self._goal_q: FloatArray | None = None
        if goal_orientation is not None:
            if model.orientation_dmp is None or not follow_orientation:
                raise ConfigError("goal_orientation needs a model with an orientation part "
                                  "(trained on a recording with orientation) and "
                                  "follow_orientation")  # fmt: skip
            self._goal_q = as_float_array(goal_orientation, "goal_orientation", (4,))
            n = float(np.linalg.norm(self._goal_q))
            if not 0.99 < n < 1.01:
                raise ConfigError(f"goal_orientation must be a unit quaternion x, y, z, w, got "
                                  f"{self._goal_q.tolist()} (norm {n:.3g})")  # fmt: skip
        if model.orientation_dmp is not None and follow_orientation:
            self._plan = OrientationPlan(model.orientation_dmp, tau=self.tau, dt=self.dt_nominal,
                                         extra_time=self.settle_s + 1.0)  # fmt: skip
            par = self._plan.params
            par[PARAMS.index("max_angle")] = self.max_yaw_step
            par[PARAMS.index("min_dt")] = self.dt_nominal
        self.status = ExecutorStatus(
            stage=model.stage_names[0], recovery_strategy=self.strategy.name
        )
        self._log_pose = model.orientation_dmp is not None if log_pose is None else bool(log_pose)
        self.log = self._new_log(extra_log_columns, self._log_pose) if log else None
        self._pose_at = (self.log.columns["orientation"].start
                         if self._log_pose and self.log is not None else 0)  # fmt: skip
        self._obs_q: FloatArray | None = None
        self._obs: Observation | None = None
        # the goal orientation of the orientation features: this execution's, else the model's
        self._feature_q_goal = np.array([0.0, 0.0, 0.0, 1.0])
        if "orientation" in model.features:
            if model.orientation_dmp is None:
                raise ConfigError("the model's features use the orientation but it has no "
                                  "orientation part (no goal orientation)")  # fmt: skip
            q_goal = model.orientation_dmp.goal_orientation_
            self._feature_q_goal = q_goal if self._goal_q is None else self._goal_q
        self._names = model.stage_names
        # Frames: world = DMP frame + self._frame. With a ramp the DMP keeps the demonstrated goal
        # and the frame moves by the goal shift; without, the DMP's goal moves at once.
        first = float(model.stage_starts[1]) if len(model.stage_starts) > 1 else 0.0
        self.goal_ramp_s = 0.8 * first if goal_ramp_s is None else float(goal_ramp_s)
        self._shift = self.goal - model.goal
        self._moving_frame = self.goal_ramp_s > 0
        self._ramp = self._moving_frame
        self._frame0 = np.zeros(P)  # the start's offset from the demonstrated start (at _begin)
        self._frame = np.zeros(P)
        self._frame_rate = np.zeros(P)
        self._dmp_goal = model.dmp.goal_ + (0.0 if self._moving_frame else self._shift)
        # the DMP's goal is the equilibrium's; the features use the measured one
        self._eq_offset = model.dmp.goal_ - model.goal
        self._feature_goal = self.goal.copy()
        # the online state of the reference tick (the fused tick carries it while _packed)
        self._started = False
        self._cmd = np.zeros(P)
        self._vel = np.zeros(P)
        self._up = np.eye(P)[2]  # the approach axis, +z: retracting backs off along it
        self._t0 = 0.0
        self._t_prev = -math.inf
        self._t_good = -math.inf
        self._bad_since: float | None = None
        self._holding = False  # silent() found the streams stalled; the next sample resumes
        self._grace_until = -math.inf
        self._retract_target: FloatArray | None = None
        self._stage = 0
        self._post = np.zeros(len(self._names))
        self._failure_stage = 0
        self._failure_count = 0
        self._hold_xy: FloatArray | None = None
        # orientation: the first observed (x, y, z, w), turned about +z by the commanded yaw
        self._q0: FloatArray | None = None
        self._q_cmd: FloatArray | None = None
        self._w_cmd: FloatArray = _STILL
        self._o = np.zeros(7)  # the plan's command: orientation (4,), angular velocity (3,)
        self._yaw = 0.0  # commanded yaw (rad) about +z from the first observed orientation
        self._yaw_search0 = 0.0  # the commanded yaw when the running search started
        self._yaw_target = 0.0
        self._yaw_rate = 0.0
        self._torque: FloatArray | None = None
        self.yaw_trace: list[tuple[float, float]] = []
        """(t, commanded yaw (rad)) at the start and at every change of the commanded yaw."""
        self._packed = False  # True while the fused tick's vector S holds the online state
        self._fused: Callable[..., int] = _no_fused_tick
        from tadmp.core import kernels

        # a model with more than the paper's features, or whose detector judges the wrench: the
        # reference tick builds them from the observations' fields named in _need
        self._extra = tuple(model.features[3:])
        self._wrench = bool(model.detector.wrench)
        self._need = tuple(b for b in ("torque", "orientation", "angular_velocity")
                           if b in self._extra or (b == "torque" and self._wrench))  # fmt: skip
        self.fast = bool(fast) and kernels.AVAILABLE and not self._extra and not self._wrench
        if self.fast:
            self._prepare_fused()

    def _new_log(self, extra: tuple[tuple[str, int], ...] = (), pose: bool = False) -> ExecutionLog:
        """An empty log of this model's stages and axes."""
        return ExecutionLog(self.model.stage_names, position_dim=self.dims["P"],
                            force_dim=self.dims["F"], extra=extra, pose=pose)  # fmt: skip

    # ------------------------------------------------------------------ the mode machine
    def _go(self, t: float, reason: str, message: str) -> None:
        """Take the transition ``reason`` of :data:`tadmp.core.modes.TRANSITIONS` now."""
        tr = transition(reason)
        mode = _MODE[self.status.mode]
        if mode not in tr.source:
            raise RuntimeError(f"transition {reason!r} from mode {mode.label!r} is not in the mode "
                               f"table (it leaves {sorted(m.label for m in tr.source)})")  # fmt: skip
        self.status.mode = tr.target.label
        if tr.target is not Mode.ABORTED:
            self._event(t, reason, message)
            return
        self.status.abort_reason = reason
        self.status.message = message
        if tr.retract:
            self._retract_target = self._cmd + self.retract_m * self._up
        if self.log is not None:
            self.log.event(t, "aborted", message)

    @property
    def mode(self) -> str:
        return self.status.mode

    @property
    def holding(self) -> bool:
        """The streams are stalled (:meth:`silent`): holding position until they return."""
        return self._holding and not self.finished

    @property
    def finished(self) -> bool:
        """True in ``done`` and ``aborted``."""
        return self.status.mode in (DONE, ABORTED)

    def halt(self, t: float, reason: str, message: str) -> None:
        """Stop the execution from outside the loop and hold position (``aborted`` with
        ``reason``), e.g. a stop request or a sensor stream that fell silent. Nothing happens once
        the execution has finished."""
        if reason not in ABORT_REASONS:
            raise ValueError(f"unknown abort reason {reason!r}; reasons: {list(ABORT_REASONS)}")
        if self._packed:
            self._unpack()
        if not self.finished:
            self._go(float(t), reason, message)

    # ---------------------------------------------------------------------------- tick
    def step(self, obs: Observation) -> Command:
        """One control tick: observation in, command out (appended to the log)."""
        q = obs.orientation
        if self._packed and q is not None and self._q0 is not None:
            if not math.isfinite(sum(q.tolist())):  # NaN or inf in any component
                self._unpack()  # a sensor fault: the reference tick holds, then aborts
        if self._packed:  # the steady tick (DMP or spiral), in one compiled call (tadmp.core.tick)
            log = self.log
            t = float(obs.t)
            row = log.pending_row() if log is not None else self._row
            k = self._fused(
                self._C, self._at, self._S, obs.position, obs.velocity, obs.force, t, row
            )
            if k >= 0:
                st = self.status
                st.stage = self._names[k]
                if self._q_cmd is None:
                    if log is not None:
                        if self._log_pose:
                            self._write_pose(row, None, obs.torque)
                        log.commit_row()
                    return Command(t, self._S_cmd.copy(), self._S_vel.copy(), st.mode, st.stage)
                plan = self._plan
                if plan is not None and st.mode == DMP:  # its params: moving, no yaw rate
                    S, o = self._S, self._o
                    at = -1
                    if log is not None and self._log_pose:  # the kernel logs the command
                        at = self._pose_at
                        row[at : at + 4] = q
                        row[at + 4 : at + 7] = math.nan if obs.torque is None else obs.torque
                        at += 7
                    self._orientation_kernel(plan.table, plan.params, S.item(self._S_time),
                                             S.item(self._S_dt), o, row, at)  # fmt: skip
                    o = o.copy()
                    self._q_cmd, self._w_cmd = o[:4], o[4:]
                elif log is not None and self._log_pose:
                    self._write_pose(row, q, obs.torque)
                if log is not None:
                    log.commit_row()
                return Command(t, self._S_cmd.copy(), self._S_vel.copy(), st.mode, st.stage,
                               self._q_cmd, self._w_cmd)  # fmt: skip
            return self._hand_back(HandBack(k), obs)
        cmd = self._step(obs)
        if self.fast and self._steady():
            self._pack()
        return cmd

    def _step(self, obs: Observation) -> Command:
        """The reference tick: input checks, then :meth:`_tick`."""
        t = float(obs.t)
        if not self._started:
            if not (np.isfinite(obs.position).all() and np.isfinite(t)):
                raise DataError(
                    "the first observation must have a finite time and position, got "
                    f"t={obs.t!r}, position={np.asarray(obs.position).tolist()}"
                )
            self._begin(obs)
        if not t > self._t_prev:  # stale or out-of-order: ignore, repeat the last command
            return self._command(t, np.zeros(self.dims["P"]), log_obs=None)
        dt = t - self._t_prev
        self._t_prev = t
        p, v, f = obs.position, obs.velocity, obs.force
        finite = bool(np.isfinite(p).all() and np.isfinite(v).all() and np.isfinite(f).all())
        if finite and self._q0 is not None and obs.orientation is not None:
            finite = bool(np.isfinite(obs.orientation).all())
        if finite and self._need:  # what the features need, there and finite
            finite = all(getattr(obs, b) is not None and bool(np.isfinite(getattr(obs, b)).all())
                         for b in self._need)  # fmt: skip
        self._torque = self._valid_torque(obs)
        self._obs_q = obs.orientation
        self._obs = obs
        if not self.finished:
            gap = t - self._t_good
            if gap > self.sensor_timeout_s and finite:
                if gap > self.resume_timeout_s:
                    self._go(t, "sensor_timeout", f"no sensor data for {1e3 * gap:.0f} ms "
                             f"(limit {1e3 * self.resume_timeout_s:.0f} ms to resume): holding "
                             "position")  # fmt: skip
                else:
                    dt = self._resume_stream(t, gap)
            elif not finite:
                if self._bad_since is None:
                    self._bad_since = t
                    self._event(t, "hold", "sensor data is NaN or infinite: holding position")
                if gap > self.sensor_timeout_s:
                    self._go(t, "sensor_fault", "sensor data stayed NaN or infinite for "
                             f"{1e3 * gap:.0f} ms: holding position")  # fmt: skip
                return self._command(t, np.zeros(self.dims["P"]), log_obs=None)
        if not finite:
            return self._command(t, np.zeros(self.dims["P"]), log_obs=None)
        self._t_good = t
        self._bad_since = None
        return self._tick(obs, t, dt)

    @staticmethod
    def _valid_torque(obs: Observation) -> FloatArray | None:
        """The observation's torque when it has a finite one, else ``None``."""
        tq = obs.torque
        if tq is None or not np.isfinite(tq).all():
            return None
        return np.asarray(tq, dtype=np.float64)

    def silent(self, gap_s: float, what: str = "sensor data") -> None:
        """The adapter's watchdog: no sample has arrived for ``gap_s`` (s), on its own clock.

        Beyond ``sensor_timeout_s`` the execution holds position (event ``hold``, once) and the
        status says so; beyond ``resume_timeout_s`` it ends ``sensor_timeout``. ``what`` names the
        silent streams in the message. Nothing happens before the first sample or once the
        execution has finished.
        """
        if not self._started or self.finished or not gap_s > self.sensor_timeout_s:
            return
        if self._packed:
            self._unpack()
        t = self._t_good + float(gap_s)
        if gap_s > self.resume_timeout_s:
            self._go(t, "sensor_timeout", f"no {what} for {1e3 * gap_s:.0f} ms (limit "
                     f"{1e3 * self.resume_timeout_s:.0f} ms to resume): holding position")  # fmt: skip
        elif not self._holding:
            self._holding = True
            self._event(t, "hold", f"no {what} for {1e3 * gap_s:.0f} ms: holding position; the "
                        f"execution resumes if it returns within "
                        f"{1e3 * self.resume_timeout_s:.0f} ms")  # fmt: skip

    def _resume_stream(self, t: float, gap: float) -> float:
        """A sample after a stall of ``gap`` s (over sensor_timeout_s, within resume_timeout_s):
        continue from where the execution held, as if the stall had lasted one nominal tick.

        The DMP restarts from rest at the held setpoint (the controller held the tool there), at
        the phase where it stopped; a search's clock and the grace period skip the stall. Returns
        the tick's time step (the nominal one)."""
        lost = gap - self.dt_nominal
        self._holding = False
        if self.status.mode == DMP and not self.dmp.paused:
            self.dmp.resume(self._cmd - self._frame)
        elif self.status.mode == RECOVERY:
            self.strategy.skip(lost)
        self._grace_until += lost
        self.status.stalls += 1
        self._event(t, "resumed", f"resumed after a {1e3 * gap:.0f} ms gap in the sensor data "
                    f"(limit {1e3 * self.resume_timeout_s:.0f} ms)")  # fmt: skip
        return self.dt_nominal

    def _extra_features(self, obs: Observation) -> list[FloatArray]:
        """The blocks of the model's features beyond the paper's, from ``obs`` (checked finite:
        tadmp.core.features: torque, orientation error from the goal's, angular velocity)."""
        out = []
        for block in self._extra:
            if block == "torque":
                out.append(np.asarray(obs.torque, dtype=np.float64))
            elif block == "orientation":
                out.append(orientation_error(np.asarray(obs.orientation, dtype=np.float64),
                                             self._feature_q_goal))  # fmt: skip
            else:
                out.append(np.asarray(obs.angular_velocity, dtype=np.float64))
        return out

    def _tick(self, obs: Observation, t: float, dt: float) -> Command:
        """Perception (eqs. 8-10) on a valid sample ``obs``, then :meth:`_act`."""
        p, v, f = obs.position, obs.velocity, obs.force
        u = np.concatenate((p - self._feature_goal, f, v - self._frame_rate))
        if self._extra:
            u = np.concatenate((u, *self._extra_features(obs)))
        post = self.classifier.update(u, dt)
        k = int(np.argmax(post))
        if self._wrench:  # the detector judges force and torque together (checked finite)
            w = np.concatenate((f, np.asarray(obs.torque, dtype=np.float64)))
            d, thr, failure = self.detector.update(w, k)
        else:
            d, thr, failure = self.detector.update(f, k)
        return self._act(t, dt, p, v, f, post, k, d, thr, failure, math.sqrt(float(f @ f)))

    def _act(
        self,
        t: float,
        dt: float,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        post: FloatArray,
        k: int,
        d: float,
        thr: float,
        failure: bool,
        fmag: float,
    ) -> Command:
        """The tick after perception: the mode's rows of the table, the target, :meth:`_finish`."""
        self._stage = k
        self.status.stage = self._names[k]
        if self.status.mode in _RUNNING and fmag > self.force_limit_n:
            self._go(t, "force_limit", f"force {fmag:.1f} N exceeded the limit of "
                     f"{self.force_limit_n:.0f} N: retracting")  # fmt: skip
        if self.status.mode == DMP and failure and t >= self._grace_until:
            self._on_failure(t, p, k, d, thr)
        mode = self.status.mode
        if mode == DMP:
            target = self._dmp_tick(t, dt, p, v)
        elif mode == RECOVERY:
            target = self._recovery_tick(t, p, f)
        else:
            target = self._cmd
        return self._finish(t, dt, target, p, v, f, post, d, thr, failure)

    def _finish(
        self,
        t: float,
        dt: float,
        target: FloatArray,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        post: FloatArray,
        d: float,
        thr: float,
        failure: bool,
    ) -> Command:
        """Bound the step to ``target`` (or retract), log the row, return the command."""
        if self.status.mode == ABORTED and self._retract_target is not None:
            target, step = self._retract_target, self.retract_speed * self.dt_nominal
        else:
            step = self.max_step
        # velocity over at least the nominal period: bounded by max_speed however close the stamps
        dt_v = max(dt, self.dt_nominal)
        new = self._limit(target, step)
        self._vel = (new - self._cmd) / dt_v
        self._cmd = new
        if self._q0 is not None:
            self._turn(t, dt_v)
        return self._command(t, self._vel, log_obs=(p, v, f, post, d, thr, failure))

    def _turn(self, t: float, dt_v: float) -> None:
        """The commanded orientation: move the yaw towards the search's (bounded by
        ``max_angular_speed``; it holds where the search left it, and on an abort), then turn
        the first observed orientation, or the learnt one (:meth:`_orient`), by it."""
        plan = self._plan
        if self.status.mode != RECOVERY:
            self._yaw_rate = 0.0
        else:
            step = min(max(self._yaw_target - self._yaw, -self.max_yaw_step), self.max_yaw_step)
            self._yaw_rate = step / dt_v
            if step != 0.0:
                self._yaw += step
                self.yaw_trace.append((t, self._yaw))
                if plan is None:
                    q = multiply(about_z(self._yaw), self._q0)  # type: ignore[arg-type]
                    self._q_cmd = _frozen(q)
                else:
                    plan.set_yaw(self._yaw)
        if plan is not None:
            moving = self.status.mode == DMP and not self.dmp.paused
            self._orient(plan, self.dmp.time, dt_v, moving)
        elif self._yaw_rate == 0.0:
            self._w_cmd = _STILL
        else:
            self._w_cmd = _frozen(np.array([0.0, 0.0, self._yaw_rate]))

    def _orient(self, plan: OrientationPlan, time: float, dt_v: float, moving: bool) -> None:
        """The learnt orientation's command at phase time ``time`` (s), within one bounded step
        of the last (:meth:`OrientationPlan.command`, or its compiled version when ``fast``)."""
        if self.fast:
            par = plan.params
            par[_PAR_YAW_RATE], par[_PAR_MOVING] = self._yaw_rate, float(moving)
            self._orientation_kernel(plan.table, par, time, dt_v, self._o, self._o, -1)
        else:
            q, w = plan.command(time, self._o[:4], yaw_rate=self._yaw_rate,
                                max_angle=self.max_yaw_step, dt=dt_v, moving=moving)  # fmt: skip
            self._o[:4], self._o[4:] = q, w
        o = self._o.copy()
        self._q_cmd, self._w_cmd = o[:4], o[4:]

    def _on_failure(self, t: float, p: FloatArray, k: int, d: float, thr: float) -> None:
        """A failure outside the grace period: ``failure``, ``repeated_failure`` or an event."""
        st = self.status
        into = t - self._t0
        if not st.failure_detected:
            st.failure_detected = True
            st.detection_time_s = into
        what = (f"contact failure detected {into:.1f} s into the execution during "
                f"{self._names[k]} (force distance {d:.1f} > threshold {thr:.1f})")  # fmt: skip
        if not self.recovery:
            if self._failure_count == 0:
                self._event(t, "failure", what + "; recovery is off, continuing the DMP")
            self._failure_count += 1
            return
        phase_s = self.dmp.time / self.tau  # where the replay is, in demonstration seconds
        free_until = float(self.model.stage_starts[1]) if len(self._names) > 1 else 0.0
        if phase_s < free_until:  # nothing was touched here, whatever a biased force says
            self._go(t, "free_space_failure",
                     what + f": the demonstration was still in free space ({self._names[0]}, "
                     f"until {free_until:.1f} s; the replay is at {phase_s:.1f} s), so this is no "
                     "jam: check the force sensor (tare, bias, frame) or look for a collision; "
                     "holding")  # fmt: skip
            return
        if st.recovery_attempts >= self.max_recoveries:
            self._go(t, "repeated_failure",
                     what + f" after {st.recovery_attempts} recoveries: retracting")  # fmt: skip
            return
        st.recovery_attempts += 1
        self.dmp.pause()
        self._failure_stage = k
        self.strategy = self._choose_strategy()
        st.recovery_strategy = self.strategy.name
        self._yaw_search0 = self._yaw
        self.strategy.start(t, p, float(self._cmd[2]))
        self._go(t, "failure",
                 what + f"; pausing the DMP and starting a {self.strategy.name} search")  # fmt: skip

    def _choose_strategy(self) -> RecoveryStrategy:
        """The strategy of this failure (see ``strategy`` in the class docstring): with ``auto``,
        the rotational search when the failure's observation has a finite torque."""
        rule = self.strategy_rule
        if rule == "auto":
            rule = RotationalSearch.name if self._torque is not None else "model"
        if rule == "model":
            rule = self.model.recovery_strategy
        return self._strategies[rule]

    def _dmp_tick(self, t: float, dt: float, p: FloatArray, v: FloatArray) -> FloatArray:
        if self._ramp:
            self._move_frame()
        x = self.dmp.step(dt)[0] + self._frame
        if self._hold_xy is not None:
            x = x.copy()
            x[:2] = self._hold_xy
        if self.dmp.finished:
            self._check_end(t, p, v)
        return x

    def _check_end(self, t: float, p: FloatArray, v: FloatArray) -> None:
        """Once the phase has run out: ``done`` at the goal and at rest, or ``goal_not_reached``."""
        dmp = self.dmp
        miss = p - self._feature_goal
        err = float(np.linalg.norm(miss))
        speed = math.sqrt(float(v @ v))
        if (
            abs(miss[2]) < self.goal_tolerance_m
            and math.hypot(miss[0], miss[1]) < self.lateral_tolerance_m
            and speed < self.done_speed
        ):
            self._go(t, "done", f"insertion complete {t - self._t0:.1f} s after the start "
                     f"({1e3 * err:.1f} mm from the goal)")  # fmt: skip
        elif dmp.time > self.tau * dmp.duration_ + self.settle_s:
            self._go(t, "goal_not_reached", f"the goal was not reached: {1e3 * err:.1f} mm away "
                     f"{self.settle_s:.0f} s after the motion ended: retracting")  # fmt: skip

    def _recovery_tick(self, t: float, p: FloatArray, f: FloatArray) -> FloatArray:
        """One tick of the recovery strategy; its end takes ``recovered`` or its end reason."""
        strategy = self.strategy
        res = strategy.step(t, p, f, self._torque)
        self._yaw_target = self._yaw_search0 + res.yaw
        if not res.done:
            return res.position
        st = self.status
        st.recovery_duration_s += strategy.elapsed
        if res.reason == ALIGNED:
            offset = strategy.offset
            st.recovery_radius_m = float(np.hypot(*offset))
            st.recovery_succeeded = True
            st.recovery_offset_m = [float(offset[0]), float(offset[1])]
            st.recovery_yaw_deg = math.degrees(res.yaw)
            p_dmp = p - self._frame
            plan = self.resume_policy.plan(
                stage_names=self._names, stage_starts=self.model.stage_starts,
                failure_stage=self._failure_stage, p_dmp=p_dmp, dmp_goal=self.dmp.goal,
                p_world=p, offset=offset,
            )  # fmt: skip
            self._resume(t, p_dmp, plan)
            self._go(t, "recovered", f"{strategy.describe(ALIGNED)}; resuming the demonstrated "
                     f"{self._names[plan.stage]}")  # fmt: skip
            return p.copy()
        reason = res.reason or "timeout"
        st.recovery_radius_m = float(strategy.evidence().get("radius_m", 0.0))
        st.recovery_succeeded = False
        st.error = strategy.failure(reason)
        self._go(t, reason, f"{strategy.describe(reason)}: retracting")
        return self._cmd

    def _resume(self, t: float, p_dmp: FloatArray, plan: ResumePlan) -> None:
        """Restart the DMP as the resume policy planned (tadmp.core.recovery.resume)."""
        self.dmp.resume(p_dmp, goal_shift=plan.goal_shift, time=plan.time)
        self._sync_feature_goal()
        if plan.hold_xy is not None:
            self._hold_xy = plan.hold_xy
        self._grace_until = t + plan.grace_s

    def _move_frame(self) -> None:
        """Minimum-jerk motion of the DMP frame towards the goal shift, in the DMP's time."""
        T = self.tau * self.goal_ramp_s
        span = self._shift - self._frame0
        u = min(self.dmp.time / T, 1.0)
        self._frame = self._frame0 + (u**3 * (10 - 15 * u + 6 * u * u)) * span
        self._frame_rate = (30 * u * u * (1 - u) ** 2 / T) * span * (u < 1.0)
        self._sync_feature_goal()
        if u >= 1.0:
            self._ramp = False

    def _sync_feature_goal(self) -> None:
        """Goal of the features, world frame: the DMP's goal, moved by the frame, as measured."""
        self._feature_goal[:] = self.dmp.goal + self._frame - self._eq_offset

    def _begin(self, obs: Observation) -> None:
        for block in self._need:
            if getattr(obs, block) is not None:
                continue
            who = (f"the model's stage features {list(self.model.features)} need"
                   if block in self._extra else "the model's failure detector judges force and "
                   "torque: it needs")  # fmt: skip
            raise DataError(f"{who} the {block.replace('_', ' ')} in every observation "
                            f"(Observation.{block}); the first one has none")  # fmt: skip
        self._started = True
        self._cmd = np.array(obs.position, dtype=np.float64)
        q = obs.orientation
        if q is not None:
            q = np.asarray(q, dtype=np.float64)
            n = float(np.linalg.norm(q))
            if not (np.isfinite(q).all() and n > 0.5):
                raise DataError(f"the first observation's orientation must be a finite unit "
                                f"quaternion (x, y, z, w), got {q.tolist()}")  # fmt: skip
            self._q0 = q / n
            self._q_cmd = _frozen(self._q0.copy())
            self._o[:4] = self._q0
            if self._plan is not None:
                self._plan.start(self._q0, self._goal_q)
            self.yaw_trace.append((float(obs.t), 0.0))
        if self._moving_frame:  # the DMP replays the demonstration; its frame carries the shift
            self._frame0 = self._cmd - self.model.dmp.start_
            self._frame = self._frame0.copy()
            if float(np.max(np.abs(self._shift - self._frame0))) < 1e-6:  # a pure translation
                self._ramp = False
        self.dmp.reset(start=self._cmd - self._frame, goal=self._dmp_goal, tau=self.tau)
        self._sync_feature_goal()
        self.classifier.reset()
        self.detector.reset()
        self._t_prev = self._t_good = float(obs.t)
        self._t0 = float(obs.t)
        self.status.message = "executing the demonstrated motion"
        if self.workspace is not None:
            lo, hi = self.workspace
            if np.any(self.goal < lo) or np.any(self.goal > hi):
                self._go(float(obs.t), "workspace", f"the goal {np.round(self.goal, 4).tolist()} m "
                         f"is outside the workspace {self.workspace.tolist()}")  # fmt: skip

    def _event(self, t: float, kind: str, message: str) -> None:
        self.status.message = message
        if self.log is not None:
            self.log.event(t, kind, message)

    def _limit(self, target: FloatArray, max_step: float) -> FloatArray:
        """Bound the setpoint step to ``max_step`` (m); never pass a non-finite target on."""
        if not np.all(np.isfinite(target)):
            return self._cmd.copy()
        delta = target - self._cmd
        n = float(np.sqrt(delta @ delta))
        if n > max_step:
            delta *= max_step / n
        out = self._cmd + delta
        if self.workspace is not None:
            out = np.clip(out, self.workspace[0], self.workspace[1])
        return out

    def _command(self, t: float, vel: FloatArray, log_obs: tuple | None) -> Command:
        if self._q_cmd is None:
            cmd = Command(t, self._cmd.copy(), vel.copy(), self.status.mode, self.status.stage)
        else:
            w = self._w_cmd if log_obs is not None else _STILL  # a held tick does not turn
            cmd = Command(t, self._cmd.copy(), vel.copy(), self.status.mode, self.status.stage,
                          self._q_cmd, w)  # fmt: skip
        if self.log is not None and log_obs is not None:
            p, v, f, post, d, thr, failure = log_obs
            row = self.log.next_row()
            c = self.log.columns
            row[0] = t
            row[c["position"]] = p
            row[c["velocity"]] = v
            row[c["force"]] = f
            row[c["stage"]] = self._stage
            row[c["posterior"]] = post
            row[c["distance"]] = d
            row[c["threshold"]] = thr
            row[c["failure"]] = 1.0 if failure else 0.0
            row[c["mode"]] = _MODE[self.status.mode].value
            row[c["command_position"]] = self._cmd
            row[c["command_velocity"]] = vel
            if self._log_pose:
                self._write_pose(row, self._obs_q, self._torque)
        return cmd

    def _write_pose(self, row: FloatArray, q: FloatArray | None, torque: FloatArray | None) -> None:
        """The pose columns of a log row (tadmp.data.log.POSE_COLUMNS): NaN where there is none."""
        i = self._pose_at
        row[i : i + 4] = math.nan if q is None else q
        row[i + 4 : i + 7] = math.nan if torque is None else torque
        if self._q_cmd is None:
            row[i + 7 : i + 14] = math.nan
        else:
            row[i + 7 : i + 11] = self._q_cmd
            row[i + 11 : i + 14] = self._w_cmd

    # --------------------------------------------- the fused steady tick (tadmp.core.tick)
    # While _packed, the vector _S holds the online state (DMP, frame, filter, detector count,
    # spiral, command); _pack and _unpack move it between _S and the Python objects, which are
    # the truth otherwise. Both work by the names of tick.LAYOUT (_packed_values says which).
    def _prepare_fused(self) -> None:
        """Pack the constants of the fused steady tick and compile it (or load it from the cache)."""
        from tadmp.core import tick

        tick.warm_up()  # compiles every kernel the tick calls
        clf, det, dmp = self.classifier, self.detector, self.dmp
        P = tick.LAYOUT.build(K=clf.n_stages_, Q=clf.n_classes_, N=dmp.centers_.shape[0],
                              n=clf.n_features_in_, **self.dims)  # fmt: skip
        C = P.zeros("C")
        scalars = {
            "filter": float(clf.temporal_filter), "phases": float(clf.phases),
            "tolerant": float(det.transition_tolerant),
            "persistence": float(det.persistence), "sustain": float(det.sustain),
            "min_force": float(det.min_failure_force_n_),
            "force_limit": self.force_limit_n, "sensor_timeout": self.sensor_timeout_s,
            "max_step": self.max_step, "dt_nominal": self.dt_nominal, "alpha": dmp.alpha,
            "beta": dmp.beta_, "alpha_s": dmp.alpha_s, "log": float(self.log is not None),
            "has_workspace": float(self.workspace is not None),
            "recovery_code": float(Mode.RECOVERY.value),
            "w": clf._w_folded, "b": clf._b_folded, "const": clf._const,
            "prior": clf.log_priors_, "dwell": clf.dwell_s_ * clf.dwell_scale,
            "means": det.means_, "prec": det.precisions_, "thr": det.thresholds_,
            "centers": dmp.centers_, "widths": dmp.widths_, "weights": dmp.weights_,
            "ws": np.zeros((2, self.dims["P"])) if self.workspace is None else self.workspace,
        }  # fmt: skip
        if self.strategy.compiled:
            for name, value in self.strategy.get_params().items():
                scalars[tick.SPIRAL + name] = (
                    float(value == "constant_speed") if name == "pattern" else value
                )
        for name, value in scalars.items():
            C[P.slice("C", name)] = np.ravel(value)
        self._P, self._C, self._at = P, C, P.at
        self._S = P.zeros("S")
        self._S_cmd = self._S[P.slice("S", "cmd")]
        self._S_vel = self._S[P.slice("S", "vel")]
        self._S_time = P.slice("S", "time").start
        self._S_dt = P.slice("S", "dt").start
        self._row = self._new_log().next_row().copy()  # the row when not logging
        self._fused = tick.steady_tick
        from tadmp.core.kernels import orientation_command

        self._orientation_kernel = orientation_command

    def _steady(self) -> bool:
        """The fused tick can take over: following the DMP (not paused, phase not over) or
        running a compiled recovery strategy."""
        if not self._started:
            return False
        mode = self.status.mode
        if mode == DMP:
            return not self.dmp.paused and not self.dmp.finished
        return mode == RECOVERY and self.strategy.compiled and self.strategy.active

    def _packed_values(self) -> dict[str, Any]:
        """Every "state" and "input" entry of S (tadmp.core.tick), and while searching the
        strategy's ("spiral"), by name."""
        from tadmp.core import tick

        st = self.dmp._state()
        clf = self.classifier
        belief = clf._belief if clf._belief is not None else clf._initial_belief()
        values: dict[str, Any] = {
            # state: packed, and taken back by _unpack
            "t_prev": self._t_prev, "t_good": self._t_good, "time": st.time,
            "count": float(self.detector._count), "count_long": float(self.detector._long),
            "ramp": float(self._ramp), "belief": belief,
            "goal_f": self._feature_goal, "frame": self._frame, "rate": self._frame_rate,
            "x": st.x, "v": st.v, "cmd": self._cmd,
            # input: constant while packed
            "t_dmp": st.tau * self.dmp.duration_, "t_ramp": self.tau * self.goal_ramp_s,
            "grace": self._grace_until, "hold_flag": float(self._hold_xy is not None),
            "mode": float(_MODE[self.status.mode].value), "frame0": self._frame0,
            "span": self._shift - self._frame0, "eq": self._eq_offset, "goal": st.goal,
            "amp": st.amplitude, "hold": np.zeros(2) if self._hold_xy is None else self._hold_xy,
        }  # fmt: skip
        if self.status.mode == RECOVERY:
            for name, value in self.strategy.get_state().items():
                values[tick.SPIRAL + name] = math.nan if value is None else value
        return values

    def _pack(self) -> None:
        """Hand the online state to the fused tick (its vector S is the truth until _unpack)."""
        P, S = self._P, self._S
        for name, value in self._packed_values().items():
            S[P.slice("S", name)] = value
        if self._plan is not None:  # the packed DMP ticks turn with the phase, at no yaw rate
            self._plan.params[_PAR_YAW_RATE] = 0.0
            self._plan.params[_PAR_MOVING] = 1.0
        self._packed = True

    def _unpack(self) -> None:
        """Take the online state back from the fused tick's vector S (its "state" and "output"
        entries, and the strategy's while searching)."""
        from tadmp.core import tick

        P, S = self._P, self._S

        def get(name: str) -> FloatArray:
            return S[P.slice("S", name)].copy()

        def scalar(name: str) -> float:
            return float(S[P.slice("S", name)][0])

        st = self.dmp._state()
        self._t_prev, self._t_good, st.time = scalar("t_prev"), scalar("t_good"), scalar("time")
        self.detector._count = int(scalar("count"))
        self.detector._long = int(scalar("count_long"))
        self._ramp = scalar("ramp") > 0.0
        if self.classifier.temporal_filter:
            self.classifier._belief = get("belief")
        self._feature_goal[:] = get("goal_f")
        self._frame, self._frame_rate = get("frame"), get("rate")
        st.x, st.v, self._cmd = get("x"), get("v"), get("cmd")
        self._vel, self._post, self._stage = get("vel"), get("post"), int(scalar("k"))
        if self.status.mode == RECOVERY and self.strategy.compiled:
            state: dict[str, Any] = {
                name: scalar(tick.SPIRAL + name) for name in tick.SPIRAL_SCALARS
            }
            state.update((name, get(tick.SPIRAL + name)) for name in tick.SPIRAL_BLOCKS)
            if math.isnan(state["cond_since"]):
                state["cond_since"] = None
            self.strategy.set_state(state)
        self._packed = False

    def _hand_back(self, code: HandBack, obs: Observation) -> Command:
        """Finish a tick the fused kernel handed back (see tadmp.core.modes.HandBack), in Python."""
        P, S = self._P, self._S
        self._unpack()
        if code is HandBack.INPUT:  # nothing changed: the reference tick takes it from the start
            cmd = self._step(obs)
        else:
            self._bad_since = None
            self._torque = self._valid_torque(obs)
            self._obs_q = obs.orientation
            t, dt = float(obs.t), float(S[P.slice("S", "dt")][0])
            p, v, f = obs.position, obs.velocity, obs.force
            d, thr, failure, fmag = (float(S[P.slice("S", n)][0])
                                     for n in ("distance", "threshold", "failure", "fmag"))  # fmt: skip
            k = self._stage
            if code is HandBack.PHASE_END:  # the DMP stepped and its phase ran out
                self.status.stage = self._names[k]
                target = S[P.slice("S", "target")].copy()
                self._check_end(t, p, v)
                cmd = self._finish(t, dt, target, p, v, f, self._post, d, thr, failure > 0.0)
            else:  # FORCE_LIMIT, FAILURE, SEARCH_END: the rows after the perception
                cmd = self._act(t, dt, p, v, f, self._post, k, d, thr, failure > 0.0, fmag)
        if self._steady():
            self._pack()
        return cmd
