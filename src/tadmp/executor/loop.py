"""The online loop: one tick from observation to command, over parts that own their state.

``replay -> recovery -> replay (resumed) -> done``, or ``aborted`` with a reason. The executor never
emits a NaN or a setpoint step larger than ``max_speed * dt_nominal``; on bad input it holds
position (sensor faults) or retracts (force limit, failed recovery, goal not reached) and says why.

:class:`Executor` is a facade over its parts: :class:`~tadmp.executor.perception.Perception`
(features, posterior, distance, verdict), :class:`~tadmp.executor.motion.Motion` (moving frame,
DMP, setpoint, done test), :class:`~tadmp.executor.orientation.OrientationCommander`,
:class:`~tadmp.executor.recovery.Recovery` (the strategies), the
:class:`~tadmp.executor.supervisor.Supervisor` (every mode transition) and the
:class:`~tadmp.executor.logwriter.LogWriter`. While the execution follows its DMP or runs a
compiled search, each tick is one compiled call (:class:`~tadmp.executor.fused.FusedTick`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_float_array
from tadmp.config import EXECUTOR, ExecutorConfig, check, with_overrides
from tadmp.core.modes import ABORT_REASONS, HandBack, Mode
from tadmp.core.orientation_plan import OrientationPlan
from tadmp.core.recovery import RecoveryStrategy
from tadmp.core.sequence import StageSequencer, dwell_samples
from tadmp.data.log import ExecutionLog
from tadmp.errors import ConfigError, DataError
from tadmp.executor.contact import ContactWatch
from tadmp.executor.entry import EntryWatch
from tadmp.executor.fused import FusedTick
from tadmp.executor.logwriter import LogWriter
from tadmp.executor.motion import Motion
from tadmp.executor.orientation import STILL, OrientationCommander
from tadmp.executor.payload import PayloadWatch
from tadmp.executor.perception import Percept, Perception
from tadmp.executor.probe import SeatProbe
from tadmp.executor.progress import ProgressWatch
from tadmp.executor.recovery import Recovery
from tadmp.executor.slip import SlipWatch
from tadmp.executor.supervisor import Supervisor
from tadmp.model import TaskModel
from tadmp.types import Command, ExecutorStatus, Observation

__all__ = ["Executor"]

FloatArray = NDArray[np.float64]

REPLAY, RECOVERY, DONE, ABORTED = (m.label for m in Mode)


class Executor:
    """Run a :class:`TaskModel` online, one :meth:`step` per control tick.

    Parameters
    ----------
    model : TaskModel
    goal : ndarray, shape (3,), optional
        Goal of this execution (m); the model's when not given. No retraining is needed: the
        classifier's features are goal-relative.
    config : ExecutorConfig, optional
        The settings whole (default :data:`tadmp.config.EXECUTOR`); each keyword of
        :class:`~tadmp.config.ExecutorConfig` (``tau``, ``recovery``, ``sensor_timeout_s``,
        ``force_limit_n``, ``strategy``, ...) overrides its field. The config documents each.
    recovery_params : dict, optional
        Parameters of the model's recovery strategy that override the model's (for the spiral:
        ``k``, ``omega``, ``max_radius``, ``pattern``, ...; see :class:`SpiralSearch`).
    rotational_params : dict, optional
        Parameters of the rotational search (``max_yaw``, ``yaw_period_s``, ...), over the
        model's ``rotational_params``.
    tilt_params : dict, optional
        Parameters of the tilt search for a wedged part (``max_tilt``, ``tilt_rate``, ...; see
        :class:`~tadmp.core.recovery.TiltSearch`).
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
    extra_log_columns : tuple of (name, width)
        Columns the log carries after the executor's (an adapter's ground truth).
    fast : bool
        While the execution follows its DMP or runs a compiled recovery strategy, run each tick as
        one compiled call (:mod:`tadmp.core.tick`, when numba is installed; compiled here, in the
        constructor, never in the first tick). Every other tick, and every tick with ``False``,
        runs the numpy reference, which the compiled tick is tested equal to.

    The modes and their transitions are the table :data:`tadmp.core.modes.TRANSITIONS`; every
    mode change is the :class:`~tadmp.executor.supervisor.Supervisor`'s.
    """

    def __init__(
        self,
        model: TaskModel,
        goal: FloatArray | None = None,
        *,
        config: ExecutorConfig | None = None,
        workspace: FloatArray | None = None,
        recovery_params: dict[str, object] | None = None,
        rotational_params: dict[str, object] | None = None,
        tilt_params: dict[str, object] | None = None,
        goal_orientation: FloatArray | None = None,
        log: bool = True,
        log_pose: bool | None = None,
        extra_log_columns: tuple[tuple[str, int], ...] = (),
        fast: bool = True,
        **settings: Any,
    ) -> None:
        cfg = with_overrides(EXECUTOR if config is None else config, settings, "executor",
                             "goal, workspace, recovery_params, rotational_params, tilt_params, "
                             "goal_orientation, log, log_pose, extra_log_columns, fast")  # fmt: skip
        self.config = cfg
        """The settings of this execution (:class:`~tadmp.config.ExecutorConfig`)."""
        self.model = model
        self.dims = {"P": model.position_dim, "F": model.force_dim}  # the packed layout's too
        P = self.dims["P"]
        self.goal = model.goal.copy() if goal is None else as_float_array(goal, "goal", (P,))
        check(cfg)  # every declared bound (tau, the timeouts, the limits, the tolerances, ...)
        self.tau = float(cfg.tau)
        self.sensor_timeout_s = float(cfg.sensor_timeout_s)
        self.resume_timeout_s = float(cfg.resume_timeout_s)
        if self.resume_timeout_s < self.sensor_timeout_s:
            raise ConfigError(f"resume_timeout_s ({self.resume_timeout_s} s) must be at least "
                              f"sensor_timeout_s ({self.sensor_timeout_s} s)")  # fmt: skip
        self.force_limit_n = float(cfg.force_limit_n)
        max_speed = float(cfg.max_speed)
        ws = None if workspace is None else np.asarray(workspace, dtype=np.float64)
        if ws is not None and ws.shape != (2, P):
            raise ConfigError(f"workspace must be (2, {P}): lower and upper bound (m), got shape "
                              f"{ws.shape}")  # fmt: skip
        self.workspace = ws
        self.recovery = Recovery(model, cfg.strategy, self.force_limit_n, recovery_params,
                                 rotational_params, tilt_params)  # fmt: skip
        max_angular_speed = float(cfg.max_angular_speed)
        self.dt_nominal = float(model.info.get("sample_period_s", model.dmp.dt_))
        self.max_step = max_speed * self.dt_nominal
        goal_q = self._goal_orientation(model, goal_orientation, cfg.follow_orientation)
        first = float(model.stage_starts[1]) if len(model.stage_starts) > 1 else 0.0
        self.motion = Motion(
            model, self.goal, tau=self.tau,
            goal_ramp_s=0.8 * first if cfg.goal_ramp_s is None else float(cfg.goal_ramp_s),
            dt_nominal=self.dt_nominal, max_speed=max_speed,
            goal_tolerance_m=cfg.goal_tolerance_m, lateral_tolerance_m=cfg.lateral_tolerance_m,
            done_speed=cfg.done_speed, settle_s=float(cfg.settle_s),
            retract_speed=cfg.retract_speed, workspace=ws,
        )  # fmt: skip
        sequencer = StageSequencer(dwell_samples(cfg.stage_dwell_s, self.dt_nominal),
                                   dwell_samples(cfg.stage_back_dwell_s, self.dt_nominal))  # fmt: skip
        self.perception = Perception(model, goal_q, sequencer)
        from tadmp.core import kernels

        self.fast = bool(fast) and kernels.AVAILABLE and self.perception.compilable
        plan = None
        if model.orientation_dmp is not None and cfg.follow_orientation:
            plan = OrientationPlan(model.orientation_dmp, tau=self.tau, dt=self.dt_nominal,
                                   extra_time=float(cfg.settle_s) + 1.0)  # fmt: skip
        self.orientation = OrientationCommander(
            plan, goal_q, max_yaw_step=max_angular_speed * self.dt_nominal,
            dt_nominal=self.dt_nominal,
            kernel=kernels.orientation_command if self.fast else None,
        )  # fmt: skip
        pose = model.orientation_dmp is not None if log_pose is None else bool(log_pose)
        self.log = (ExecutionLog(model.stage_names, position_dim=P, force_dim=self.dims["F"],
                                 extra=extra_log_columns, pose=pose)
                    if log else None)  # fmt: skip
        self.writer = LogWriter(self.log)
        self.contact = ContactWatch(model, self.goal, self.tau,
                                    tolerance_m=cfg.contact_tolerance_m,
                                    wait_s=cfg.contact_wait_s, force_n=cfg.contact_force_n,
                                    jam_depth_m=cfg.jam_depth_m,
                                    alone_m=cfg.insertion_alone_m,
                                    wedge_ratio=cfg.wedge_ratio)  # fmt: skip
        self.progress = ProgressWatch(model, self.tau, slack_s=cfg.progress_slack_s,
                                      gap_m=cfg.progress_gap_m)  # fmt: skip
        self.payload = PayloadWatch(cfg.drop_force_n, cfg.drop_hold_s)
        self.probe = SeatProbe(cfg.probe_depth_m, cfg.probe_speed, self.dt_nominal,
                               self.motion.inward)  # fmt: skip
        self.slip = SlipWatch(self.contact.force_n if self.contact.enabled else None,
                              cfg.slip_depth_m)  # fmt: skip
        resume = model.resume_stage
        self.entry = EntryWatch(self.contact, model.stage_starts,
                                None if resume is None else model.stage_names.index(resume),
                                self.tau, cfg.entry_depth_m)  # fmt: skip
        self.supervisor = Supervisor(
            model, self.motion, self.orientation, self.recovery, self.writer, self.contact,
            self.progress, self.payload, self.slip, self.probe,
            recover=bool(cfg.recovery), force_limit_n=self.force_limit_n,
            max_recoveries=int(cfg.max_recoveries), retract_m=float(cfg.retract_m),
            grace_s=float(cfg.grace_s), stage_events=sequencer.back > 1, entry=self.entry,
        )  # fmt: skip
        self._names = model.stage_names
        # the stream's clock
        self._started = False
        self._t_prev = -math.inf
        self._t_good = -math.inf
        self._bad_since: float | None = None
        self._holding = False  # silent() found the streams stalled; the next sample resumes
        self._obs: Observation | None = None
        self._torque: FloatArray | None = None
        self._packed = False  # True while the fused tick's vector S holds the online state
        self._fused: FusedTick | None = None
        self._fused_tick: Callable[..., int] | None = None
        if self.fast:
            self._prepare_fused()

    @staticmethod
    def _goal_orientation(
        model: TaskModel, goal_orientation: FloatArray | None, follow: bool
    ) -> FloatArray | None:
        if goal_orientation is None:
            return None
        if model.orientation_dmp is None or not follow:
            raise ConfigError("goal_orientation needs a model with an orientation part "
                              "(trained on a recording with orientation) and "
                              "follow_orientation")  # fmt: skip
        q = as_float_array(goal_orientation, "goal_orientation", (4,))
        n = float(np.linalg.norm(q))
        if not 0.99 < n < 1.01:
            raise ConfigError(f"goal_orientation must be a unit quaternion x, y, z, w, got "
                              f"{q.tolist()} (norm {n:.3g})")  # fmt: skip
        return q

    # ------------------------------------------------------------------ what users read
    @property
    def status(self) -> ExecutorStatus:
        """Where the execution stands, in words and numbers."""
        return self.supervisor.status

    @property
    def mode(self) -> str:
        return self.supervisor.status.mode

    @property
    def strategy(self) -> RecoveryStrategy:
        """The recovery strategy that runs (or would run) the search."""
        return self.recovery.strategy

    @property
    def dmp(self) -> Any:
        """This execution's DMP (a copy of the model's)."""
        return self.motion.dmp

    @property
    def yaw_trace(self) -> list[tuple[float, float]]:
        """(t, commanded yaw (rad)) at the start and at every change of the commanded yaw."""
        return self.orientation.yaw_trace

    @property
    def holding(self) -> bool:
        """The streams are stalled (:meth:`silent`): holding position until they return."""
        return self._holding and not self.finished

    @property
    def finished(self) -> bool:
        """True in ``done`` and ``aborted``."""
        return self.supervisor.status.mode in (DONE, ABORTED)

    def halt(self, t: float, reason: str, message: str) -> None:
        """Stop the execution from outside the loop and hold position (``aborted`` with
        ``reason``), e.g. a stop request or a sensor stream that fell silent. Nothing happens once
        the execution has finished."""
        if reason not in ABORT_REASONS:
            raise ValueError(f"unknown abort reason {reason!r}; reasons: {list(ABORT_REASONS)}")
        if self._packed:
            self._unpack()
        if not self.finished:
            self.supervisor.go(float(t), reason, message)

    # ---------------------------------------------------------------------------- tick
    def step(self, obs: Observation) -> Command:
        """One control tick: observation in, command out (appended to the log)."""
        q = obs.orientation
        orient = self.orientation
        if self._packed and q is not None and orient.q0 is not None:
            if not math.isfinite(sum(q.tolist())):  # NaN or inf in any component
                self._unpack()  # a sensor fault: the reference tick holds, then aborts
        if self._packed:  # the steady tick (DMP or spiral), in one compiled call (tadmp.core.tick)
            fused = self._fused
            log = self.log
            t = float(obs.t)
            row = log.pending_row() if log is not None else self._row
            k = self._fused_tick(obs.position, obs.velocity, obs.force, t, row)  # type: ignore[misc]
            if k >= 0:
                st = self.supervisor.status
                st.stage = self._names[k]
                writer = self.writer
                if orient.q_cmd is None:
                    if log is not None:
                        if writer.pose:
                            writer.write_pose(row, None, obs.torque, None, None)
                        log.commit_row()
                    return Command(t, fused.cmd.copy(), fused.vel.copy(), st.mode, st.stage)  # type: ignore[union-attr]
                if orient.plan is not None and st.mode == REPLAY:  # its params: moving, no yaw rate
                    S = fused.S  # type: ignore[union-attr]
                    at = -1
                    if log is not None and writer.pose:  # the kernel logs the command
                        writer.write_measured(row, q, obs.torque)
                        at = writer.commanded_at
                    orient.fused_command(S.item(fused.time_at), S.item(fused.dt_at), row, at)  # type: ignore[union-attr]
                elif log is not None and writer.pose:
                    writer.write_pose(row, q, obs.torque, orient.q_cmd, orient.w_cmd)
                if log is not None:
                    log.commit_row()
                return Command(t, fused.cmd.copy(), fused.vel.copy(), st.mode, st.stage,  # type: ignore[union-attr]
                               orient.q_cmd, orient.w_cmd)  # fmt: skip
            return self._hand_back(HandBack(k), obs)
        cmd = self._step(obs)
        if self.fast and self._steady():
            self._pack()
        return cmd

    def _step(self, obs: Observation) -> Command:
        """The reference tick: input checks, then perception and the supervisor's rows."""
        t = float(obs.t)
        if not self._started:
            if not (np.isfinite(obs.position).all() and np.isfinite(t)):
                raise DataError(
                    "the first observation must have a finite time and position, got "
                    f"t={obs.t!r}, position={np.asarray(obs.position).tolist()}"
                )
            self._begin(obs)
        if not t > self._t_prev:  # stale or out-of-order: ignore, repeat the last command
            return self._held(t)
        dt = t - self._t_prev
        self._t_prev = t
        p, v, f = obs.position, obs.velocity, obs.force
        finite = bool(np.isfinite(p).all() and np.isfinite(v).all() and np.isfinite(f).all())
        if finite and self.orientation.active and obs.orientation is not None:
            finite = bool(np.isfinite(obs.orientation).all())
        if finite and self.perception.needs:  # what the features need, there and finite
            finite = self.perception.has_what_it_needs(obs)
        self._torque = self._valid_torque(obs)
        self._obs = obs
        sup = self.supervisor
        if not self.finished:
            gap = t - self._t_good
            if gap > self.sensor_timeout_s and finite:
                if not sup.stalled(t, gap, self.resume_timeout_s, "sensor data"):
                    dt = self._resume_stream(t, gap)
            elif not finite:
                if self._bad_since is None:
                    self._bad_since = t
                    sup.event(t, "hold", "sensor data is NaN or infinite: holding position")
                if gap > self.sensor_timeout_s:
                    sup.go(t, "sensor_fault", "sensor data stayed NaN or infinite for "
                           f"{1e3 * gap:.0f} ms: holding position")  # fmt: skip
                return self._held(t)
        if not finite:
            return self._held(t)
        self._t_good = t
        self._bad_since = None
        motion = self.motion
        deep = p.shape[0] == 3 and self.contact.deep(float(p[2]))
        percept = self.perception.perceive(obs, dt, motion.feature_goal, motion.frame_rate, deep)
        target = sup.act(t, dt, p, v, f, percept, self._torque)
        return self._finish(t, dt, target, obs, percept)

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
        if self.supervisor.stalled(t, float(gap_s), self.resume_timeout_s, what):
            return
        if not self._holding:
            self._holding = True
            self.supervisor.event(t, "hold", f"no {what} for {1e3 * gap_s:.0f} ms: holding "
                                  "position; the execution resumes if it returns within "
                                  f"{1e3 * self.resume_timeout_s:.0f} ms")  # fmt: skip

    def _resume_stream(self, t: float, gap: float) -> float:
        """A sample after a stall of ``gap`` s (over sensor_timeout_s, within resume_timeout_s):
        continue from where the execution held, as if the stall had lasted one nominal tick.
        Returns the tick's time step (the nominal one)."""
        self._holding = False
        self.supervisor.resumed(t, gap, gap - self.dt_nominal, self.resume_timeout_s)
        return self.dt_nominal

    def _finish(
        self, t: float, dt: float, target: FloatArray, obs: Observation, percept: Percept
    ) -> Command:
        """Bound the step to ``target`` (or retract), turn, log the row, return the command."""
        motion = self.motion
        motion.advance(target, dt, self.supervisor.status.mode == ABORTED)
        orient = self.orientation
        if orient.active:
            mode = self.supervisor.status.mode
            orient.turn(t, max(dt, self.dt_nominal), mode == RECOVERY,
                        mode == REPLAY and not motion.dmp.paused, motion.dmp.time)  # fmt: skip
        st = self.supervisor.status
        row = self.writer.row(t, obs.position, obs.velocity, obs.force, percept, st.mode,
                              motion.cmd, motion.vel)  # fmt: skip
        if row is not None and self.writer.pose:
            self.writer.write_pose(row, obs.orientation, self._torque, orient.q_cmd,
                                   orient.w_cmd)  # fmt: skip
        return self._command(t, motion.vel, orient.w_cmd)

    def _held(self, t: float) -> Command:
        """The command of a tick that moves nothing (stale, non-finite or held): no log row."""
        return self._command(t, np.zeros(self.dims["P"]), STILL)

    def _command(self, t: float, vel: FloatArray, w: FloatArray) -> Command:
        st = self.supervisor.status
        cmd = self.motion.cmd
        q = self.orientation.q_cmd
        if q is None:
            return Command(t, cmd.copy(), vel.copy(), st.mode, st.stage)
        return Command(t, cmd.copy(), vel.copy(), st.mode, st.stage, q, w)

    def _begin(self, obs: Observation) -> None:
        self.perception.check_first(obs)
        self._started = True
        t = float(obs.t)
        self.motion.begin(obs.position)
        if obs.orientation is not None:
            self.orientation.begin(t, obs.orientation)
        self.perception.reset()
        self.contact.reset()
        self.payload.reset()
        self.slip.reset()
        self.entry.reset()
        self.probe.reset()
        self.progress.reset()
        self._t_prev = self._t_good = t
        self.supervisor.begin(t, self.goal, self.workspace)

    # --------------------------------------------- the fused steady tick (tadmp.core.tick)
    # While _packed, the fused tick's vector S holds the online state (DMP, frame, filter,
    # detector runs, search, command); _pack and _unpack move it between S and the parts, which
    # are the truth otherwise. Each part gives and takes its own slots by name.
    def _prepare_fused(self) -> None:
        """Build the fused tick's constants from the parts and compile it (or load the cache)."""
        clf = self.perception.classifier
        constants = {
            **self.perception.compiled_constants(), **self.motion.compiled_constants(),
            **self.progress.compiled_constants(), **self.slip.compiled_constants(),
            **self.entry.compiled_constants(),
            "watch_n": min(self.contact.force_n, self.payload.hand_back_n),
            "force_limit": self.force_limit_n, "sensor_timeout": self.sensor_timeout_s,
            "log": float(self.log is not None), "recovery_code": float(Mode.RECOVERY.value),
            **FusedTick.strategy_constants(self.recovery.strategy),
        }  # fmt: skip
        dims = {"K": clf.n_stages_, "Q": clf.n_classes_, "N": self.motion.dmp.centers_.shape[0],
                "n": clf.n_features_in_, **self.dims}  # fmt: skip
        plain = ExecutionLog(self.model.stage_names, position_dim=self.dims["P"],
                             force_dim=self.dims["F"])  # fmt: skip
        self._row = plain.next_row().copy()  # the row when not logging
        # the executor's columns come first in every log (pose and extra columns after them)
        self._fused = FusedTick(dims, constants, plain.columns, plain.width)
        self._fused_tick = self._fused.tick

    def _steady(self) -> bool:
        """The fused tick can take over: following the DMP (not paused, phase not over) or
        running a compiled recovery strategy."""
        if not self._started:
            return False
        mode = self.supervisor.status.mode
        if mode == REPLAY:
            return self.motion.following
        strategy = self.recovery.strategy
        return mode == RECOVERY and strategy.compiled and strategy.active

    def _packed_values(self) -> dict[str, Any]:
        """Every "state" and "input" entry of S, by name, from the parts that own them."""
        return {"t_prev": self._t_prev, "t_good": self._t_good,
                **self.perception.packed_state(), **self.motion.packed_state(),
                **self.supervisor.packed_state(), **self.contact.packed_state(),
                **self.progress.packed_state(), **self.slip.packed_state(),
                **self.entry.packed_state()}  # fmt: skip

    def _pack(self) -> None:
        """Hand the online state to the fused tick (its vector S is the truth until _unpack)."""
        searching = self.supervisor.status.mode == RECOVERY
        self._fused.pack(self._packed_values(),  # type: ignore[union-attr]
                         self.recovery.strategy if searching else None)  # fmt: skip
        self.orientation.pack()
        self._packed = True

    def _unpack(self) -> None:
        """Take the online state back from the fused tick into the parts that own it."""
        fused = self._fused
        if fused is None:  # packed only with a fused tick: a defect of the executor, not input
            raise RuntimeError("the executor holds no fused tick to take the state back from")
        state = fused.state()
        self._t_prev, self._t_good = state["t_prev"], state["t_good"]
        self.perception.unpack_state(state)
        self.motion.unpack_state(state)
        self.progress.unpack_state(state)
        self.slip.unpack_state(state)
        self.entry.unpack_state(state)
        strategy = self.recovery.strategy
        if self.supervisor.status.mode == RECOVERY and strategy.compiled:
            strategy.set_state(fused.strategy_state())
        self._packed = False
        self._last = Percept(state["post"], int(state["k"]), state["distance"],
                             state["threshold"], state["failure"] > 0.0, state["fmag"])  # fmt: skip

    def _hand_back(self, code: HandBack, obs: Observation) -> Command:
        """Finish a tick the fused kernel handed back (see tadmp.core.modes.HandBack), in Python."""
        self._unpack()
        if code is HandBack.INPUT:  # nothing changed: the reference tick takes it from the start
            cmd = self._step(obs)
        else:
            self._bad_since = None
            self._torque = self._valid_torque(obs)
            self._obs = obs
            t, dt = float(obs.t), self._fused.scalar("dt")  # type: ignore[union-attr]
            percept = self._last
            sup = self.supervisor
            if code is HandBack.PHASE_END:  # the DMP stepped and its phase ran out
                sup.status.stage = self._names[percept.stage]
                target = self._fused.get("target")  # type: ignore[union-attr]
                sup.check_end(t, obs.position, obs.velocity, obs.force, self._torque)
            else:  # FORCE_LIMIT, CONTACT, SLIPPED, ENTERED, FAILURE, SEARCH_END: rows after perception
                target = sup.act(t, dt, obs.position, obs.velocity, obs.force, percept,
                                 self._torque)  # fmt: skip
            cmd = self._finish(t, dt, target, obs, percept)
        if self._steady():
            self._pack()
        return cmd
