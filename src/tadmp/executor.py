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
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_vector3, check_positive
from tadmp.core.spiral import SpiralSearch
from tadmp.data.log import MODES, ExecutionLog
from tadmp.errors import DataError, RecoveryFailed
from tadmp.model import TaskModel

__all__ = ["ABORT_REASONS", "Command", "Executor", "ExecutorStatus", "Observation"]

FloatArray = NDArray[np.float64]

DMP, RECOVERY, DONE, ABORTED = MODES
_MODE_CODE = {m: float(i) for i, m in enumerate(MODES)}

ABORT_REASONS = (
    "radius_exhausted",
    "force_limit",
    "timeout",
    "sensor_fault",
    "sensor_timeout",
    "goal_not_reached",
    "repeated_failure",
    "workspace",
    "stopped",
)
_RETRACT = {"radius_exhausted", "force_limit", "timeout", "goal_not_reached", "repeated_failure"}


def _no_fused_tick(*args: object) -> int:
    raise RuntimeError("the fused tick is not available (numba is not installed)")


class Observation(NamedTuple):
    """What the robot measured at time ``t`` (s): position (m), velocity (m/s), force (N), each (3,).

    Force is the wrench force the environment applies to the tool, world frame, tared.
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    force: FloatArray


class Command(NamedTuple):
    """Setpoint for the Cartesian controller: ``position`` (3,) (m), ``velocity`` (3,) (m/s)."""

    t: float
    position: FloatArray
    velocity: FloatArray
    mode: str
    stage: str


@dataclass
class ExecutorStatus:
    """Where the execution stands, in words and numbers."""

    mode: str = DMP
    stage: str = ""
    abort_reason: str | None = None
    message: str = "waiting for the first observation"
    failure_detected: bool = False
    detection_time_s: float | None = None
    recovery_attempts: int = 0
    recovery_succeeded: bool = False
    recovery_duration_s: float = 0.0
    recovery_radius_m: float = 0.0
    recovery_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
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
        Run the spiral search on a detected failure (else the DMP goes on and the failure is only
        reported).
    sensor_timeout_s : float
        Longest tolerated gap between valid observations (s); longer gives ``sensor_timeout``, and
        non-finite data for longer gives ``sensor_fault``. Both hold position.
    force_limit_n : float
        ``|F|`` over this aborts with ``force_limit`` and retracts.
    max_speed : float
        Bound on the setpoint speed (m/s); the step per tick is at most ``max_speed * dt_nominal``.
    goal_tolerance_m, lateral_tolerance_m : float
        Once the DMP's phase has finished, the execution is done when the depth is within
        ``goal_tolerance_m`` of the goal and the lateral position within ``lateral_tolerance_m``
        (the part's clearance lets the peg sit off the hole axis), and the tool has come to rest
        (under 5 mm/s).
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
    workspace : ndarray, shape (2, 3), optional
        Lower and upper bound of the allowed setpoints (m); a goal outside aborts with ``workspace``.
    log : bool
        Keep an :class:`ExecutionLog` (``executor.log``).
    fast : bool
        Use the compiled kernels of :mod:`tadmp.core.kernels` when numba is installed (compiled
        here, in the constructor, never in the first tick); ``False`` runs the numpy reference.
    """

    def __init__(
        self,
        model: TaskModel,
        goal: FloatArray | None = None,
        *,
        tau: float = 1.0,
        recovery: bool = True,
        sensor_timeout_s: float = 0.02,
        force_limit_n: float = 60.0,
        max_speed: float = 0.1,
        goal_tolerance_m: float = 1e-3,
        lateral_tolerance_m: float = 3e-3,
        settle_s: float = 5.0,
        retract_m: float = 0.02,
        retract_speed: float = 0.01,
        max_recoveries: int = 3,
        grace_s: float = 0.5,
        goal_ramp_s: float | None = None,
        workspace: FloatArray | None = None,
        spiral: dict[str, object] | None = None,
        log: bool = True,
        extra_log_columns: tuple[tuple[str, int], ...] = (),
        fast: bool = True,
    ) -> None:
        self.model = model
        # private copies: the online state of one execution never leaks into another
        self.dmp = copy.copy(model.dmp)
        self.classifier = copy.copy(model.classifier)
        self.detector = copy.copy(model.detector)
        self.goal = model.goal.copy() if goal is None else as_vector3(goal, "goal")
        self.tau = check_positive(tau, "tau")
        self.recovery = bool(recovery)
        self.sensor_timeout_s = check_positive(sensor_timeout_s, "sensor_timeout_s")
        self.force_limit_n = check_positive(force_limit_n, "force_limit_n")
        self.max_speed = check_positive(max_speed, "max_speed")
        self.goal_tolerance_m = check_positive(goal_tolerance_m, "goal_tolerance_m")
        self.lateral_tolerance_m = check_positive(lateral_tolerance_m, "lateral_tolerance_m")
        self.done_speed = 5e-3  # m/s: the tool must have come to rest
        self.settle_s = float(settle_s)
        self.retract_m = float(retract_m)
        self.retract_speed = check_positive(retract_speed, "retract_speed")
        self.max_recoveries = int(max_recoveries)
        self.grace_s = float(grace_s)
        self._grace_until = -math.inf
        self.workspace = None if workspace is None else np.asarray(workspace, dtype=np.float64)
        params = {**model.spiral, **(spiral or {})}
        params.setdefault("force_limit_n", self.force_limit_n)
        self.spiral = SpiralSearch(**params)
        self.dt_nominal = float(model.info.get("sample_period_s", model.dmp.dt_))
        self.max_step = self.max_speed * self.dt_nominal
        self.status = ExecutorStatus(stage=model.stage_names[0])
        self.log = ExecutionLog(model.stage_names, extra=extra_log_columns) if log else None
        # Frames: world = DMP frame + self._frame. With a ramp the DMP keeps the demonstrated goal
        # and the frame moves by the goal shift; without, the DMP's goal moves at once.
        first = float(model.stage_starts[1]) if len(model.stage_starts) > 1 else 0.0
        self.goal_ramp_s = 0.8 * first if goal_ramp_s is None else float(goal_ramp_s)
        self._shift = self.goal - model.goal
        self._moving_frame = self.goal_ramp_s > 0
        self._ramp = self._moving_frame
        self._frame0 = np.zeros(3)  # the start's offset from the demonstrated start (at _begin)
        self._frame = np.zeros(3)
        self._frame_rate = np.zeros(3)
        self._dmp_goal = model.dmp.goal_ + (0.0 if self._moving_frame else self._shift)
        # the DMP's goal is the equilibrium's; the features use the measured one
        self._eq_offset = model.dmp.goal_ - model.goal
        self._feature_goal = self.goal.copy()
        self._started = False
        self._cmd = np.zeros(3)
        self._t_prev = -math.inf
        self._t_good = -math.inf
        self._bad_since: float | None = None
        self._retract_target: FloatArray | None = None
        self._done_time: float | None = None
        self._stage = 0
        self._failure_stage = 0
        self._failure_count = 0
        self._hold_xy: FloatArray | None = None
        self._names = model.stage_names
        self._packed = False  # True while the fused tick's vector S holds the online state
        self._fused: Callable[..., int] = _no_fused_tick  # set with the kernels (fast)
        self.fast = bool(fast) and self.dmp.use_kernels(bool(fast))
        if self.fast:
            self._prepare_kernels()

    def _prepare_kernels(self) -> None:
        """Fold the fitted arrays into the kernels' layout and compile them now."""
        from tadmp.core import kernels

        kernels.warm_up()
        self._k = kernels
        clf, det = self.classifier, self.detector
        inv = 1.0 / clf.scaler_scale_
        w = clf._w_all * inv[:, None]  # standardisation folded into the whiteners: (9, K 9)
        b = clf._b_all + (clf.scaler_mean_ * inv) @ clf._w_all
        belief = np.full(clf.n_stages_, -np.inf)
        belief[0] = 0.0
        c = np.ascontiguousarray  # the layout the kernels were compiled for (no compile at tick 1)
        self._kc = (c(w), c(b), c(clf._const), c(clf.log_priors_), bool(clf.temporal_filter),
                    belief, c(clf.dwell_s_ * clf.dwell_scale, dtype=np.float64))  # fmt: skip
        self._kd = (c(det.means_), c(det.precisions_), c(det.thresholds_),
                    bool(det.transition_tolerant), int(det.persistence),
                    np.zeros(1, dtype=np.int64), float(det.min_failure_force_n_))  # fmt: skip
        self._belief0 = belief.copy()
        self._post = np.zeros(clf.n_stages_)
        self._out = np.zeros(4)
        self._vel = np.zeros(3)
        self._row = ExecutionLog(self.model.stage_names).next_row().copy()  # when not logging
        self._prepare_fused(w, b)

    # ------------------------------------------- the fused steady tick (tadmp.core.tick)
    # While _packed, the vector _S holds the online state (DMP, frame, filter, detector count,
    # spiral, command); _pack and _unpack move it between _S and the Python objects, which are
    # the truth otherwise. Every tick the kernel hands back is finished by the Python code.
    def _prepare_fused(self, w: FloatArray, b: FloatArray) -> None:
        """Pack the constants of the fused steady tick (:mod:`tadmp.core.tick`) and compile it."""
        from tadmp.core import tick

        tick.warm_up()
        clf, det, dmp = self.classifier, self.detector, self.dmp
        L = tick.TickLayout(clf.n_stages_, dmp.centers_.shape[0], w.shape[0])
        C = np.zeros(L.c_size)
        C[tick.CF_FILTER] = float(clf.temporal_filter)
        C[tick.CF_TOLERANT] = float(det.transition_tolerant)
        C[tick.CF_PERSIST] = float(det.persistence)
        C[tick.CF_MIN_FORCE] = float(det.min_failure_force_n_)
        C[tick.CF_FORCE_LIMIT] = self.force_limit_n
        C[tick.CF_TIMEOUT] = self.sensor_timeout_s
        C[tick.CF_MAX_STEP] = self.max_step
        C[tick.CF_DT_NOM] = self.dt_nominal
        C[tick.CF_ALPHA] = dmp.alpha
        C[tick.CF_BETA] = dmp.beta_
        C[tick.CF_ALPHA_S] = dmp.alpha_s
        C[tick.CF_LOG] = float(self.log is not None)
        C[tick.CF_HAS_WS] = float(self.workspace is not None)
        for name, slot in tick.SPIRAL_PARAMS.items():
            value = getattr(self.spiral, name)
            C[slot] = float(value == "constant_speed") if name == "pattern" else value
        C[tick.CF_RECOVERY_CODE] = _MODE_CODE[RECOVERY]
        kc, kd = self._kc, self._kd
        for name, value in (("w", w), ("b", b), ("const", kc[2]), ("prior", kc[3]),
                            ("dwell", kc[6]), ("means", kd[0]), ("prec", kd[1]), ("thr", kd[2]),
                            ("centers", dmp.centers_), ("widths", dmp.widths_),
                            ("weights", dmp.weights_)):  # fmt: skip
            C[L.c(name)] = np.ravel(value)
        if self.workspace is not None:
            C[L.c("ws")] = np.ravel(self.workspace)
        self._tick_mod, self._L, self._C, self._at = tick, L, C, L.offsets
        self._S = np.zeros(L.s_size)
        self._S_cmd = self._S[L.s("cmd")]
        self._S_vel = self._S[L.s("vel")]
        self._fused = tick.steady_tick

    def _steady(self) -> bool:
        """The fused tick can take over: following the DMP (not paused, phase not over) or
        searching."""
        if not self._started:
            return False
        mode = self.status.mode
        if mode == DMP:
            return not self.dmp.paused and not self.dmp.finished
        return mode == RECOVERY and self.spiral.active

    def _pack(self) -> None:
        """Hand the online state to the fused tick (its vector S is the truth until _unpack)."""
        tk, L, S = self._tick_mod, self._L, self._S
        st = self.dmp._state()
        S[tk.SF_T_PREV] = self._t_prev
        S[tk.SF_T_GOOD] = self._t_good
        S[tk.SF_TIME] = st.time
        S[tk.SF_T_DMP] = st.tau * self.dmp.duration_
        S[tk.SF_T_RAMP] = self.tau * self.goal_ramp_s
        S[tk.SF_GRACE] = self._grace_until
        S[tk.SF_COUNT] = float(self._kd[5][0])
        S[tk.SF_RAMP] = float(self._ramp)
        S[tk.SF_HOLD] = float(self._hold_xy is not None)
        S[tk.SF_MODE] = _MODE_CODE[self.status.mode]
        if self.status.mode == RECOVERY:
            for name, value in self.spiral.get_state().items():
                if name in tk.SPIRAL_SCALARS:
                    S[tk.SPIRAL_SCALARS[name]] = math.nan if value is None else value
                else:  # center, last_force
                    S[L.s(name)] = value
        for name, value in (("belief", self._kc[5]), ("post", self._post),
                            ("goal_f", self._feature_goal), ("frame", self._frame),
                            ("rate", self._frame_rate), ("frame0", self._frame0),
                            ("span", self._shift - self._frame0), ("eq", self._eq_offset),
                            ("x", st.x), ("v", st.v), ("goal", st.goal), ("amp", st.amplitude),
                            ("cmd", self._cmd), ("vel", self._vel)):  # fmt: skip
            S[L.s(name)] = value
        if self._hold_xy is not None:
            S[L.s("hold")] = self._hold_xy
        self._packed = True

    def _unpack(self) -> None:
        """Take the online state back from the fused tick's vector S."""
        tk, L, S = self._tick_mod, self._L, self._S
        st = self.dmp._state()
        self._t_prev = float(S[tk.SF_T_PREV])
        self._t_good = float(S[tk.SF_T_GOOD])
        st.time = float(S[tk.SF_TIME])
        self._kd[5][0] = int(S[tk.SF_COUNT])
        self._ramp = bool(S[tk.SF_RAMP] > 0.0)
        self._stage = int(S[tk.SF_K])
        self._kc[5][:] = S[L.s("belief")]
        self._post[:] = S[L.s("post")]
        self._out[:] = S[tk.SF_D : tk.SF_D + 4]
        self._feature_goal[:] = S[L.s("goal_f")]
        self._frame = S[L.s("frame")].copy()
        self._frame_rate = S[L.s("rate")].copy()
        st.x = S[L.s("x")].copy()
        st.v = S[L.s("v")].copy()
        self._cmd = S[L.s("cmd")].copy()
        self._vel = S[L.s("vel")].copy()
        if S[tk.SF_MODE] == _MODE_CODE[RECOVERY]:
            state: dict[str, object] = {
                name: float(S[slot]) for name, slot in tk.SPIRAL_SCALARS.items()
            }
            if math.isnan(float(S[tk.SP_COND])):
                state["cond_since"] = None
            state["center"] = S[L.s("center")]
            state["last_force"] = S[L.s("last_force")]
            self.spiral.set_state(state)
        self._packed = False

    def _hand_back(self, code: int, obs: Observation) -> Command:
        """Finish a tick the fused kernel handed back (see tadmp.core.tick), in Python."""
        tk, S = self._tick_mod, self._S
        self._unpack()
        if code == tk.UNUSUAL:  # nothing changed: the Python tick takes it from the start
            cmd = self._step(obs)
        else:
            self._bad_since = None
            t, dt = float(obs.t), float(S[tk.SF_DT])
            p, v, f = obs.position, obs.velocity, obs.force
            d, thr, failure, fmag = (float(x) for x in S[tk.SF_D : tk.SF_D + 4])
            k = self._stage
            if code == tk.ACT:  # force limit or a failure to act on
                cmd = self._act(t, dt, p, v, f, self._post, k, d, thr, failure > 0.0, fmag)
            else:  # END: the DMP stepped and its phase ran out
                self.status.stage = self._names[k]
                target = S[self._L.s("target")].copy()
                self._check_end(t, p, v)
                cmd = self._finish(t, dt, target, p, v, f, self._post, d, thr, failure > 0.0)
        if self._steady():
            self._pack()
        return cmd

    # ------------------------------------------------------------ helpers
    @property
    def mode(self) -> str:
        return self.status.mode

    @property
    def finished(self) -> bool:
        """True in ``done`` and ``aborted``."""
        return self.status.mode in (DONE, ABORTED)

    def _begin(self, obs: Observation) -> None:
        self._started = True
        self._cmd = np.array(obs.position, dtype=np.float64)
        if self._moving_frame:  # the DMP replays the demonstration; its frame carries the shift
            self._frame0 = self._cmd - self.model.dmp.start_
            self._frame = self._frame0.copy()
            if float(np.max(np.abs(self._shift - self._frame0))) < 1e-6:  # a pure translation
                self._ramp = False
        self.dmp.reset(start=self._cmd - self._frame, goal=self._dmp_goal, tau=self.tau)
        self._sync_feature_goal()
        self.classifier.reset()
        self.detector.reset()
        if self.fast:
            self._kc[5][:] = self._belief0
            self._kd[5][0] = 0
        self._t_prev = self._t_good = float(obs.t)
        self._t0 = float(obs.t)
        self.status.message = "executing the demonstrated motion"
        if self.workspace is not None:
            lo, hi = self.workspace
            if np.any(self.goal < lo) or np.any(self.goal > hi):
                self._abort(float(obs.t), "workspace", f"the goal {np.round(self.goal, 4).tolist()} m "
                            f"is outside the workspace {self.workspace.tolist()}")  # fmt: skip

    def _abort(self, t: float, reason: str, message: str) -> None:
        self.status.mode = ABORTED
        self.status.abort_reason = reason
        self.status.message = message
        if reason in _RETRACT:
            self._retract_target = self._cmd + np.array([0.0, 0.0, self.retract_m])
        if self.log is not None:
            self.log.event(t, "aborted", message)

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

    def halt(self, t: float, reason: str, message: str) -> None:
        """Stop the execution from outside the loop and hold position (``aborted`` with
        ``reason``), e.g. a stop request or a sensor stream that fell silent. Nothing happens once
        the execution has finished."""
        if reason not in ABORT_REASONS:
            raise ValueError(f"unknown abort reason {reason!r}; reasons: {list(ABORT_REASONS)}")
        if self._packed:
            self._unpack()
        if not self.finished:
            self._abort(float(t), reason, message)

    # ---------------------------------------------------------------- tick
    def step(self, obs: Observation) -> Command:
        """One control tick: observation in, command out (appended to the log)."""
        if self._packed:  # the steady tick (DMP or spiral), in one compiled call (tadmp.core.tick)
            log = self.log
            t = float(obs.t)
            row = log.pending_row() if log is not None else self._row
            k = self._fused(
                self._C, self._at, self._S, obs.position, obs.velocity, obs.force, t, row
            )
            if k >= 0:
                if log is not None:
                    log.commit_row()
                st = self.status
                st.stage = self._names[k]
                return Command(t, self._S_cmd.copy(), self._S_vel.copy(), st.mode, st.stage)
            return self._hand_back(k, obs)
        cmd = self._step(obs)
        if self.fast and self._steady():
            self._pack()
        return cmd

    def _step(self, obs: Observation) -> Command:
        t = float(obs.t)
        if not self._started:
            if not (np.isfinite(obs.position).all() and np.isfinite(t)):
                raise DataError(
                    "the first observation must have a finite time and position, got "
                    f"t={obs.t!r}, position={np.asarray(obs.position).tolist()}"
                )
            self._begin(obs)
        if not t > self._t_prev:  # stale or out-of-order: ignore, repeat the last command
            return self._command(t, np.zeros(3), log_obs=None)
        dt = t - self._t_prev
        self._t_prev = t
        p, v, f = obs.position, obs.velocity, obs.force
        if self.fast:
            finite = bool(self._k.all_finite(p, v, f))
        else:
            finite = bool(np.isfinite(p).all() and np.isfinite(v).all() and np.isfinite(f).all())
        if not self.finished:
            if t - self._t_good > self.sensor_timeout_s and finite:
                self._abort(t, "sensor_timeout", f"no sensor data for {1e3 * (t - self._t_good):.0f} ms "
                            f"(limit {1e3 * self.sensor_timeout_s:.0f} ms): holding position")  # fmt: skip
            elif not finite:
                if self._bad_since is None:
                    self._bad_since = t
                    self._event(t, "hold", "sensor data is NaN or infinite: holding position")
                if t - self._t_good > self.sensor_timeout_s:
                    self._abort(t, "sensor_fault", "sensor data stayed NaN or infinite for "
                                f"{1e3 * (t - self._t_good):.0f} ms: holding position")  # fmt: skip
                return self._command(t, np.zeros(3), log_obs=None)
        if not finite:
            return self._command(t, np.zeros(3), log_obs=None)
        self._t_good = t
        self._bad_since = None
        return self._tick(t, dt, p, v, f)

    def _perceive(
        self, dt: float, p: FloatArray, v: FloatArray, f: FloatArray
    ) -> tuple[FloatArray, int, float, float, bool, float]:
        """Posterior, stage, distance, threshold, failure, |F|: compiled or numpy reference."""
        if self.fast:
            kc, kd = self._kc, self._kd
            if self._ramp:
                v = v - self._frame_rate
            k = self._k.perceive(p, v, f, self._feature_goal, kc[0], kc[1], kc[2], kc[3], kc[4], kc[5],
                                  kc[6], dt, kd[0], kd[1], kd[2], kd[3], kd[4], kd[5], kd[6],
                                  self._post, self._out)  # fmt: skip
            out = self._out
            return (
                self._post,
                int(k),
                float(out[0]),
                float(out[1]),
                bool(out[2] > 0.0),
                float(out[3]),
            )
        u = np.concatenate((p - self._feature_goal, f, v - self._frame_rate))
        post = self.classifier.update(u, dt)
        k = int(np.argmax(post))
        d, thr, failure = self.detector.update(f, k)
        return post, k, d, thr, failure, math.sqrt(float(f @ f))

    def _tick(self, t: float, dt: float, p: FloatArray, v: FloatArray, f: FloatArray) -> Command:
        return self._act(t, dt, p, v, f, *self._perceive(dt, p, v, f))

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
        """The tick after perception: mode logic, target, then :meth:`_finish`."""
        self._stage = k
        self.status.stage = self._names[k]
        mode = self.status.mode
        if mode in (DMP, RECOVERY) and fmag > self.force_limit_n:
            self._abort(t, "force_limit", f"force {fmag:.1f} N exceeded the limit of "
                        f"{self.force_limit_n:.0f} N: retracting")  # fmt: skip
            mode = ABORTED
        if mode == DMP:
            if failure and t >= self._grace_until:
                mode = self._on_failure(t, p, k, d, thr)
            if mode == DMP:
                target = self._dmp_tick(t, dt, p, v)
            elif mode == RECOVERY:
                target = self._recovery_tick(t, p, f)
            else:
                target = self._cmd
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
        if self.fast and self.workspace is None:  # limit, log and command in one compiled call
            row = self.log.next_row() if self.log is not None else self._row
            self._k.finish_tick(target, self._cmd, step, dt_v, self._vel, row, t, p, v, f,
                                self._stage, post, d, thr, 1.0 if failure else 0.0,
                                _MODE_CODE[self.status.mode])  # fmt: skip
            st = self.status
            return Command(t, self._cmd.copy(), self._vel.copy(), st.mode, st.stage)
        else:
            new = self._limit(target, step)
            vel = (new - self._cmd) / dt_v
            self._cmd = new
        return self._command(t, vel, log_obs=(p, v, f, post, d, thr, failure))

    def _on_failure(self, t: float, p: FloatArray, k: int, d: float, thr: float) -> str:
        st = self.status
        stage = self.model.stage_names[k]
        into = t - self._t0
        if not st.failure_detected:
            st.failure_detected = True
            st.detection_time_s = t - self._t0
        what = (f"contact failure detected {into:.1f} s into the execution during {stage} "
                f"(force distance {d:.1f} > threshold {thr:.1f})")  # fmt: skip
        if not self.recovery:
            if self._failure_count == 0:
                self._event(t, "failure", what + "; recovery is off, continuing the DMP")
            self._failure_count += 1
            return DMP
        if st.recovery_attempts >= self.max_recoveries:
            self._abort(
                t,
                "repeated_failure",
                what + f" after {st.recovery_attempts} recoveries: retracting",
            )
            return ABORTED
        st.recovery_attempts += 1
        st.mode = RECOVERY
        self.dmp.pause()
        self._failure_stage = k
        self.spiral.start(t, p, float(self._cmd[2]))
        self._event(t, "failure", what + "; pausing the DMP and starting a spiral search")
        return RECOVERY

    def _dmp_tick(self, t: float, dt: float, p: FloatArray, v: FloatArray) -> FloatArray:
        if self._ramp:
            self._move_frame()
        x = self.dmp.advance(dt) + self._frame
        if self._hold_xy is not None:
            x = np.array([self._hold_xy[0], self._hold_xy[1], x[2]])
        if self.dmp.finished:
            self._check_end(t, p, v)
        return x

    def _check_end(self, t: float, p: FloatArray, v: FloatArray) -> None:
        """Once the phase has run out: done at the goal and at rest, or ``goal_not_reached``."""
        dmp = self.dmp
        miss = p - self._feature_goal
        err = float(np.linalg.norm(miss))
        speed = math.sqrt(float(v @ v))
        if (
            abs(miss[2]) < self.goal_tolerance_m
            and math.hypot(miss[0], miss[1]) < self.lateral_tolerance_m
            and speed < self.done_speed
        ):
            self.status.mode = DONE
            self._event(t, "done", f"insertion complete {t - self._t0:.1f} s after the start "
                        f"({1e3 * err:.1f} mm from the goal)")  # fmt: skip
        elif dmp.time > self.tau * dmp.duration_ + self.settle_s:
            self._abort(t, "goal_not_reached", f"the goal was not reached: {1e3 * err:.1f} mm "
                        f"away {self.settle_s:.0f} s after the motion ended: retracting")  # fmt: skip

    def _recovery_tick(self, t: float, p: FloatArray, f: FloatArray) -> FloatArray:
        res = self.spiral.step(t, p, f)
        if not res.done:
            return res.position
        st = self.status
        st.recovery_duration_s += self.spiral.elapsed
        st.recovery_radius_m = (
            float(np.hypot(*self.spiral.offset)) if res.reason == "aligned" else self.spiral.radius
        )
        if res.reason == "aligned":
            offset = self.spiral.offset
            st.recovery_succeeded = True
            st.recovery_offset_m = [float(offset[0]), float(offset[1])]
            st.mode = DMP
            self._grace_until = t + self.grace_s
            self._resume_after_search(p, offset)
            self._event(t, "recovered", f"spiral search found the hole at r = "
                        f"{1e3 * st.recovery_radius_m:.1f} mm after {self.spiral.elapsed:.1f} s; "
                        "resuming the demonstrated insertion")  # fmt: skip
            return p.copy()
        st.recovery_succeeded = False
        st.error = RecoveryFailed(
            res.reason or "timeout",
            radius_m=self.spiral.radius,
            duration_s=self.spiral.elapsed,
            force_n=np.round(self.spiral.last_force, 2).tolist(),
        )
        self._abort(t, res.reason or "timeout", f"spiral search ended ({res.reason}) after "
                    f"{self.spiral.elapsed:.1f} s at r = {1e3 * self.spiral.radius:.1f} mm without "
                    "finding the hole: retracting")  # fmt: skip
        return self._cmd

    def _move_frame(self) -> None:
        """Minimum-jerk motion of the DMP frame towards the goal shift, in the DMP's time."""
        T = self.tau * self.goal_ramp_s
        span = self._shift - self._frame0
        if self.fast:
            done = self._k.move_frame(self._frame0, span, self.dmp.time, T, self.dmp.goal,
                                      self._eq_offset, self._frame, self._frame_rate,
                                      self._feature_goal)  # fmt: skip
        else:
            u = min(self.dmp.time / T, 1.0)
            self._frame = self._frame0 + (u**3 * (10 - 15 * u + 6 * u * u)) * span
            self._frame_rate = (30 * u * u * (1 - u) ** 2 / T) * span * (u < 1.0)
            self._sync_feature_goal()
            done = u >= 1.0
        if done:
            self._ramp = False

    def _sync_feature_goal(self) -> None:
        """Goal of the features, world frame: the DMP's goal, moved by the frame, as measured."""
        self._feature_goal[:] = self.dmp.goal + self._frame - self._eq_offset

    def _resume_after_search(self, p: FloatArray, offset: FloatArray) -> None:
        """Resume the DMP at the insertion (or the next stage), right above where the peg is."""
        model = self.model
        names = model.stage_names
        k = (
            names.index(model.resume_stage)
            if model.resume_stage is not None
            else min(self._failure_stage + 1, len(names) - 1)
        )
        p_dmp = p - self._frame
        if self._failure_stage > k:
            # the failure came after that stage: continue where it paused, shifted by the offset
            self.dmp.resume(p_dmp, goal_shift=np.array([offset[0], offset[1], 0.0]))
            self._sync_feature_goal()
            return
        # replay the demonstrated stage from its start (even if the jam came during it), from
        # where the peg now is; the lateral setpoint holds where the search found the hole (the
        # peg is inside it: the demonstration's lateral motion there would push it on a wall)
        t_resume = float(model.stage_starts[k])
        shift = np.array([p_dmp[0] - self.dmp.goal[0], p_dmp[1] - self.dmp.goal[1], 0.0])
        self.dmp.resume(p_dmp, goal_shift=shift, time=t_resume)
        self._sync_feature_goal()
        self._hold_xy = np.array(p[:2], dtype=np.float64)

    def _command(self, t: float, vel: FloatArray, log_obs: tuple | None) -> Command:
        cmd = Command(t, self._cmd.copy(), vel, self.status.mode, self.status.stage)
        if self.log is not None and log_obs is not None:
            p, v, f, post, d, thr, failure = log_obs
            row = self.log.next_row()
            if self.fast:
                self._k.write_row(row, t, p, v, f, self._stage, post, d, thr,
                                   1.0 if failure else 0.0, _MODE_CODE[self.status.mode],
                                   self._cmd, vel)  # fmt: skip
                return cmd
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
            row[c["mode"]] = _MODE_CODE[self.status.mode]
            row[c["command_position"]] = self._cmd
            row[c["command_velocity"]] = vel
        return cmd
