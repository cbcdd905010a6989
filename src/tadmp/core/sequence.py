"""The stage sequencer: the reported stage follows the classifier's only once it has held.

The classifier's most probable stage (paper eq. 8) is a per-sample decision: near a boundary,
and wherever two stages' Gaussians overlap, it alternates between them from one sample to the
next. The sequencer reports a stage ``s`` that goes through the stages in their order: it moves
to ``s + 1`` once the classifier has said a later stage (``k > s``) on ``forward`` consecutive
samples, and back to ``s - 1`` once the classifier has said ``s - 1`` on ``back`` consecutive
samples (going back, as after a recovery, is a decision, so it waits longer). A stage is never
skipped forward, except with ``forward = 1``, nor back, except with ``back = 1``: a sample whose
stage is two or more before the reported one ends the count of any candidate, as another stage
does, but is never one itself (a part resting in the hole without force looks to the classifier
like the approach's free flight, which no execution returns to once it has touched).
``forward = back = 1`` reports the classifier's stage of each sample unchanged (the paper).

The compiled twin is :func:`tadmp.core.kernels.sequence_step`; ``tests/core/test_sequence.py``
checks both give the same stages.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tadmp.errors import ConfigError

__all__ = ["StageSequencer", "dwell_samples"]


def dwell_samples(seconds: float, dt: float) -> int:
    """A dwell of ``seconds`` (s) at the sample period ``dt`` (s): at least one sample."""
    if not seconds >= 0.0 or not dt > 0.0:
        raise ConfigError(f"a stage dwell must be >= 0 s at a period > 0 s, got {seconds}, {dt}")
    return max(1, round(seconds / dt))


class StageSequencer:
    """The reported stage of one execution (see the module docstring).

    Parameters
    ----------
    forward, back : int
        Samples the classifier's stage must hold before the reported one moves forward to it,
        or back to it (each at least 1).
    """

    def __init__(self, forward: int = 1, back: int = 1) -> None:
        if int(forward) < 1 or int(back) < 1:
            raise ConfigError(f"the sequencer's dwells must be >= 1 sample, got {forward}, {back}")
        self.forward = int(forward)
        self.back = int(back)
        self.stage = 0
        """The reported stage's index."""
        self.candidate = -1
        """The stage the reported one would move to (-1: none)."""
        self.count = 0
        """The samples it has held."""

    def reset(self) -> None:
        """A new execution: the first stage, no candidate."""
        self.stage, self.candidate, self.count = 0, -1, 0

    def update(self, k: int) -> int:
        """The reported stage after the classifier's ``k`` of one sample."""
        # the reported stage, or one two or more back: no candidate
        if k == self.stage or (k < self.stage - 1 and self.back > 1):
            self.candidate, self.count = -1, 0
            return self.stage
        target = self.stage + 1 if k > self.stage and self.forward > 1 else k
        if target != self.candidate:
            self.candidate, self.count = target, 0
        self.count += 1
        if self.count >= (self.forward if target > self.stage else self.back):
            self.stage, self.candidate, self.count = target, -1, 0
        return self.stage

    def sequence(self, stages: NDArray[np.integer]) -> NDArray[np.int64]:
        """The reported stages (n,) of a run's classifier stages (n,), from a reset."""
        self.reset()
        return np.array([self.update(int(k)) for k in np.asarray(stages)], dtype=np.int64)

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float]:
        return {"seq_forward": float(self.forward), "seq_back": float(self.back)}

    def get_online_state(self) -> dict[str, float]:
        """``seq_stage``, ``seq_candidate``, ``seq_count``."""
        return {"seq_stage": float(self.stage), "seq_candidate": float(self.candidate),
                "seq_count": float(self.count)}  # fmt: skip

    def set_online_state(self, state: dict[str, float]) -> None:
        self.stage = int(state["seq_stage"])
        self.candidate = int(state["seq_candidate"])
        self.count = int(state["seq_count"])
