"""The detectors the evaluation compares (:mod:`tadmp.eval.detection`), fitted on a
demonstration, and a logged trial as a detection :class:`~tadmp.eval.detection.Run`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from tadmp.config import LEARN
from tadmp.core.anomaly import FailureDetector
from tadmp.core.features import stage_features
from tadmp.data.demonstration import Demonstration
from tadmp.eval.detection import Detector, ForceThreshold, HmmLikelihood, Run, StageDistance
from tadmp.model import TaskModel

__all__ = ["fit_detectors", "run_of"]


def fit_detectors(model: TaskModel, demo: Demonstration) -> list[Detector]:
    """tadmp's detector, it without the force margin, the paper's rule, a force threshold and an
    HMM log-likelihood detector (:mod:`tadmp.eval.detection`), fitted on the demonstration."""
    labels = demo.require_labels()
    K = len(model.stage_names)
    base: dict[str, Any] = {**model.detector.get_params()}
    ours: dict[str, Any] = {**base, "persistence": LEARN.persistence,
                            "force_margin": LEARN.force_margin}  # fmt: skip
    paper: dict[str, Any] = {**base, "transition_tolerant": False, "persistence": 1,
                             "force_margin": None}  # fmt: skip
    tadmp_det = FailureDetector(**ours).fit(demo.force, labels, K)
    paper_det = FailureDetector(**paper).fit(demo.force, labels, K)
    hmm = HmmLikelihood(name="hmm").fit(
        [stage_features(demo.position, demo.force, demo.velocity, demo.goal)], [labels]
    )
    distance_det = tadmp_det.with_params(force_margin=None)
    return [
        StageDistance("tadmp", tadmp_det),
        StageDistance("distance", distance_det),
        StageDistance("paper", paper_det),
        ForceThreshold(tadmp_det.max_force_n_, name="force"),
        hmm,
    ]


def run_of(model: TaskModel) -> Callable[[dict[str, np.ndarray], float | None], Run]:
    """A logged trial's arrays as a detection :class:`Run` (its onset given, s)."""

    def run(a: dict[str, np.ndarray], onset: float | None) -> Run:
        X = stage_features(a["position"], a["force"], a["velocity"], model.goal)
        return Run(a["t"] - a["t"][0], a["force"], a["stage"].astype(np.int64), X, onset,
                   a["position"], a.get("command_position"), a.get("mode"))  # fmt: skip

    return run
