"""Calibration in simulation: does the stated false-alarm rate hold, and what does a zero rate cost?

For each of ``--demos`` simulated demonstrations (teleoperation seeds 0, 1, ...; models learnt
as ``tadmp evaluate`` learns them) the script runs ``--n`` nominal executions without recovery
(drawn as ``tadmp evaluate``'s calibration runs are: a grasp offset under 0.3 mm, friction and
sensor noise over their ranges, other seeds) and ``--jams`` executions that jam (a grasp offset of
2-8 mm, no recovery). Each nominal run's score is taken from its logged online distance and
threshold (:meth:`FailureDetector.run_score <tadmp.core.anomaly.FailureDetector.run_score>`):
the run false-alarms at a threshold scale ``c`` exactly when its score exceeds ``c``.

1. **The alpha check.** The nominal runs are exchangeable (independent draws of one scene), so
   split conformal calibration promises a per-run false-alarm rate of at most ``alpha`` on new
   runs. Disjoint blocks of ``n_cal`` calibration and ``n_cal`` test runs (independent, so the
   pooled test count is binomial) give the measured rate with its Clopper-Pearson 95 % interval;
   5000 random splits of all runs give its expectation. Both with the product's rule (the scale
   never below 1) and with the bare quantile.
2. **The cost of a zero rate.** For threshold scales 1 to 30 (and the largest nominal score): the
   nominal runs flagged and the jams' median detection delay after the demonstrated insertion's
   start (the evaluation's latency).
3. **Why.** The nominal runs that score over 1 beside the jams: peak force, and how long the force
   stayed over the margin; and how long the jams take, from the margin, to reach that peak.

Run: python benchmarks/calibration_sim.py [--demos 3] [--n 100] [--jams 20] [--jobs 2]
                                          [--out tadmp-calibration-sim] [--json FILE.json]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.core.anomaly import run_length
from tadmp.core.calibration import conformal_scale, threshold_scale
from tadmp.eval.plan import nominal_draw
from tadmp.eval.stats import clopper_pearson
from tadmp.eval.trials import TrialSpec, load_arrays, run_all, trial
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

SCALES = (1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 15.0, 20.0, 30.0)
CHECKS = ((10, 0.1), (4, 0.2), (19, 0.05))  # (calibration runs, alpha)
OFFSETS_MM = (2.0, 3.0, 4.0, 6.0, 8.0)


def nominal_specs(n: int) -> list[TrialSpec]:
    """Nominal runs without recovery, drawn as the evaluation's calibration runs, other seeds."""
    out = []
    for i in range(n):
        out.append(trial("nominal", f"run{i:03d}", seed=9000 + i, recovery=False, keep_arrays=True,
                         **nominal_draw(np.random.default_rng(7000 + i))))  # fmt: skip
    return out


