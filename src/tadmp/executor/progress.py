"""The progress watch: each stage should end about when the demonstration's did, on the DMP's
clock; a stage that outlasts it is a task that stopped progressing, whatever the force says.

The replay follows the demonstration's timing: its phase (the DMP's clock, ``tau`` times the
demonstration's seconds; it stops while the DMP pauses) says which stage the demonstration was in
by now. The sensed stage (the stage sequencer's) lags it in a success, by moments, or by seconds
where a part drops into the hole without the force the classifier learnt for the insertion; the
tool then follows the replay's setpoint all the same. A part resting on the hole's rim under a
controller that presses no harder than the demonstration did keeps the sensed stage where it is
and the tool where it is while the setpoint goes on. So a stage has stalled when three things
hold: the phase is more than ``slack_s`` (demonstration seconds) past the demonstrated end of
the sensed stage; the stage has been sensed for ``slack_s`` at least (a stage sensed again a
moment ago, after a recovery or at the end of the motion, has not stalled yet); and the tool is
held more than ``gap_m`` from the setpoint (``|x_cmd - x|``; the demonstrations' own press
holds it a force over the stiffness away, 2-3 mm in the simulator). The supervisor takes it as a
failure and names its cause (:class:`tadmp.executor.supervisor.Supervisor`).

An empty gripper, or a fixture lower than the demonstration's press reaches, hold nothing: the
tool follows the setpoint, as it does when a part enters the hole without touching its rim; the
watch judges none of them (the contact watch says at the end that nothing was touched).

The last stage ends with the phase; the done test judges it, as it judges anything once the
phase has run out. After a recovery the replay resumes at a stage (the resume policy's); a stage
before that one, sensed again (the part moving in the hole without force can read as free
flight), is not judged: the task has been past it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["ProgressWatch"]

FloatArray = NDArray[np.float64]

NEVER = 1e300
"""The limit of a stage that the watch does not judge (the fused tick's constants are finite)."""


class ProgressWatch:
    """When the sensed stage has stopped progressing, measured on the DMP's clock.

    Parameters
    ----------
    model : TaskModel
        Its ``stage_starts`` (K,) (s from the demonstration's start) give each stage's
        demonstrated end (the next one's start).
    tau : float
        The execution's temporal scale: the phase runs ``tau`` times slower than demonstrated.
    slack_s : float or None
        ``progress_slack_s`` (demonstration seconds); None: no stage is judged.
    gap_m : float
        ``progress_gap_m``: how far (m) the setpoint must have left the tool.
    """

    def __init__(
        self, model: TaskModel, tau: float, *, slack_s: float | None, gap_m: float
    ) -> None:
        starts = np.asarray(model.stage_starts, dtype=np.float64)
        self.names = model.stage_names
        self.tau = float(tau)
        self.ends_s = np.append(starts[1:], math.inf)
        """Each stage's demonstrated end (K,) (s from the demonstration's start; the last: none)."""
        self.durations_s = np.diff(np.append(starts, model.dmp.duration_))
        """Each stage's demonstrated duration (K,) (s)."""
        self.enabled = slack_s is not None and starts.shape[0] >= 2
        self.gap_m = float(gap_m)
        self.limit = np.full(starts.shape[0], NEVER)
        """Per stage (K,): the DMP's clock (execution s) past which the stage has stopped
        progressing, ``tau (end + slack_s)``; :data:`NEVER` for the last stage, or with no slack."""
        self._hold = NEVER
        if self.enabled and slack_s is not None:
            self.limit[:-1] = self.tau * (self.ends_s[:-1] + float(slack_s))
            self._hold = self.tau * float(slack_s)
        self.stage = 0
        self.since = 0.0
        """The DMP's clock (s) when the sensed stage became the one it is."""
        self.floor = 0
        """The first stage judged: the stage the last recovery resumed at (0 before any)."""

    def reset(self) -> None:
        """A new execution: in the first stage from the DMP's time 0."""
        self.stage = 0
        self.since = 0.0
        self.floor = 0

    def resumed(self, stage: int) -> None:
        """A recovery resumed the replay at ``stage``: the stages before it are not judged."""
        self.floor = int(stage)

    def note(self, stage: int, dmp_time: float) -> None:
        """The sensed stage of this tick, the DMP's clock at ``dmp_time`` (s) before its step."""
        if stage != self.stage:
            self.stage = stage
            self.since = dmp_time

    def due(self, stage: int, dmp_time: float) -> bool:
        """The rule's conditions on time: the phase (the DMP's clock ``dmp_time``, s) has run past
        the sensed ``stage``'s limit, the stage has been sensed for ``tau slack_s`` of it, and it
        is not before the stage the last recovery resumed at."""
        return bool(stage >= self.floor and dmp_time > self.limit[stage]
                    and dmp_time - self.since > self._hold)  # fmt: skip

    def held(self, gap: float) -> bool:
        """The rule's condition on the tool: ``gap`` (m) from the setpoint, more than ``gap_m``."""
        return gap > self.gap_m

    def stalled(self, stage: int, dmp_time: float, gap: float) -> bool:
        """:meth:`due` and :meth:`held`: the stage has stalled."""
        return self.due(stage, dmp_time) and self.held(gap)

    def describe(self, stage: int, dmp_time: float, gap: float) -> str:
        """What a stalled ``stage`` says, e.g. ``no progress in alignment for 17.1 s;
        demonstrated 13.6 s``: how long it has been sensed and how long the demonstration's
        lasted (demonstration seconds), and how far the tool is held from the setpoint."""
        sensed = max(dmp_time - self.since, 0.0) / self.tau
        return (f"no progress in {self.names[stage]} for {sensed:.1f} s; demonstrated "
                f"{self.durations_s[stage]:.1f} s (the replay is "
                f"{dmp_time / self.tau - self.ends_s[stage]:.1f} s past its end, the tool held "
                f"{1e3 * gap:.1f} mm from the setpoint)")  # fmt: skip

    @staticmethod
    def gaps(position: FloatArray, command: FloatArray) -> FloatArray:
        """A logged run's ``|x_cmd - x|`` per sample (n,) (m), as the online rule sees it: each
        sample's position (n, P) against the command (n, P) sent the tick before (0 at the
        first)."""
        p, cmd = np.asarray(position, dtype=np.float64), np.asarray(command, dtype=np.float64)
        gap = np.zeros(p.shape[0])
        gap[1:] = np.linalg.norm(cmd[:-1] - p[1:], axis=1)
        return gap

    def scores(self, time: FloatArray, stage: NDArray[Any], gap: FloatArray) -> FloatArray:
        """The watch's rule over a whole logged run, per sample (n,): over 1 where the online
        watch says the stage stalled, ``-inf`` where it judges nothing (the last stage, no slack).

        ``time`` (n,) is the DMP's clock (s; the execution's time in a run without stalls or
        recovery), ``stage`` (n,) the sensed stage, ``gap`` (n,) ``|x_cmd - x|`` (m; the
        setpoint the tick before, as the online rule sees it). The score is the smaller of
        ``1 + (time - max(limit, since + tau slack_s)) / (tau slack_s)`` (``since`` when the
        stage began) and ``gap / gap_m``: over 1 where every condition of :meth:`stalled`
        holds. The state of the watch is untouched.
        """
        t = np.asarray(time, dtype=np.float64)
        k = np.asarray(stage).astype(np.int64)
        out = np.full(t.shape[0], -np.inf)
        if not self.enabled or t.shape[0] == 0:
            return out
        n = t.shape[0]
        runs = np.concatenate(([0], np.flatnonzero(k[1:] != k[:-1]) + 1))  # each run's first sample
        began = t[runs]
        if k[0] == 0:  # the watch starts in the first stage at the DMP's time 0
            began[0] = 0.0
        since = began[np.searchsorted(runs, np.arange(n), side="right") - 1]
        lim = self.limit[k]
        judged = lim < NEVER
        due = np.maximum(lim, since + self._hold)
        late = 1.0 + (t[judged] - due[judged]) / self._hold
        out[judged] = np.minimum(late, np.asarray(gap, dtype=np.float64)[judged] / self.gap_m)
        return out

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float | FloatArray]:
        return {"progress_limit": self.limit.copy(), "progress_hold": self._hold,
                "progress_gap2": self.gap_m**2}  # fmt: skip

    def packed_state(self) -> dict[str, float]:
        """``progress_stage`` and ``progress_since`` (the DMP's clock when it began), and
        ``progress_floor`` (the first stage judged)."""
        return {"progress_stage": float(self.stage), "progress_since": self.since,
                "progress_floor": float(self.floor)}  # fmt: skip

    def unpack_state(self, state: dict[str, float]) -> None:
        self.stage = int(state["progress_stage"])
        self.since = float(state["progress_since"])
