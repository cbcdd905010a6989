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
    "monotone_fit",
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


def monotone_fit(labels: IntArray, n_stages: int) -> IntArray:
    """The non-decreasing stage sequence that disagrees with ``labels`` on the fewest samples.

    Dynamic programming over (sample, stage), O(n K). A per-sample prediction with isolated
    errors becomes the contiguous stage intervals of the paper's Table II; unlike a running
    maximum, one early spurious sample of a later stage does not move a transition.
    """
    y = np.asarray(labels, dtype=np.int64)
    n, K = y.shape[0], int(n_stages)
    if n == 0:
        return y.copy()
    from tadmp.core import kernels

    if kernels.AVAILABLE:  # the same programme, compiled
        out_k = np.empty(n, dtype=np.int64)
        kernels.monotone_fit(y, K, out_k)
        return out_k
    mismatch = (y[:, None] != np.arange(K)[None, :]).astype(np.int64)  # (n, K)
    back = np.zeros((n, K), dtype=bool)  # True: stage k was entered at this sample
    cost = np.empty((n, K), dtype=np.int64)
    cost[0] = mismatch[0]
    for i in range(1, n):
        prev = cost[i - 1]
        # staying in k, or entering k from k-1 (cumulative minimum allows skipping stages)
        best_prev = np.minimum.accumulate(prev)
        back[i] = best_prev < prev
        cost[i] = best_prev + mismatch[i]
    out = np.empty(n, dtype=np.int64)
    k = int(np.argmin(cost[-1]))
    for i in range(n - 1, -1, -1):
        out[i] = k
        if i > 0 and back[i, k]:
            k = int(np.argmin(cost[i - 1, : k + 1]))
    return out


def transition_times(t: FloatArray, labels: IntArray, n_stages: int) -> FloatArray:
    """Time (s) at which the sequence first reaches stage ``j`` or later, for j = 1..n_stages-1.

    Shape (n_stages - 1,); NaN where a stage is never reached. The sequence is read through
    :func:`monotone_fit`, so a noisy per-sample prediction gives one time per boundary.
    """
    running = monotone_fit(labels, n_stages)
    out = np.full(n_stages - 1, np.nan)
    for j in range(1, n_stages):
        hit = np.flatnonzero(running >= j)
        if hit.size:
            out[j - 1] = t[hit[0]]
    return out


def transition_errors(t: FloatArray, true: IntArray, pred: IntArray, n_stages: int) -> FloatArray:
    """Predicted minus true transition time (s) per boundary, shape (n_stages - 1,)."""
    return transition_times(t, pred, n_stages) - transition_times(t, true, n_stages)


def monotone_intervals(
    t: FloatArray, labels: IntArray, names: Sequence[str]
) -> list[StageInterval]:
    """Intervals of :func:`monotone_fit` of ``labels`` (the paper's "predicted interval")."""
    return intervals_from_labels(t, monotone_fit(labels, len(names)), names)
