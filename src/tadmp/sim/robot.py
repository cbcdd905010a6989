"""SimRobot: drives a simulated set-up (tadmp's :class:`PegInHoleEnv`, or a robosuite arm's
:class:`~tadmp.sim.arm.ArmPegInHoleEnv`) with an :class:`tadmp.Executor`, one tick per control
period.

Observation in, command out: the adapter never reaches into the executor's internals. It records
the simulator's ground truth beside the executor's log and sums the run up.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from tadmp.core.segments import accuracy
from tadmp.data.log import ExecutionLog
from tadmp.executor import Executor
from tadmp.types import Observation, RunSummary

__all__ = ["SimEnvironment", "SimRobot", "SimRun"]

FloatArray = NDArray[np.float64]

GT_COLUMNS = ("gt_stage", "gt_contact", "gt_depth", "tip_x", "tip_y", "tip_z", "wrist_yaw")
"""The simulator's ground truth per tick; ``wrist_yaw`` is the tool's yaw about +z (rad)."""


class _Task(Protocol):
    @property
    def insertion_depth(self) -> float: ...


class SimEnvironment(Protocol):
    """What :class:`SimRobot` drives: a simulated set-up stepped one control period at a time,
    with its ground truth."""

    t: float
    """Simulated time since the reset (s)."""

    @property
    def scene(self) -> _Task:
        """The task's parameters (its ``insertion_depth``, m)."""

    @property
    def max_force(self) -> float:
        """The largest noise-free contact force since the reset (N)."""

    @property
    def holding(self) -> bool:
        """The gripper holds the part."""

    def reset(self, start: FloatArray) -> Observation:
        """The tool at ``start`` (3,) (m), at rest; the first observation."""

    def step(self, setpoint: FloatArray, orientation: FloatArray | None = None) -> Observation:
        """One control period toward ``setpoint`` (3,) (m) and ``orientation`` (4,)."""

    def truth_row(self) -> tuple[int, bool, float, float, float, float]:
        """Stage, contact, depth (m) and the part's tip (m)."""

    def wrist_yaw(self) -> float:
        """The tool's yaw about +z (rad)."""


@dataclass
class SimRun:
    """One simulated execution: the executor's log with ground-truth columns, and its summary."""

    log: ExecutionLog
    summary: RunSummary


def _held(trace: list[tuple[float, float]], t: FloatArray) -> FloatArray:
    """The value of a step trace ``[(t_i, v_i), ...]`` (held from each ``t_i``) at times ``t``;
    0 before the first."""
    if not trace:
        return np.zeros(len(t))
    times, values = np.array(trace).T
    i = np.searchsorted(times, t, side="right") - 1
    return np.where(i >= 0, values[np.maximum(i, 0)], 0.0)


class SimRobot:
    """Adapter between the simulator and the executor.

    Parameters
    ----------
    env : SimEnvironment
    fault : callable, optional
        ``fault(obs) -> obs``, applied to every observation before the executor sees it (fault
        injection: dropouts, NaN, spikes).
    """

    def __init__(
        self, env: SimEnvironment, fault: Callable[[Observation], Observation | None] | None = None
    ) -> None:
        self.env = env
        self.fault = fault

    def run(
        self,
        executor: Executor,
        start: FloatArray,
        *,
        max_time: float | None = None,
        after_end_s: float = 0.3,
        progress: Callable[[float], None] | None = None,
    ) -> SimRun:
        """Execute from ``start`` (3,) (m) until done/aborted (plus ``after_end_s``) or ``max_time``.

        ``max_time`` defaults to the DMP's duration times tau, plus 60 s for recoveries.
        """
        env = self.env
        limit = (
            max_time if max_time is not None else executor.tau * executor.model.dmp.duration_ + 60.0
        )
        obs: Observation | None = env.reset(np.asarray(start, dtype=np.float64))
        gt_rows: list[tuple[int, bool, float, float, float, float, float]] = []
        log = executor.log
        end_t: float | None = None
        last_cmd = np.asarray(start, dtype=np.float64)
        last_q: FloatArray | None = None
        t_seen = env.t
        # bound once: this loop runs a million times per evaluation
        fault, step, add = self.fault, executor.step, gt_rows.append
        truth, yaw = env.truth_row, env.wrist_yaw
        while env.t < limit:
            seen = obs if fault is None or obs is None else fault(obs)
            if seen is not None:
                t_seen = env.t
                n = len(log) if log is not None else 0
                cmd = step(seen)
                last_cmd, last_q = cmd.position, cmd.orientation
                if log is not None and len(log) > n:
                    add((*truth(), yaw()))
            else:  # nothing arrived: the watchdog's part (the controller holds the last command)
                executor.silent(env.t - t_seen)
            if end_t is None and executor.finished:
                end_t = env.t
            if end_t is not None and env.t - end_t >= after_end_s:
                break
            if progress is not None and int(env.t * 1000) % 500 == 0:
                progress(env.t)
            obs = env.step(last_cmd, last_q)
        if log is None:
            raise ValueError("SimRobot.run needs an executor with log=True")
        gt = np.array(gt_rows, dtype=np.float64).reshape(-1, len(GT_COLUMNS))
        columns = {name: gt[:, i] for i, name in enumerate(GT_COLUMNS)}
        columns["command_yaw"] = _held(executor.yaw_trace, log["t"])
        full = log.with_columns(columns)
        return SimRun(full, self._summary(executor, full))

    def _summary(self, executor: Executor, log: ExecutionLog) -> RunSummary:
        env = self.env
        st = executor.status
        depth = log["gt_depth"]
        final_depth = float(depth[-1]) if depth.size else 0.0
        target = env.scene.insertion_depth
        # an empty gripper inserts nothing, wherever the tool ends
        success = final_depth >= 0.95 * target and st.mode != "aborted" and env.holding
        pred, true = log["stage"].astype(int), log["gt_stage"].astype(int)
        return {
            "success": bool(success),
            "status": st.mode,
            "abort_reason": st.abort_reason,
            "message": st.message,
            "final_depth_mm": 1e3 * final_depth,
            "failure_detected": st.failure_detected,
            "detection_time_s": st.detection_time_s,
            "recovery": {
                "attempted": st.recovery_attempts > 0,
                "succeeded": st.recovery_succeeded,
                "duration_s": st.recovery_duration_s,
                "radius_mm": 1e3 * st.recovery_radius_m,
                "strategy": st.recovery_strategy,
                "yaw_deg": st.recovery_yaw_deg,
            },
            "stage_accuracy": accuracy(true, pred) if true.size else None,
            "max_force_n": env.max_force,
            "finite_commands": bool(
                np.isfinite(log["command_position"]).all()
                and np.isfinite(log["command_velocity"]).all()
            ),
            "duration_s": float(log["t"][-1] - log["t"][0]) if len(log) else 0.0,
            "events": [
                {"t": round(e.t, 3), "kind": e.kind, "message": e.message} for e in log.events
            ],
        }
