"""The evaluation's calibrated detectors: thresholds set on simulated successful runs.

Each demonstration's model gets ``calibration`` trials: nominal executions like the
classification trials, on other seeds, without recovery (a false alarm then leaves the rest of the
run as it was, so that its score is not cut short by a search). Offline on their logged force and online stage, each
calibrated variant scores them (:meth:`FailureDetector.run_score
<tadmp.core.anomaly.FailureDetector.run_score>`) and scales its thresholds by their split
conformal quantile (never below 1, as :meth:`TaskModel.calibrate <tadmp.model.TaskModel.
calibrate>` does), then is measured on the same nominal runs and jams as every other variant.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from tadmp.core.anomaly import FailureDetector
from tadmp.core.calibration import conformal_scale, smallest_alpha
from tadmp.eval.stats import wilson

__all__ = ["CALIBRATED", "calibrated", "calibration_alpha", "variant_metrics"]

CALIBRATED = {"tadmp_calibrated": "tadmp", "tolerant_10_calibrated": "tolerant_10"}
"""Each calibrated variant and the variant (``detection.variants``) whose thresholds it scales:
tadmp's default, and the same distance without the force margin."""

Arrays = dict[str, np.ndarray]


def calibration_alpha(n: int) -> float:
    """The false-alarm rate the evaluation calibrates ``n`` runs to: 0.1 from 9 runs on, else the
    smallest ``n`` allows (rounded up to a hundredth)."""
    return 0.1 if n >= 9 else math.ceil(100 * smallest_alpha(n)) / 100


def _flags(det: FailureDetector, a: Arrays) -> np.ndarray:
    return det.is_failure(a["force"], a["stage"].astype(int))


def calibrated(
    det: FailureDetector, runs: list[Arrays], alpha: float
) -> tuple[FailureDetector, dict[str, Any]]:
    """``det`` with its thresholds scaled on ``runs`` (logged successes), and the record."""
    scores = [det.run_score(*det.evaluate(a["force"], a["stage"].astype(int)), a["force"])
              for a in runs]  # fmt: skip
    quantile = conformal_scale(scores, alpha)
    scale = max(quantile, 1.0)
    record = {"alpha": alpha, "n": len(scores), "scores": scores, "quantile": quantile,
              "scale": scale}  # fmt: skip
    return det.with_params(threshold_scale=scale), record


def variant_metrics(
    det: FailureDetector, nominal: list[Arrays], jams: list[Arrays], went_in: list[Arrays],
    jam_onset: float,
) -> dict[str, Any]:  # fmt: skip
    """False alarms on ``nominal`` runs, jams flagged and their latency after ``jam_onset`` (s),
    misaligned runs that went in anyway and were flagged (``detection.variants``' record)."""
    fa = [bool(_flags(det, a).any()) for a in nominal]
    lat, hit = [], []
    for a in jams:
        f = _flags(det, a)
        hit.append(bool(f.any()))
        if f.any():
            lat.append(float(a["t"][np.argmax(f)] - a["t"][0]) - jam_onset)
    flagged_in = [bool(_flags(det, a).any()) for a in went_in]
    return {
        "false_alarm_rate": float(np.mean(fa)) if fa else math.nan,
        "false_alarm_ci95": list(wilson(sum(fa), len(fa))),
        "detection_rate": float(np.mean(hit)) if hit else math.nan,
        "detection_ci95": list(wilson(sum(hit), len(hit))),
        "latency_s_median": float(np.median(lat)) if lat else math.nan,
        "latency_s_max": float(np.max(lat)) if lat else math.nan,
        "went_in_flagged": int(sum(flagged_in)),
        "n_nominal": len(fa),
        "n_jams": len(hit),
        "n_went_in": len(flagged_in),
    }
