"""Stage sequences: intervals, accuracy, confusion matrix and transition times (paper Table II)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "StageInterval",
    "accuracy",
    "confusion_matrix",
    "intervals_from_labels",
    "monotone_intervals",
    "transition_errors",
    "transition_times",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class StageInterval:
    """A stage's time interval ``[start, end]`` in seconds."""

    name: str
    start: float
    end: float


def intervals_from_labels(
    t: FloatArray, labels: IntArray, names: Sequence[str]
) -> list[StageInterval]:
    """Contiguous runs of equal labels as intervals; a run ends where the next one starts.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Time stamps (s).
    labels : ndarray of int, shape (n,)
        Stage indices into ``names``.
    """
    labels = np.asarray(labels)
    change = np.flatnonzero(np.diff(labels)) + 1
    starts = np.concatenate([[0], change]).astype(int)
    ends = np.concatenate([change, [labels.shape[0] - 1]]).astype(int)
    return [
        StageInterval(names[int(labels[s])], float(t[s]), float(t[e]))
        for s, e in zip(starts, ends, strict=True)
    ]


def accuracy(true: IntArray, pred: IntArray) -> float:
    """Fraction of samples whose predicted stage equals the true one."""
    return float(np.mean(np.asarray(true) == np.asarray(pred)))


def confusion_matrix(true: IntArray, pred: IntArray, n_stages: int) -> IntArray:
    """Counts ``C[i, j]`` of samples of true stage i predicted as j, shape (n_stages, n_stages)."""
    c = np.zeros((n_stages, n_stages), dtype=np.int64)
    np.add.at(c, (np.asarray(true, dtype=int), np.asarray(pred, dtype=int)), 1)
    return c


def transition_times(t: FloatArray, labels: IntArray, n_stages: int) -> FloatArray:
    """Time (s) at which the sequence first reaches stage ``j`` or later, for j = 1..n_stages-1.

    Shape (n_stages - 1,); NaN where a stage is never reached. Reading the sequence through its
    running maximum makes a noisy per-sample prediction a monotone stage sequence.
    """
    running = np.maximum.accumulate(np.asarray(labels))
    out = np.full(n_stages - 1, np.nan)
    for j in range(1, n_stages):
        hit = np.flatnonzero(running >= j)
        if hit.size:
            out[j - 1] = t[hit[0]]
    return out


def transition_errors(
    t: FloatArray, true: IntArray, pred: IntArray, n_stages: int
) -> FloatArray:
    """Predicted minus true transition time (s) per boundary, shape (n_stages - 1,)."""
    return transition_times(t, pred, n_stages) - transition_times(t, true, n_stages)


def monotone_intervals(
    t: FloatArray, labels: IntArray, names: Sequence[str]
) -> list[StageInterval]:
    """Intervals of the running-maximum stage sequence (the paper's "predicted interval")."""
    return intervals_from_labels(t, np.maximum.accumulate(np.asarray(labels)), names)
