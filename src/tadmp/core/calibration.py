"""Split conformal calibration of the failure detector's thresholds to a stated false-alarm rate.

The detector flags a run when its distance exceeds the stage's threshold (eq. 10) on
``persistence`` consecutive samples (with the force margin, on samples that also push harder
than the margin; with the sustained rule, on ``sustain`` consecutive samples whatever the force).
Scaling every stage's threshold by one factor ``c`` leaves the stage each sample is judged under
unchanged (the transition rule compares ``d / threshold`` across stages), so a run is flagged at
scale ``c`` exactly when its **score** exceeds ``c``:

.. math::

    S = \\max\\big(\\max_t \\min_{t-p < i \\le t} r_i [\\,|F_i| > m\\,],\\;
                   \\max_t \\min_{t-s < i \\le t} r_i / \\sigma\\big), \\qquad r_i = d_i / \\text{thr}_i

with ``sigma`` the sustained rule's scale (:attr:`FailureDetector.sustain_scale_
<tadmp.core.anomaly.FailureDetector>`, 1 unless the held-out statistics set it)
(:func:`run_score`). Given the scores ``S_1..S_n`` of ``n`` successful runs the model was not
fitted on, the scale is the ``ceil((n + 1)(1 - alpha))``-th smallest (:func:`conformal_scale`):
for a new success exchangeable with them, ``P(S_new > c) <= alpha`` (split conformal
prediction; Vovk et al. 2005, Lei et al. 2018), whatever the scores' distribution. The rate is
per run: the probability that a whole successful run raises a false alarm.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from tadmp.errors import ConfigError, DataError

__all__ = [
    "METHOD",
    "Calibration",
    "conformal_scale",
    "persisted",
    "run_score",
    "smallest_alpha",
    "threshold_scale",
]

FloatArray = NDArray[np.float64]

METHOD = "split conformal"


@dataclass(frozen=True)
class Calibration:
    """How a model's thresholds were calibrated (a model file stores it, schema 7).

    ``scores`` are the runs' scores as multiples of the fitted thresholds (scale 1);
    ``quantile`` their ``ceil((n + 1)(1 - alpha))``-th smallest; ``scale`` the factor every
    threshold carries: the quantile, or 1 where the quantile is lower and ``lowered`` is false
    (the fitted thresholds already hold the rate; a calibration on successes alone does not make
    the detector more sensitive than the demonstrations made it, unless asked to)."""

    alpha: float
    n: int
    quantile: float
    scale: float
    scores: tuple[float, ...]
    runs: tuple[str, ...]
    lowered: bool = False
    method: str = METHOD

    def to_json(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "scores": list(self.scores), "runs": list(self.runs)}

    @classmethod
    def from_json(cls, record: dict[str, Any]) -> Calibration:
        cal = cls(alpha=float(record["alpha"]), n=int(record["n"]),
                  quantile=float(record["quantile"]), scale=float(record["scale"]),
                  scores=tuple(float(v) for v in record["scores"]),
                  runs=tuple(str(v) for v in record["runs"]), lowered=bool(record["lowered"]),
                  method=str(record["method"]))  # fmt: skip
        if cal.n != len(cal.scores) or len(cal.runs) != cal.n:
            raise DataError(f"calibration record of {cal.n} runs holds {len(cal.scores)} scores "
                            f"and {len(cal.runs)} run names")  # fmt: skip
        return cal


def persisted(r: FloatArray, n: int) -> float:
    """The largest level that ``r`` (m,) exceeds on ``n`` consecutive samples:
    ``max_t min(r[t-n+1..t])``; 0 when ``r`` holds fewer than ``n`` samples."""
    r = np.asarray(r, dtype=np.float64)
    if n < 1:
        raise ConfigError(f"a run of consecutive samples needs n >= 1, got {n}")
    if r.shape[0] < n:
        return 0.0
    return float(sliding_window_view(r, n).min(axis=1).max())


def run_score(
    distance: FloatArray,
    threshold: FloatArray,
    force: FloatArray,
    *,
    persistence: int,
    min_failure_force_n: float = 0.0,
    sustain: int = 0,
    sustain_scale: float = 1.0,
) -> float:
    """A run's score: the smallest scale of every threshold at which the detector would not flag
    it (see the module's equation).

    ``distance`` and ``threshold`` (m,) are the detector's per-sample distance and threshold
    after the transition rule (:meth:`FailureDetector.evaluate
    <tadmp.core.anomaly.FailureDetector.evaluate>`, or an execution log's columns); ``force``
    (m, 3) (N) the contact force; ``min_failure_force_n`` the force margin's |F| (0: no margin);
    ``sustain`` the sustained rule's samples (0: off), which count distances over
    ``sustain_scale`` times the threshold."""
    d = np.asarray(distance, dtype=np.float64)
    thr = np.asarray(threshold, dtype=np.float64)
    if d.shape != thr.shape or d.ndim != 1:
        raise ConfigError(f"distance and threshold must be (m,) each, got {d.shape}, {thr.shape}")
    if not np.all(thr > 0):
        raise ConfigError("every threshold must be positive")
    r = d / thr
    if min_failure_force_n > 0.0:
        f = np.asarray(force, dtype=np.float64)[:, :3]
        strong = np.sqrt(np.einsum("ij,ij->i", f, f)) > min_failure_force_n
        score = persisted(np.where(strong, r, 0.0), persistence)
    else:
        score = persisted(r, persistence)
    if sustain > 0:
        score = max(score, persisted(r / sustain_scale, sustain))
    return score


def smallest_alpha(n: int) -> float:
    """The smallest false-alarm rate ``n`` calibration runs can guarantee: ``1 / (n + 1)``."""
    return 1.0 / (n + 1)


def conformal_scale(scores: Sequence[float] | FloatArray, alpha: float) -> float:
    """The ``ceil((n + 1)(1 - alpha))``-th smallest of ``n`` run scores: the scale of the
    thresholds at which a new exchangeable success is flagged with probability at most
    ``alpha``. Too few runs for ``alpha`` (``alpha < 1 / (n + 1)``) is a
    :class:`~tadmp.errors.ConfigError` naming the smallest ``alpha`` they allow and the runs
    ``alpha`` needs."""
    s = np.sort(np.asarray(scores, dtype=np.float64).ravel())
    n = s.size
    if not 0.0 < alpha < 1.0:
        raise ConfigError(f"alpha must be a rate in (0, 1), got {alpha}")
    if n == 0:
        raise ConfigError("calibration needs the scores of at least one successful run")
    if not np.all(np.isfinite(s)):
        raise ConfigError("every calibration score must be finite")
    k = math.ceil((n + 1) * (1.0 - alpha) - 1e-12)  # (n+1)(1-alpha) may be whole up to rounding
    if k > n:
        need = math.ceil(1.0 / alpha - 1.0 - 1e-12)
        raise ConfigError(
            f"{n} calibration run(s) cannot guarantee a false-alarm rate of {alpha:g}: the "
            f"smallest they allow is 1/(n+1) = {smallest_alpha(n):.3g}; give at least {need} "
            f"successful runs for alpha = {alpha:g}, or a larger alpha"
        )
    return float(s[k - 1])


def threshold_scale(
    scores: Sequence[float] | FloatArray, alpha: float, *, lower: bool = False
) -> tuple[float, float]:
    """The conformal quantile of ``scores`` at ``alpha`` (:func:`conformal_scale`) and the factor
    the thresholds take from it: the quantile, but not below 1 unless ``lower`` (a higher
    threshold keeps the guarantee; successes alone do not show that a lower one still flags a
    failure). With ``lower``, a quantile of 0 (no run came near a threshold) is refused."""
    quantile = conformal_scale(scores, alpha)
    if lower and quantile <= 0.0:
        raise ConfigError("every calibration run scored 0 (no sample over the thresholds for a "
                          "persistence's length): no lower threshold can be calibrated")  # fmt: skip
    return quantile, (quantile if lower else max(quantile, 1.0))
