"""Calibrating a model's failure thresholds on successful runs it was not fitted on.

A run is a recording of a successful execution: a :class:`~tadmp.data.demonstration.
Demonstration` (any recording format; its stages are classified as :meth:`TaskModel.classify
<tadmp.model.TaskModel.classify>` does), or an :class:`~tadmp.data.log.ExecutionLog` of the
executor (its logged distance and threshold, the online judgement itself). Each run gives one
score (:func:`tadmp.core.calibration.run_score`), the scale of the fitted thresholds above which
it would not be flagged; the calibrated scale is their split conformal quantile at ``alpha``
(:func:`tadmp.core.calibration.conformal_scale`).

Only successes calibrate. A recording is the user's word; an execution log is a success when it
ended ``done`` and never entered the recovery: a run that needed a search held a failure, real or
not, and is refused (:func:`log_is_success`), with the reason.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from tadmp.core.calibration import Calibration, threshold_scale
from tadmp.core.modes import Mode
from tadmp.data.demonstration import Demonstration
from tadmp.data.log import ExecutionLog
from tadmp.errors import ConfigError, DataError
from tadmp.model.record import TaskModel

__all__ = ["calibrate", "calibrated_from_scores", "log_is_success", "run_scores"]

FloatArray = NDArray[np.float64]

Run = Demonstration | ExecutionLog


def log_is_success(log: ExecutionLog) -> str | None:
    """Why an execution log cannot calibrate, or None when it is a success: it ended ``done``
    and never entered the recovery."""
    if len(log) == 0:
        return "the log is empty"
    mode = log["mode"].astype(np.int64)
    if int(mode[-1]) != Mode.DONE:
        return f"it ended {Mode(int(mode[-1])).label}, not done"
    if np.any(mode == Mode.RECOVERY):
        t = float(log["t"][np.argmax(mode == Mode.RECOVERY)])
        return (
            f"it entered the recovery at {t:.2f} s: a run with a failure (or a false alarm) "
            "is no success to calibrate on"
        )
    return None


def _log_score(model: TaskModel, log: ExecutionLog, name: str) -> float:
    """The score of an execution log from its logged distance and threshold, which must be this
    model's (at its present scale)."""
    why = log_is_success(log)
    if why is not None:
        raise DataError(f"not a successful run: {why}", path=name)
    d, thr = log["distance"].ravel(), log["threshold"].ravel()
    known = model.detector.thresholds_
    ok = np.isclose(thr[:, None], known[None, :], rtol=1e-6, atol=0.0).any(axis=1)
    if not ok.all():
        raise DataError(f"the log's thresholds (e.g. {thr[~ok][0]:.6g}) are not this model's "
                        f"({', '.join(f'{v:.6g}' for v in known)}): it was run with another model "
                        "or another calibration", path=name)  # fmt: skip
    return model.detector.run_score(d, thr, log["force"])


def run_scores(
    model: TaskModel, runs: Sequence[Run], goals: Sequence[FloatArray | None] | None = None
) -> list[float]:
    """Each run's score as a multiple of the model's fitted thresholds (scale 1). ``goals``: the
    goal (3,) (m) of each recording (None: the model's); an execution log needs none."""
    if goals is not None and len(goals) != len(runs):
        raise ConfigError(f"{len(runs)} run(s) and {len(goals)} goal(s): give one goal per run")
    scale = float(model.detector.threshold_scale)
    out = []
    for i, run in enumerate(runs):
        if isinstance(run, ExecutionLog):
            out.append(_log_score(model, run, f"run {i}") * scale)
            continue
        res = model.classify(run, None if goals is None else goals[i])
        out.append(model.detector.run_score(res.distance, res.threshold, model.detector_input_of(run))
                   * scale)  # fmt: skip
    return out


def calibrate(
    model: TaskModel,
    runs: Sequence[Run],
    *,
    alpha: float,
    goals: Sequence[FloatArray | None] | None = None,
    names: Sequence[str] | None = None,
    lower: bool = False,
) -> TaskModel:
    """The model with every failure threshold scaled so that a new successful run is flagged
    with probability at most ``alpha`` (split conformal, over ``runs``: successes it was not
    fitted on). The scale is the runs' conformal quantile, but not below 1 unless ``lower``: a
    higher threshold keeps the guarantee, and successes alone are no evidence that a lower one
    still flags the failures. The result carries its
    :class:`~tadmp.core.calibration.Calibration` (``model.calibration``); an earlier calibration
    is replaced, not compounded. Too few runs for ``alpha`` is a
    :class:`~tadmp.errors.ConfigError` with the smallest ``alpha`` they allow."""
    if not runs:
        raise ConfigError("calibration needs at least one successful run")
    labels = [getattr(r, "source", None) or f"run {i}" for i, r in enumerate(runs)]
    if names is not None:
        labels = [str(n) for n in names]
    return calibrated_from_scores(model, run_scores(model, runs, goals), alpha=alpha,
                                  runs=labels, lower=lower)  # fmt: skip


def calibrated_from_scores(
    model: TaskModel,
    scores: Sequence[float],
    *,
    alpha: float,
    runs: Sequence[str],
    lower: bool = False,
) -> TaskModel:
    """The model calibrated on its successful runs' ``scores`` (:func:`run_scores`, one per run,
    named by ``runs``), as :func:`calibrate` does."""
    quantile, scale = threshold_scale(scores, alpha, lower=lower)
    cal = Calibration(alpha=float(alpha), n=len(scores), quantile=quantile, scale=scale,
                      scores=tuple(scores), runs=tuple(runs), lowered=bool(lower))  # fmt: skip
    detector = model.detector.with_params(threshold_scale=scale)
    info = {**model.info, "thresholds": dict(zip(model.stage_names, map(float, detector.thresholds_),
                                                 strict=True))}  # fmt: skip
    return dataclasses.replace(model, detector=detector, calibration=cal, info=info)
