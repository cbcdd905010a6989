"""What happens after a search has found the hole: the resume policy.

Once a recovery strategy ends ``aligned``, the DMP does not simply continue where it paused: the
peg is now inside the hole, somewhere else than the demonstration was at that time.
:class:`ResumePolicy` decides which stage to replay, from where, what to hold laterally, and for
how long failures are not acted on (the peg dropping in gives a short force transient).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tadmp.errors import ConfigError

__all__ = ["ResumePlan", "ResumePolicy"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ResumePlan:
    """How the DMP resumes: :meth:`tadmp.core.dmp.DMP.resume` arguments and the lateral hold."""

    stage: int
    """The stage the DMP resumes in."""
    time: float | None
    """Phase time to restart at (s of the demonstration); ``None``: where it paused."""
    goal_shift: FloatArray
    """(3,) shift of the DMP's goal (m)."""
    hold_xy: FloatArray | None
    """(2,) lateral setpoint held for the rest of the execution (m, world frame), or ``None``."""
    grace_s: float
    """Failures are not acted on for this long after the resume (s)."""
    replays: bool = False
    """The DMP replays a stage from ``time``: it restarts at the demonstrated velocity there, so
    that it continues the demonstrated path (:meth:`tadmp.core.dmp.DMP.demonstrated_velocity`);
    ``False``: from rest (where it paused, or at the end with the part seated)."""


class ResumePolicy:
    """Replay a stage from its start, right above where the peg is, holding x-y there.

    Parameters
    ----------
    resume_stage : str or None
        The stage to replay (the model's: ``insertion`` when it has one). ``None``: the stage after
        the one where the failure was detected.
    grace_s : float
        Failures are ignored for this long after the resume (s).

    When the failure came *after* the resume stage, the DMP continues where it paused instead,
    its goal shifted by the offset the search found, with no lateral hold.
    """

    def __init__(self, resume_stage: str | None = None, grace_s: float = 0.5) -> None:
        if not grace_s >= 0.0:
            raise ConfigError(f"grace_s must be >= 0 s, got {grace_s!r}")
        self.resume_stage = resume_stage
        self.grace_s = float(grace_s)

    def plan(
        self,
        *,
        stage_names: Sequence[str],
        stage_starts: FloatArray,
        failure_stage: int,
        p_dmp: FloatArray,
        dmp_goal: FloatArray,
        p_world: FloatArray,
        offset: FloatArray,
        seated_at: float | None = None,
    ) -> ResumePlan:
        """The plan for a search that found the hole.

        ``p_dmp`` (3,) and ``p_world`` (3,) are the measured position in the DMP's frame and the
        world (m), ``dmp_goal`` (3,) the DMP's current goal, ``offset`` (2,) the lateral offset the
        search found (m), ``stage_starts`` (K,) when each stage starts in the demonstration (s).

        ``seated_at`` (s of the demonstration: its end) says the search left the part at the
        goal's depth (a wedged part that slid on down to the bottom): the DMP then resumes at
        that time, in the last stage, from where the tool is (no stage to replay: its motion
        would press the part on the hole's floor), and the end test judges it.
        """
        names = list(stage_names)
        if seated_at is not None:
            shift = np.array([p_dmp[0] - dmp_goal[0], p_dmp[1] - dmp_goal[1], 0.0])
            return ResumePlan(len(names) - 1, float(seated_at), shift, None, self.grace_s)
        if self.resume_stage is not None:
            if self.resume_stage not in names:
                raise ConfigError(f"resume stage {self.resume_stage!r} is not one of {names}")
            k = names.index(self.resume_stage)
        else:
            k = min(failure_stage + 1, len(names) - 1)
        if failure_stage > k:  # the failure came after that stage: continue where it paused
            shift = np.array([offset[0], offset[1], 0.0])
            return ResumePlan(k, None, shift, None, self.grace_s)
        # replay the stage from its start (even if the jam came during it), from where the peg
        # now is; the lateral setpoint holds where the search found the hole (the peg is inside
        # it: the demonstration's lateral motion there would push it on a wall)
        shift = np.array([p_dmp[0] - dmp_goal[0], p_dmp[1] - dmp_goal[1], 0.0])
        hold = np.array(p_world[:2], dtype=np.float64)
        return ResumePlan(k, float(stage_starts[k]), shift, hold, self.grace_s, replays=True)
