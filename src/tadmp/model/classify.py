"""Batch stage classification and failure detection of a whole recording."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.core.segments import accuracy, confusion_matrix, monotone_intervals, transition_errors
from tadmp.data.demonstration import Demonstration
from tadmp.errors import DataError
from tadmp.model.record import TaskModel

__all__ = ["Classification", "classify_recording"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Classification:
    """Per-sample results of :func:`classify_recording`.

    Attributes
    ----------
    t : ndarray, shape (n,)
    posterior : ndarray, shape (n, n_stages)
    predicted : ndarray of int, shape (n,)
    distance, threshold : ndarray, shape (n,)
        Eq. (9) and eq. (10)'s threshold, after the detector's transition rule.
    failure : ndarray of bool, shape (n,)
    true : ndarray of int, shape (n,), or None without labels
    """

    t: FloatArray
    stage_names: tuple[str, ...]
    posterior: FloatArray
    predicted: NDArray[np.int64]
    distance: FloatArray
    threshold: FloatArray
    failure: NDArray[np.bool_]
    true: NDArray[np.int64] | None

    def summary(self) -> dict[str, Any]:
        """The JSON record of ``tadmp classify``."""
        K = len(self.stage_names)
        fail_idx = np.flatnonzero(self.failure)
        out: dict[str, Any] = {
            "accuracy": None,
            "n_samples": int(self.t.shape[0]),
            "intervals": [
                {"stage": iv.name, "start_s": round(iv.start, 4), "end_s": round(iv.end, 4)}
                for iv in monotone_intervals(self.t, self.predicted, self.stage_names)
            ],
            "confusion": None,
            "transition_errors_s": None,
            "failure_detected": bool(fail_idx.size),
            "first_failure_s": float(self.t[fail_idx[0]]) if fail_idx.size else None,
            "max_distance_over_threshold": float(np.max(self.distance / self.threshold)),
        }
        if self.true is not None:
            out["accuracy"] = accuracy(self.true, self.predicted)
            out["confusion"] = confusion_matrix(self.true, self.predicted, K).tolist()
            errs = transition_errors(self.t, self.true, self.predicted, K)
            out["transition_errors_s"] = [None if np.isnan(e) else float(e) for e in errs]
        return out


def classify_recording(
    model: TaskModel, demo: Demonstration, goal: FloatArray | None = None
) -> Classification:
    """Classify every sample of ``demo`` and run the failure detector over it.

    ``goal`` (3,) (m) is the goal of the recorded execution; the model's goal when not given.
    Labels of ``demo`` (if any) must use the model's stage names.
    """
    g = model.goal if goal is None else np.asarray(goal, dtype=np.float64)
    true = None
    if demo.labels is not None:
        if demo.stage_names != model.stage_names:
            lookup = {n: i for i, n in enumerate(model.stage_names)}
            unknown = [n for n in demo.stage_names if n not in lookup]
            if unknown:
                raise DataError(
                    f"the recording's stages {unknown} are not in the model; stages in this "
                    f"model: {list(model.stage_names)}",
                    path=demo.source,
                )
            remap = np.array([lookup[n] for n in demo.stage_names])
            true = remap[demo.labels]
        else:
            true = demo.labels
    t = demo.t - demo.t[0]
    X = model.features_of(demo, g)
    post = model.classifier.predict_proba(X, dt=demo.sample_period)
    pred = np.argmax(post, axis=1).astype(np.int64)
    w = model.detector_input_of(demo)  # the force, or the wrench
    d, thr = model.detector.evaluate(w, pred)
    fail = model.detector.failures(d, thr, force=w)
    return Classification(t, model.stage_names, post, pred, d, thr, fail, true)
