"""Real HIRO trials: thresholds calibrated on successes (split conformal) against the fitted ones,
with the force margin off and on, beside a plain force threshold.

The protocol of each batch (A: S-02..S-11, B: S-22..S-33, the shared successes): a model learns
from 3 successes of the batch (several demonstrations, position-controlled: measured positions),
is calibrated on the next ``--calibrate`` successes (A: 5, B: 6) at ``--alpha``, and judges the
rest of the batch's successes (every alarm is false) and the failure trials (from 1 s before
their first contact on, as ``detector_roc_hiro.py`` does). ``--splits`` random orders of each
batch (seed 0, 1, ...) give the splits; the first is the batch's own order. Batch B's rotation
stage lasts one sample, so its models learn three stages (the rotation sample joins insertion).

Rates come with Clopper-Pearson 95 % intervals. Over the splits the test trials repeat, so the
pooled counts are judgements, not independent trials; the first split's counts are independent.

Run: python benchmarks/hiro_calibration.py [--data ../shared/data/hiro] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
from hiro_real_data import DEFAULT_DATA, trials  # noqa: E402

from tadmp import TaskModel  # noqa: E402
from tadmp._files import atomic_write  # noqa: E402
from tadmp.core.anomaly import run_length  # noqa: E402
from tadmp.data.demonstration import Demonstration  # noqa: E402
from tadmp.data.streams import tare_force  # noqa: E402
from tadmp.eval.stats import clopper_pearson  # noqa: E402

BATCHES = {"A": [f"success/20121127-HIROSA-S-{i:02d}" for i in range(2, 12)],
           "B": [f"success/20121127-HIROSA-S-{i:02d}" for i in range(22, 34)]}  # fmt: skip
N_FIT = 3
LEAD_S = 1.0  # failures are judged from this long before their first contact on


def three_stages(d: Demonstration) -> Demonstration:
    """Batch B's trials with the one-sample rotation joined to the insertion."""
    names = list(d.stage_names)
    rot = names.index("rotation")
    labels = d.require_labels().copy()
    labels[labels == rot] = rot + 1
    labels[labels > rot] -= 1
    return d.replace(labels=labels, stage_names=tuple(n for n in names if n != "rotation"))


def _judged(model: TaskModel, d: Demonstration, from_s: float = -np.inf) -> bool:
    """Whether the model's detector flags ``d`` (its own goal) at or after ``from_s``."""
    res = model.classify(d.replace(labels=None), d.goal)
    return bool(np.any(res.failure & (res.t >= from_s)))


def _force_threshold(model: TaskModel, d: Demonstration, from_s: float = -np.inf,
                     factor: float = 1.25) -> bool:  # fmt: skip
    """The baseline: |F| over ``factor`` times the demonstrations' largest on ``persistence``
    consecutive samples."""
    f = np.linalg.norm(d.force, axis=1)
    t = d.t - d.t[0]
    over = (f > factor * model.detector.max_force_n_) & (t >= from_s)
    return bool(np.any(run_length(over) >= model.detector.persistence))


def _onset(d: Demonstration) -> float:
    t = d.t - d.t[0]
    return float(t[np.argmax(d.require_labels() >= 1)]) - LEAD_S


def split(batch: list[Demonstration], failures: list[Demonstration], n_cal: int, alpha: float,
          order: np.ndarray) -> dict[str, Any]:  # fmt: skip
    fit = [batch[i] for i in order[:N_FIT]]
    cal = [batch[i] for i in order[N_FIT:N_FIT + n_cal]]
    test = [batch[i] for i in order[N_FIT + n_cal:]]
    onsets = [_onset(d) for d in failures]
    out: dict[str, Any] = {"fit": [d.source for d in fit], "calibrate": [d.source for d in cal],
                           "test": [d.source for d in test], "variants": {}}  # fmt: skip
    for margin in (None, 1.25):
        model = TaskModel.learn(fit, measured_positions=True, force_margin=margin)
        calibrated = model.calibrate(cal, alpha=alpha, goals=[d.goal for d in cal])
        for name, m in (("fitted", model), ("calibrated", calibrated)):
            key = f"{name}, margin {'off' if margin is None else margin}"
            out["variants"][key] = {
                "false_alarms": sum(_judged(m, d) for d in test),
                "failures_flagged": sum(_judged(m, d, s) for d, s in zip(failures, onsets, strict=True)),
                "scale": m.detector.threshold_scale,
            }  # fmt: skip
        out["variants"]["force threshold (1.25 x the largest |F|)"] = {
            "false_alarms": sum(_force_threshold(model, d) for d in test),
            "failures_flagged": sum(_force_threshold(model, d, s)
                                    for d, s in zip(failures, onsets, strict=True)),
            "scale": None,
        }
        out["calibration_scores" + ("" if margin is None else "_margin")] = list(
            calibrated.calibration.scores  # type: ignore[union-attr]
        )
    out["n_test"], out["n_failures"] = len(test), len(failures)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--alpha", type=float, default=0.2)
    ap.add_argument("--splits", type=int, default=10, help="random orders of each batch")
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = ap.parse_args()
    t0 = time.perf_counter()
    all_trials = {k: tare_force(v, 0.5) for k, v in trials(args.data).items()}
    failures = [all_trials[k] for k in sorted(all_trials) if k.startswith("failure")]
    n_cal = {"A": 5, "B": 6}
    result: dict[str, Any] = {"alpha": args.alpha, "n_fit": N_FIT, "n_calibrate": n_cal,
                              "splits": args.splits, "batches": {}}  # fmt: skip
    for b, keys in BATCHES.items():
        batch = [all_trials[k] if b == "A" else three_stages(all_trials[k]) for k in keys]
        rows = []
        for s in range(args.splits):
            order = np.arange(len(batch)) if s == 0 else np.random.default_rng(s).permutation(len(batch))
            rows.append(split(batch, failures, n_cal[b], args.alpha, order))
        result["batches"][b] = rows
    summary: dict[str, Any] = {}
    variants = list(result["batches"]["A"][0]["variants"])
    for v in variants:
        for scope in ("first split", "all splits"):
            rows = [r for rs in result["batches"].values() for r in (rs[:1] if scope == "first split" else rs)]
            fa = sum(r["variants"][v]["false_alarms"] for r in rows)
            n = sum(r["n_test"] for r in rows)
            hit = sum(r["variants"][v]["failures_flagged"] for r in rows)
            nf = sum(r["n_failures"] for r in rows)
            summary.setdefault(v, {})[scope] = {
                "false_alarms": f"{fa}/{n}", "false_alarm_rate": fa / n, "false_alarm_ci95": clopper_pearson(fa, n),
                "failures_flagged": f"{hit}/{nf}", "detection_rate": hit / nf,
                "detection_ci95": clopper_pearson(hit, nf),
            }  # fmt: skip
    result["summary"] = summary
    result["wall_time_s"] = time.perf_counter() - t0
    text = json.dumps(result, indent=1, default=float)
    if args.out is not None:
        with atomic_write(args.out, "w") as fh:
            fh.write(text + "\n")
    print(json.dumps(summary, indent=1, default=float))


if __name__ == "__main__":
    main()