def jam_specs(n: int) -> list[TrialSpec]:
    """Runs with a grasp offset of 2-8 mm, without recovery (most jam)."""
    out = []
    for i in range(n):
        off = OFFSETS_MM[i % len(OFFSETS_MM)]
        d = 360.0 * (i // len(OFFSETS_MM)) / max(1, math.ceil(n / len(OFFSETS_MM)))
        out.append(trial("jam", f"off{off:.0f}_dir{d:.0f}", offset_mm=off, direction_deg=d,
                         seed=11 + i, recovery=False, keep_arrays=True))  # fmt: skip
    return out


def alpha_check(scores: np.ndarray, n_cal: int, alpha: float, seed: int) -> dict[str, Any]:
    """The false-alarm rate of scales calibrated on ``n_cal`` runs, measured on others."""
    rng = np.random.default_rng(seed)
    order = rng.permutation(scores.size)
    blocks = scores.size // (2 * n_cal)
    fa = {"floor_1": 0, "bare": 0}
    for b in range(blocks):
        idx = order[2 * n_cal * b : 2 * n_cal * (b + 1)]
        cal, test = scores[idx[:n_cal]], scores[idx[n_cal:]]
        fa["floor_1"] += int(np.sum(test > threshold_scale(cal, alpha)[1]))
        fa["bare"] += int(np.sum(test > conformal_scale(cal, alpha)))
    n_test = blocks * n_cal
    exp = {"floor_1": [], "bare": []}
    for _ in range(5000):
        p = rng.permutation(scores.size)
        cal, test = scores[p[:n_cal]], scores[p[n_cal:]]
        exp["floor_1"].append(float(np.mean(test > threshold_scale(cal, alpha)[1])))
        exp["bare"].append(float(np.mean(test > conformal_scale(cal, alpha))))
    return {"n_cal": n_cal, "alpha": alpha, "blocks": blocks, "n_test": n_test,
            **{rule: {"false_alarms": fa[rule], "rate": fa[rule] / max(1, n_test),
                      "ci95": clopper_pearson(fa[rule], n_test),
                      "expected_rate_random_splits": float(np.mean(exp[rule]))}
               for rule in fa}}  # fmt: skip


def jam_delays(model: TaskModel, jams: list[dict[str, np.ndarray]], scales: list[float]) -> dict[str, Any]:
    """Per scale: jams flagged and the median delay after the demonstrated insertion's start."""
    ins = model.stage_names.index("insertion")
    onset = float(model.stage_starts[ins])
    out = {}
    for c in scales:
        det = model.detector.with_params(threshold_scale=float(c))
        lat = []
        for a in jams:
            f = det.is_failure(a["force"], a["stage"].astype(int))
            if f.any():
                lat.append(float(a["t"][np.argmax(f)] - a["t"][0]) - onset)
        out[f"{c:g}"] = {"flagged": len(lat), "of": len(jams),
                         "median_delay_s": float(np.median(lat)) if lat else math.nan}  # fmt: skip
    return out


def stuck(model: TaskModel, a: dict[str, np.ndarray]) -> dict[str, float]:
    """Peak |F| (N) and the longest time (s) the force stayed over the margin's |F|."""
    F = np.linalg.norm(a["force"], axis=1)
    over = F > model.detector.min_failure_force_n_
    dt = float(np.median(np.diff(a["t"])))
    return {"peak_force_n": float(F.max()), "over_margin_s": float(run_length(over).max()) * dt}


def time_to_force(a: dict[str, np.ndarray], start_n: float, level_n: float) -> float:
    """Seconds from the force first exceeding ``start_n`` to it first exceeding ``level_n``."""
    F = np.linalg.norm(a["force"], axis=1)
    if not (F > level_n).any() or not (F > start_n).any():
        return math.nan
    return float(a["t"][np.argmax(F > level_n)] - a["t"][np.argmax(F > start_n)])


def one_demo(seed: int, args: argparse.Namespace) -> dict[str, Any]:
    scene = SceneParams()
    out_dir = args.out / f"demo{seed}"
    out_dir.mkdir(parents=True, exist_ok=True)
    model_path = out_dir / "model.npz"
    model = TaskModel.learn(teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness))
    model.save(model_path)
    digest = hashlib.sha256(model_path.read_bytes()).hexdigest()[:12]
    nominal, jams = nominal_specs(args.n), jam_specs(args.jams)
    trials_dir = out_dir / "trials" / digest
    results = run_all(model_path, nominal + jams, trials_dir, jobs=args.jobs)
    det = model.detector
    bare = det.with_params(force_margin=None)  # the same distance without the force margin
    scores, scores_bare, success, rows = [], [], [], []
    for s in nominal:
        a = load_arrays(trials_dir, s)
        score = det.run_score(a["distance"].ravel(), a["threshold"].ravel(), a["force"])
        scores.append(score)
        scores_bare.append(bare.run_score(*bare.evaluate(a["force"], a["stage"].astype(int)), a["force"]))
        ok = bool(results[s.key]["summary"]["success"])
        success.append(ok)
        if score > 1.0:
            rows.append({"run": s.name, "score": score, "success": ok,
                         "friction": s.case.friction, **stuck(model, a)})  # fmt: skip
    jam_arrays = [load_arrays(trials_dir, s) for s in jams if not results[s.key]["summary"]["success"]]
    top = max(scores)
    scales = sorted({*SCALES, top * 1.0001})
    delays = jam_delays(model, jam_arrays, scales)
    peak = max((r["peak_force_n"] for r in rows), default=math.nan)
    margin_n = det.min_failure_force_n_
    return {
        "seed": seed,
        "n_nominal": len(scores),
        "nominal_successes": int(sum(success)),
        "n_jams": len(jam_arrays),
        "scores": scores,
        "scores_without_margin": scores_bare,
        "over_1": rows,
        "tradeoff": [
            {"scale": c, "nominal_flagged": int(sum(v > c for v in scores)), **delays[f"{c:g}"]}
            for c in scales
        ],
        "margin_force_n": margin_n,
        "jam_time_margin_to_peak_s": [time_to_force(a, margin_n, peak) for a in jam_arrays]
        if rows else [],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", type=int, default=3)
    ap.add_argument("--n", type=int, default=100, help="nominal runs per demonstration")
    ap.add_argument("--jams", type=int, default=20, help="jamming runs per demonstration")
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--out", type=Path, default=Path("tadmp-calibration-sim"))
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()
    t0 = time.perf_counter()
    demos = [one_demo(seed, args) for seed in range(args.demos)]
    # scores are comparable across demonstrations (multiples of each model's own thresholds), but
    # exchangeable only within one: the check runs per demonstration and pools the counts
    checks = []
    for n_cal, alpha in CHECKS:
        if args.n < 2 * n_cal:
            continue  # too few runs for one block of calibration and test runs
        per = [alpha_check(np.asarray(d["scores"]), n_cal, alpha, seed=d["seed"]) for d in demos]
        pooled = {"n_cal": n_cal, "alpha": alpha, "n_test": sum(p["n_test"] for p in per)}
        for rule in ("floor_1", "bare"):
            k = sum(p[rule]["false_alarms"] for p in per)
            pooled[rule] = {"false_alarms": k, "rate": k / max(1, pooled["n_test"]),
                            "ci95": clopper_pearson(k, pooled["n_test"]),
                            "expected_rate_random_splits":
                                float(np.mean([p[rule]["expected_rate_random_splits"] for p in per]))}  # fmt: skip
        checks.append({"pooled": pooled, "per_demo": per})
    n_all = sum(d["n_nominal"] for d in demos)
    fa1 = sum(sum(v > 1.0 for v in d["scores"]) for d in demos)
    fa0 = sum(sum(v > 1.0 for v in d["scores_without_margin"]) for d in demos)
    report = {"demos": args.demos, "n_per_demo": args.n, "jams_per_demo": args.jams,
              "uncalibrated": {"false_alarms": int(fa1), "n": n_all, "ci95": clopper_pearson(int(fa1), n_all)},
              "uncalibrated_without_margin": {"false_alarms": int(fa0), "n": n_all,
                                              "ci95": clopper_pearson(int(fa0), n_all)},
              "alpha_checks": checks, "per_demo": demos,
              "wall_s": round(time.perf_counter() - t0, 1)}  # fmt: skip
    text = json.dumps(report, indent=1)
    for path in [args.out / "calibration_sim.json", *([args.json] if args.json else [])]:
        with atomic_write(path, "w") as fh:
            fh.write(text + "\n")
    print(f"uncalibrated: {fa1}/{n_all} nominal runs flagged ({fa0} without the force margin)")
    for c in checks:
        p = c["pooled"]
        print(f"n_cal {p['n_cal']:2d} alpha {p['alpha']:.2f}: "
              + "; ".join(f"{r}: {p[r]['false_alarms']}/{p['n_test']} ({p[r]['ci95'][0]:.3f}-"
                          f"{p[r]['ci95'][1]:.3f}), random splits {p[r]['expected_rate_random_splits']:.3f}"
                          for r in ("floor_1", "bare")))  # fmt: skip
    for d in demos:
        print(f"demo {d['seed']}: " + ", ".join(f"x{t['scale']:.3g}: {t['nominal_flagged']} FA, "
                                                f"{t['flagged']}/{t['of']} jams, {t['median_delay_s']:.2f} s"
                                                for t in d["tradeoff"]))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
