"""Real HIRO trials: tadmp's detector against the paper's rule, a force threshold and an HMM
log-likelihood detector, ROC over each one's threshold.

Leave one out over the successes that show every stage: a model learns from one success (the
paper's protocol, position-controlled: measured positions) and judges the other successes
(nominal) and the failure trials, from 1 s before their first contact on (stage 'rotation').
The stage of each sample is the model's offline prediction. Per fold: each detector's AUC, false
alarms at its default threshold, failures flagged, delays; pooled over the folds: the ROC of the
run scores (every detector's threshold is in units that do not depend on the fold: sigmas, or a
multiple of the demonstration's force).

Phase-normalised (``phase_normalised`` in the output): the same folds on every trial warped in
time onto the fold's demonstration, piecewise-linearly between the first contact (the start of
stage 'rotation') and the start of 'mating', with the approach mapped onto the demonstration's
approach and the time after the last knot at its own speed; resampled at the recording's 200 Hz,
the velocity (estimated from the recorded positions) scaled by the warp's rate. The failures were recorded in 2016 at
other speeds than the successes of 2012 (their contact part lasts 4.4 s against 6.7-9.3 s):
warped, every trial takes the demonstration's time from contact to mating, so that speed
decides nothing.

Run: python benchmarks/detector_roc_hiro.py [--data ../shared/data/hiro] [--figure roc_hiro.png]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from hiro_real_data import DEFAULT_DATA, trials  # noqa: E402

from tadmp import TaskModel  # noqa: E402
from tadmp.core.anomaly import FailureDetector  # noqa: E402
from tadmp.core.features import stage_features  # noqa: E402
from tadmp.data.demonstration import Demonstration  # noqa: E402
from tadmp.data.streams import align_to, tare_force  # noqa: E402
from tadmp.eval.detection import (  # noqa: E402
    Detector,
    ForceThreshold,
    HmmLikelihood,
    Run,
    StageDistance,
    compare,
    roc,
)

NAMES = {"tadmp": "tadmp default", "distance": "tadmp without the force margin",
         "paper": "paper rule", "force": "force threshold", "hmm": "HMM log-likelihood"}  # fmt: skip


def _run(model: TaskModel, d: Demonstration, failure: bool) -> Run:
    X = stage_features(d.position, d.force, d.velocity, d.goal)
    stage = model.classifier.predict(model.features_of(d, d.goal))
    t = d.t - d.t[0]
    onset = float(t[np.argmax(d.require_labels() >= 1)]) if failure else None
    return Run(t, d.force, stage, X, onset)


def _knots(d: Demonstration) -> list[float]:
    """The trial's warp knots (s from its start): its start, the first contact (stage 1's first
    sample) and the start of the last stage, where it has them."""
    labels = d.require_labels()
    t = d.t - d.t[0]
    knots = [0.0]
    for k in (1, len(d.stage_names) - 1):
        hit = np.flatnonzero(labels >= k)
        if hit.size:
            knots.append(float(t[hit[0]]))
    return knots


def phase_normalised(d: Demonstration, ref: Demonstration) -> Demonstration:
    """``d`` warped in time onto ``ref``'s knots (:func:`_knots`; see the module), resampled at
    ``d``'s sample period; its velocity scaled by the warp's rate (the chain rule)."""
    src = _knots(d)
    dst = _knots(ref)[: len(src)]
    t = d.t - d.t[0]
    end = dst[-1] + (float(t[-1]) - src[-1])  # after the last knot at its own speed
    warped = np.interp(t, [*src, float(t[-1])], [*dst, end])
    new_t = np.arange(0.0, end, d.sample_period)
    back = np.interp(new_t, warped, t)  # the source time of each new sample
    def at(y: np.ndarray) -> np.ndarray:
        return align_to(back, t, y)

    rate = np.gradient(back, new_t)[:, None]  # source seconds per warped second
    idx = np.clip(np.searchsorted(t, back, side="right") - 1, 0, t.shape[0] - 1)
    return Demonstration(t=new_t, position=at(d.position), velocity=at(d.velocity) * rate,
                         force=at(d.force), labels=d.require_labels()[idx],
                         stage_names=d.stage_names, goal=d.goal, source=d.source)  # fmt: skip


def fold(demo: Demonstration, nominal: list[Demonstration], failures: list[Demonstration]) -> dict[str, Any]:
    model = TaskModel.learn(demo, measured_positions=True)
    labels = demo.require_labels()
    K = len(model.stage_names)
    base = model.detector.get_params()
    paper = FailureDetector(**{**base, "transition_tolerant": False, "persistence": 1,
                               "force_margin": None}).fit(demo.force, labels, K)  # fmt: skip
    rate = 1.0 / demo.sample_period
    hmm = HmmLikelihood(decimate=max(1, round(rate / 100.0)), name=NAMES["hmm"],
                        phases=model.classifier.phases)  # fmt: skip
    hmm.fit([stage_features(demo.position, demo.force, demo.velocity, demo.goal)], [labels])
    detectors: list[Detector] = [
        StageDistance(NAMES["tadmp"], model.detector),
        StageDistance(NAMES["distance"], model.detector.with_params(force_margin=None)),
        StageDistance(NAMES["paper"], paper),
        ForceThreshold(model.detector.max_force_n_, name=NAMES["force"],
                       persistence=model.detector.persistence),
        hmm,
    ]
    return compare(detectors, [_run(model, d, False) for d in nominal],
                   {"real failure": [_run(model, d, True) for d in failures]})  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--figure", type=Path, default=None, help="write the pooled ROC figure here")
    args = ap.parse_args()
    all_trials = {k: tare_force(v, 0.5) for k, v in trials(args.data).items()}
    succ = sorted(k for k in all_trials if k.startswith("success"))
    fail = [all_trials[k] for k in sorted(all_trials) if k.startswith("failure")]
    full = [k for k in succ if np.all(np.bincount(all_trials[k].labels, minlength=4) >= 30)]
    folds = {}
    warped = {}
    for k in full:
        ref = all_trials[k]
        folds[k] = fold(ref, [all_trials[o] for o in succ if o != k], fail)
        warped[k] = fold(ref, [phase_normalised(all_trials[o], ref) for o in succ if o != k],
                         [phase_normalised(f, ref) for f in fail])  # fmt: skip
    summary, pooled_roc = _summary(folds)
    phase, _ = _summary(warped)
    if args.figure is not None:
        from tadmp.eval.figures import roc_figure

        roc_figure(pooled_roc, args.figure, title="HIRO, pooled over folds:")
    print(json.dumps({"trained_on": full, "n_successes": len(succ), "n_failures": len(fail),
                      "summary": summary, "phase_normalised": phase}, indent=1,
                     default=float))  # fmt: skip


def _summary(folds: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Per detector over the folds: AUCs, false alarms, failures flagged, delays; and the
    pooled ROC of the run scores."""
    summary: dict[str, Any] = {}
    pooled_roc: dict[str, Any] = {}
    for name in NAMES.values():
        neg = [v for f in folds.values() for v in f["scores"][name]["nominal"]]
        pos = [v for f in folds.values() for v in f["scores"][name]["by_cause"]["real failure"]]
        aucs = [f["roc"][name]["auc"] for f in folds.values()]
        fa = [f["false_alarms"][name] for f in folds.values()]
        dl = [f["delay"][name] for f in folds.values()]
        pooled_roc[name] = {**roc(neg, pos), "by_cause": {}}
        summary[name] = {
            "auc_per_fold": [round(a, 3) for a in aucs],
            "auc_pooled": pooled_roc[name]["auc"],
            "false_alarms_default": f"{sum(x['runs_flagged'] for x in fa)}/{sum(x['n_nominal'] for x in fa)}",
            "failures_flagged_default": f"{sum(x['default']['detected'] for x in dl)}/"
                                        f"{sum(x['default']['of'] for x in dl)}",
            "delay_default_s": [v for x in dl for v in x["default"]["values_s"]],
            "failures_flagged_zero_false_alarms": f"{sum(x['zero_false_alarms']['detected'] for x in dl)}/"
                                                  f"{sum(x['zero_false_alarms']['of'] for x in dl)}",
        }  # fmt: skip
    return summary, pooled_roc


if __name__ == "__main__":
    main()
