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
from tadmp.core.calibration import smallest_alpha, threshold_scale

__all__ = ["CALIBRATED", "calibrated", "calibration_alpha"]

CALIBRATED = {"tadmp_calibrated": "tadmp", "tolerant_10_calibrated": "tolerant_10"}
"""Each calibrated variant and the variant (``detection.variants``) whose thresholds it scales:
tadmp's default, and the same distance without the force margin."""

Arrays = dict[str, np.ndarray]


def calibration_alpha(n: int) -> float:
    """The false-alarm rate the evaluation calibrates ``n`` runs to: 0.1 from 9 runs on, else the
    smallest ``n`` allows (rounded up to a hundredth)."""
    return 0.1 if n >= 9 else math.ceil(100 * smallest_alpha(n)) / 100


def calibrated(
    det: FailureDetector, runs: list[Arrays], alpha: float
) -> tuple[FailureDetector, dict[str, Any]]:
    """``det`` with its thresholds scaled on ``runs`` (logged successes), and the record."""
    scores = [det.run_score(*det.evaluate(a["force"], a["stage"].astype(int)), a["force"])
              for a in runs]  # fmt: skip
    quantile, scale = threshold_scale(scores, alpha)
    record = {"alpha": alpha, "n": len(scores), "scores": scores, "quantile": quantile,
              "scale": scale}  # fmt: skip
    return det.with_params(threshold_scale=scale), record
