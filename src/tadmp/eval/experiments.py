"""``tadmp evaluate``: the paper's evidence regenerated in simulation, with statistics and baselines.

Sections (each a part of ``report.md`` and a key of ``metrics.json``): demonstration, stage
classification across trials, stage intervals, goal generalisation, failure detection, recovery,
and a summary against the paper's numbers.
"""

# mypy: disable-error-code="no-untyped-def"

from __future__ import annotations

import hashlib
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.config import LEARN
from tadmp.core.anomaly import FailureDetector
from tadmp.core.features import stage_features
from tadmp.core.segments import accuracy, monotone_intervals, transition_errors
from tadmp.data.demonstration import Demonstration
from tadmp.errors import ConfigError
from tadmp.eval.baselines import PHASED, fit_baselines
from tadmp.eval.calibration import CALIBRATED, calibrated, calibration_alpha
from tadmp.eval.detection import Detector, compare, variant_metrics
from tadmp.eval.detectors import fit_detectors, run_of
from tadmp.eval.failures import NO_SEARCH, failure_section
from tadmp.eval.names import DETECTORS, LABELS, TADMP_DETECTOR, WATCH_DETECTOR
from tadmp.eval.plan import build_specs
from tadmp.eval.stats import summarise, wilson
from tadmp.eval.summary import paper_summary
from tadmp.eval.trials import Batch, TrialRunner, TrialSpec, load_arrays
from tadmp.model import TaskModel
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

__all__ = [
    "DEFAULT_DEMOS",
    "DETECTORS",
    "build_specs",
    "evaluate",
    "model_file",
]  # build_specs: tadmp.eval.plan


def _by(
    results: dict[str, dict[str, Any]], specs: list[TrialSpec], experiment: str, prefix: str = ""
):
    return [
        (s, results[s.key])
        for s in specs
        if s.experiment == experiment and s.name.startswith(prefix)
    ]


# ------------------------------------------------------------------ sections
def _classification(
    model: TaskModel, demo: Demonstration, out: Path, specs, results
) -> dict[str, Any]:
    predictors = fit_baselines(demo)
    per: dict[str, list[float]] = {name: [] for name in predictors}
    trans_err: list[np.ndarray] = []
    rows = []
    changes: dict[str, list[int]] = {"online": [], "per_sample": []}
    for s, _rec in _by(results, specs, "classification"):
        a = load_arrays(out, s)
        changes["online"].append(int(np.count_nonzero(np.diff(a["stage"].astype(int)))))
        X = stage_features(a["position"], a["force"], a["velocity"], model.goal)
        true = a["gt_stage"].astype(int)
        dt = float(np.median(np.diff(a["t"])))
        row = {
            "trial": s.name,
            "noise_n": s.case.noise_n,
            "friction": s.case.friction,
            "offset_mm": s.case.offset_mm,
        }
        for name, pred_fn in predictors.items():
            pred = pred_fn(X, dt)
            acc = accuracy(true, pred)
            per[name].append(acc)
            row[name] = acc
            if name == "qda_paper":
                trans_err.append(transition_errors(a["t"], true, pred, len(model.stage_names)))
            if name == PHASED:
                changes["per_sample"].append(int(np.count_nonzero(np.diff(pred))))
        rows.append(row)
    errs = np.array(trans_err)
    boundaries = len(model.stage_names) - 1
    return {
        "trials": rows,
        # the sensed stage (the log's, sequenced) and the model's classifier per sample
        "stage_changes": {
            **{
                k: {
                    "values": v,
                    "median": float(np.median(v)) if v else None,
                    "max": max(v) if v else None,
                }
                for k, v in changes.items()
            },
            "boundaries": boundaries,
            "runs_one_per_boundary": sum(c <= boundaries for c in changes["online"]),
            "n": len(changes["online"]),
        },
        "accuracy": {name: summarise(np.array(v)) for name, v in per.items()},
        "transition_error_s": {
            f"{model.stage_names[j]}->{model.stage_names[j + 1]}": {
                "median_abs": float(np.nanmedian(np.abs(errs[:, j]))),
                "max_abs": float(np.nanmax(np.abs(errs[:, j]))),
            }
            for j in range(errs.shape[1])
        },
    }


def _intervals(model: TaskModel, out: Path, specs, results) -> dict[str, Any]:
    s, _ = _by(results, specs, "classification")[0]
    a = load_arrays(out, s)
    names = model.stage_names
    X = stage_features(a["position"], a["force"], a["velocity"], model.goal)
    pred = model.classifier.predict(X)
    true = a["gt_stage"].astype(int)
    t = a["t"] - a["t"][0]
    fmt = lambda ivs: {iv.name: [round(iv.start, 2), round(iv.end, 2)] for iv in ivs}
    return {
        "trial": s.name,
        "true_s": fmt(monotone_intervals(t, true, names)),
        "predicted_s": fmt(monotone_intervals(t, pred, names)),
        "accuracy": accuracy(true, pred),
    }


def _goals(model: TaskModel, out: Path, specs, results, nominal_acc: float) -> dict[str, Any]:
    rows = []
    for s, rec in _by(results, specs, "goal"):
        summ = rec["summary"]
        rows.append({"goal_mm": list(s.case.goal_mm or ()), "success": summ["success"],
                     "stage_accuracy": summ["stage_accuracy"],
                     "failure_detected": summ["failure_detected"]})  # fmt: skip
    accs = np.array([r["stage_accuracy"] for r in rows])
    return {
        "runs": rows,
        "nominal_accuracy_mean": nominal_acc,
        "success_rate": float(np.mean([r["success"] for r in rows])),
        "accuracy": summarise(accs),
    }


def _detection(
    model: TaskModel, demo: Demonstration, detectors: list[Detector], out: Path, specs, results
) -> dict[str, Any]:
    """Offline on the logged force and predicted stage: nominal runs (false alarms) and
    no-recovery misaligned runs (detections), for several detector settings."""
    labels = demo.require_labels()
    variants: dict[str, dict[str, Any]] = {
        "paper": dict(transition_tolerant=False, persistence=1, force_margin=None),
        "tolerant_1": dict(persistence=1, force_margin=None),
        "tolerant_10": dict(persistence=10, force_margin=None),
        "pooled_10": dict(statistics="pooled", persistence=10, force_margin=None),
        "tolerant_50": dict(persistence=50, force_margin=None),
        TADMP_DETECTOR: dict(persistence=LEARN.persistence, force_margin=LEARN.force_margin),
    }
    ins = model.stage_names.index("insertion") if "insertion" in model.stage_names else -1
    jam_onset = float(model.stage_starts[ins])
    nominal = [load_arrays(out, s) for s, _ in _by(results, specs, "classification")]
    runs = [(s, r, load_arrays(out, s)) for s, r in _by(results, specs, "recovery", "norecovery")]
    runs = [(s, r, a) for s, r, a in runs if s.case.offset_mm >= 1.5]
    # without recovery, a misaligned run that still went in did not jam: flagging it is not a hit
    jams = [(s, a) for s, r, a in runs if not r["summary"]["success"]]
    went_in = [a for _s, r, a in runs if r["summary"]["success"]]
    res: dict[str, Any] = {"jam_onset_s": jam_onset, "variants": {}, "n_sigma_sweep": []}

    def flags(det: FailureDetector, a: dict[str, np.ndarray]) -> np.ndarray:
        return det.is_failure(a["force"], a["stage"].astype(int))

    base: dict[str, Any] = {**model.detector.get_params()}
    fitted = {}
    for name, kw in variants.items():
        det = FailureDetector(**{**base, **kw}).fit(demo.force, labels, len(model.stage_names))
        fitted[name] = det
        res["variants"][name] = variant_metrics(det, nominal, [a for _s, a in jams], went_in,
                                                jam_onset)  # fmt: skip
    calibration = [load_arrays(out, s) for s, _ in _by(results, specs, "calibration")]
    if calibration:
        res["calibration"] = {}
        for name, of in CALIBRATED.items():
            det, record = calibrated(fitted[of], calibration, calibration_alpha(len(calibration)))
            res["calibration"][name] = record
            res["variants"][name] = variant_metrics(det, nominal, [a for _s, a in jams], went_in,
                                                    jam_onset)  # fmt: skip
    for n_sigma in (3, 4, 5, 6, 7, 8, 10):
        det = FailureDetector(**{**base, "n_sigma": float(n_sigma)}).fit(
            demo.force, labels, len(model.stage_names)
        )
        fa = [bool(flags(det, a).any()) for a in nominal]
        hit = [bool(flags(det, a).any()) for _s, a in jams]
        res["n_sigma_sweep"].append({"n_sigma": n_sigma, "false_alarm_rate": float(np.mean(fa)) if fa else math.nan,
                                     "detection_rate": float(np.mean(hit)) if hit else math.nan})  # fmt: skip
    yaw_jams = [a for s, r in _by(results, specs, "rotational", "norecovery")
                if s.case.yaw_deg != 0.0 and not r["summary"]["success"]
                for a in [load_arrays(out, s)]]  # fmt: skip
    res.update(_baselines(model, detectors, nominal, {"lateral offset": [a for _s, a in jams],
                                                      "grasp yaw": yaw_jams}, jam_onset))  # fmt: skip
    return res


def _baselines(
    model: TaskModel,
    detectors: list[Detector],
    nominal: list[dict[str, np.ndarray]],
    failures: dict[str, list[dict[str, np.ndarray]]],
    onset_s: float,
) -> dict[str, Any]:
    """ROC, delays and false alarms of ``detectors`` (:func:`fit_detectors`) on the logged runs."""
    run = run_of(model)
    return compare(detectors, [run(a, None) for a in nominal],
                   {c: [run(a, onset_s) for a in rs] for c, rs in failures.items()})  # fmt: skip


def _recovery(specs, results) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for mode in ("paper", "norecovery", "constant", "auto"):
        per: dict[float, list[dict[str, Any]]] = {}
        for s, rec in _by(results, specs, "recovery", mode + "_"):
            per.setdefault(s.case.offset_mm, []).append(rec["summary"])
        rows = []
        for off in sorted(per):
            runs = per[off]
            ok = sum(r["success"] for r in runs)
            rec_t = [r["recovery"]["duration_s"] for r in runs if r["recovery"]["succeeded"]]
            rows.append({
                "offset_mm": off, "runs": len(runs), "success_rate": ok / len(runs),
                "success_ci95": list(wilson(ok, len(runs))),
                "recovery_time_s_median": float(np.median(rec_t)) if rec_t else None,
                "final_depth_mm_median": float(np.median([r["final_depth_mm"] for r in runs])),
                "max_force_n_max": float(np.max([r["max_force_n"] for r in runs])),
                "abort_reasons": sorted({r["abort_reason"] for r in runs if r["abort_reason"]}),
            })  # fmt: skip
        out[mode] = rows
    full = [r["offset_mm"] for r in out["paper"] if r["success_rate"] == 1.0]
    # the largest offset up to which every run of every smaller offset succeeded
    limit = 0.0
    for r in out["paper"]:
        if r["success_rate"] < 1.0:
            break
        limit = r["offset_mm"]
    out["all_succeed_up_to_mm"] = limit
    out["offsets_all_succeeded"] = full
    return out


def _rotational(specs, results) -> dict[str, Any]:
    """Success with the default rule (``auto``), without recovery and with the paper's spiral,
    per grasp yaw and per lateral offset; recovery times; how the failures ended."""
    runs: dict[str, list[tuple[TrialSpec, dict[str, Any]]]] = {}
    for s, rec in _by(results, specs, "rotational"):
        runs.setdefault(s.name.split("_", 1)[0], []).append((s, rec["summary"]))

    def table(mode: str, key: str) -> list[dict[str, Any]]:
        per: dict[float, list[dict[str, Any]]] = {}
        for s, summ in runs.get(mode, []):
            per.setdefault(getattr(s.case, key), []).append(summ)
        rows = []
        for value in sorted(per):
            rs = per[value]
            ok = sum(r["success"] for r in rs)
            t = [r["recovery"]["duration_s"] for r in rs if r["recovery"]["succeeded"]]
            rows.append({key: value, "runs": len(rs), "success_rate": ok / len(rs),
                         "success_ci95": list(wilson(ok, len(rs))),
                         "recovery_time_s_median": float(np.median(t)) if t else None,
                         "recovery_time_s_max": float(np.max(t)) if t else None,
                         "abort_reasons": sorted({r["abort_reason"] for r in rs
                                                  if r["abort_reason"]})})  # fmt: skip
        return rows

    # the cases that went in without recovery: a flag there found a contact that was abnormal
    # (a grasp yaw within the clearance scrapes) but no jam
    went_in = {s.name.split("_", 1)[1] for s, r in runs.get("norecovery", []) if r["success"]}

    def flagged_went_in(mode: str) -> int:
        return sum(1 for s, r in runs.get(mode, [])
                   if s.name.split("_", 1)[1] in went_in and r["failure_detected"])  # fmt: skip

    out: dict[str, Any] = {}
    for mode in ("auto", "norecovery", "spiral"):
        rs = [summ for _s, summ in runs.get(mode, [])]
        if not rs:
            continue
        ok = sum(r["success"] for r in rs)
        t = [r["recovery"]["duration_s"] for r in rs if r["recovery"]["succeeded"]]
        out[mode] = {
            "runs": len(rs), "success_rate": ok / len(rs), "success_ci95": list(wilson(ok, len(rs))),
            "recovery_time_s_median": float(np.median(t)) if t else None,
            "recovery_time_s_max": float(np.max(t)) if t else None,
            "nominal_flagged": sum(1 for s, r in runs[mode] if r["failure_detected"]
                                   and s.case.offset_mm == 0 and s.case.yaw_deg == 0),
            "n_nominal": sum(1 for s, _r in runs[mode] if s.case.offset_mm == 0 and s.case.yaw_deg == 0),
            "flagged_went_in": flagged_went_in(mode),
            "n_went_in": len(went_in),
            "by_yaw": table(mode, "yaw_deg"), "by_offset": table(mode, "offset_mm"),
            "failures": [{"yaw_deg": s.case.yaw_deg, "offset_mm": s.case.offset_mm,
                          "direction_deg": s.case.direction_deg, "abort_reason": r["abort_reason"],
                          "message": r["message"]}
                         for s, r in runs[mode] if not r["success"]],
        }  # fmt: skip
    return out


# ------------------------------------------------------------------ driver
DEFAULT_DEMOS = {"full": 5, "quick": 2}
"""Demonstrations ``evaluate`` runs its experiments on by default (simulated seeds 0, 1, ...)."""


def model_file(out_dir: Path, seed: int) -> Path:
    """Where ``evaluate`` saves the model of teleoperation seed ``seed`` in ``out_dir``."""
    return out_dir / ("model.npz" if seed == 0 else f"model_demo{seed}.npz")


def _prepare_demo(
    out_dir: Path, seed: int, *, quick: bool, seeds: int, force_margin: float | None
) -> tuple[Demonstration, TaskModel, Batch]:
    """The demonstration of teleoperation seed ``seed``, its model (saved) and its trials.

    Learnt here, not in the pool: the fit's linear algebra rounds its last bits by the number of
    BLAS threads (a Ray task has one), and the model's bytes key its trials."""
    scene = SceneParams()
    demo = teleop_demonstration(seed, scene)
    model_path = model_file(out_dir, seed)
    model = TaskModel.learn(demo, stiffness=np.array(scene.stiffness), force_margin=force_margin)
    model.save(model_path)
    # trials are kept per model: a changed model never mixes with results of an older one
    digest = hashlib.sha256(model_path.read_bytes()).hexdigest()[:12]
    return demo, model, Batch(model_path, build_specs(quick, seeds), out_dir / "trials" / digest)


def _analyse_demo(
    seed: int,
    quick: bool,
    demo: Demonstration,
    model: TaskModel,
    batch: Batch,
    results: dict[str, dict[str, Any]],
) -> dict[str, Any]:
    """Every experiment's metrics for one demonstration, from its trials' results."""
    specs, trials_dir = list(batch.specs), batch.out_dir
    metrics: dict[str, Any] = {"quick": quick, "n_trials": len(specs),
                               "model_sha256_12": trials_dir.name}  # fmt: skip
    metrics["demonstration"] = {
        "seed": seed,
        "duration_s": demo.duration,
        "intervals_s": {
            iv.name: [round(iv.start, 2), round(iv.end, 2)] for iv in demo.stage_intervals()
        },
    }
    metrics["classification"] = _classification(model, demo, trials_dir, specs, results)
    metrics["intervals"] = _intervals(model, trials_dir, specs, results)
    qda_mean = metrics["classification"]["accuracy"][PHASED]["mean"]
    metrics["goals"] = _goals(model, trials_dir, specs, results, qda_mean)
    detectors = fit_detectors(model, demo)  # once: section 5's comparison and section 9's
    metrics["detection"] = _detection(model, demo, detectors, trials_dir, specs, results)
    metrics["recovery"] = _recovery(specs, results)
    metrics["rotational"] = _rotational(specs, results)
    nominal = [run_of(model)(load_arrays(trials_dir, s), None)
               for s, _r in _by(results, specs, "classification")]  # fmt: skip
    metrics["failures"] = failure_section(model, detectors, nominal, specs, results,
                                          trials_dir, run_of(model))  # fmt: skip
    return metrics


def _headline(m: dict[str, Any]) -> dict[str, Any]:
    """One demonstration's headline numbers (``metrics.json``: ``demonstrations[i].metrics``)."""
    acc = m["classification"]["accuracy"]
    det = m["detection"]["variants"].get(TADMP_DETECTOR)
    three = next((r for r in m["recovery"]["paper"] if r["offset_mm"] == 3.0), None)
    online = [r["stage_accuracy"] for r in m["goals"]["runs"]]
    out: dict[str, Any] = {
        "stage_accuracy_mean": acc[PHASED]["mean"],  # the model's classifier
        "stage_accuracy_min": acc[PHASED]["min"],
        "stage_accuracy_paper_mean": acc["qda_paper"]["mean"],
        "stage_accuracy_paper_min": acc["qda_paper"]["min"],
        "stage_accuracy_filter_mean": acc["qda_filter"]["mean"],
        "stage_changes_one_per_boundary": m["classification"]["stage_changes"][
            "runs_one_per_boundary"
        ],
        "n_stage_runs": m["classification"]["stage_changes"]["n"],
        "stage_changes_per_sample_median": m["classification"]["stage_changes"]["per_sample"][
            "median"
        ],
        "goal_runs_succeeded": float(np.mean([r["success"] for r in m["goals"]["runs"]])),
        "goal_runs_online_accuracy_min": float(np.min(online)) if online else math.nan,
        "all_succeed_up_to_mm": m["recovery"]["all_succeed_up_to_mm"],
        "success_3mm": three["success_rate"] if three else math.nan,
        "recovery_time_3mm_median_s": three["recovery_time_s_median"] if three else None,
    }
    auto3 = next((r for r in m["recovery"]["auto"] if r["offset_mm"] == 3.0), None)
    if auto3 is not None:
        out["auto_success_3mm"] = auto3["success_rate"]
        out["auto_recovery_time_3mm_median_s"] = auto3["recovery_time_s_median"]
    rot = m.get("rotational", {}).get("auto")
    if rot is not None:
        out["rotational_success"] = rot["success_rate"]
        out["rotational_recovery_time_median_s"] = rot["recovery_time_s_median"]
        out["rotational_recovery_time_max_s"] = rot["recovery_time_s_max"]
    for key in DETECTORS:
        roc = m["detection"].get("roc", {}).get(key)
        if roc is not None:
            out[f"auc_{key}"] = roc["auc"]
            delay = m["detection"]["delay"][key]
            out[f"delay_median_s_{key}"] = delay["default"]["median_s"]
            out[f"nominal_flagged_{key}"] = m["detection"]["false_alarms"][key]["runs_flagged"]
            out[f"failures_detected_{key}"] = delay["default"]["detected"]
            out[f"failures_detected_zero_fa_{key}"] = delay["zero_false_alarms"]["detected"]
    if det is not None:  # the model's detector (force margin as evaluated)
        out.update(false_alarms=round(det["false_alarm_rate"] * det["n_nominal"]),
                   n_nominal=det["n_nominal"],
                   jams_flagged=round(det["detection_rate"] * det["n_jams"]) if det["n_jams"] else 0,
                   n_jams=det["n_jams"])  # fmt: skip
    for key in ("tolerant_10", *CALIBRATED):  # the calibrated detectors and the uncalibrated one
        v = m["detection"]["variants"].get(key)
        if v is not None:
            out[f"false_alarms_{key}"] = round(v["false_alarm_rate"] * v["n_nominal"])
            out[f"jams_flagged_{key}"] = (
                round(v["detection_rate"] * v["n_jams"]) if v["n_jams"] else 0
            )
            out[f"latency_median_s_{key}"] = v["latency_s_median"]
    if det is not None:
        out["latency_median_s_tadmp"] = det["latency_s_median"]
    f = m.get("failures")
    if f:
        classes = f["classes"].values()
        out["failures_right"] = sum(c["right_outcome"] for c in classes)
        out["failures_searched"] = sum(c["search_started"] for name, c in f["classes"].items()
                                       if name in NO_SEARCH)  # fmt: skip
        out["n_failure_runs"] = sum(c["runs"] for c in classes)
        for key in (TADMP_DETECTOR, "force", WATCH_DETECTOR):
            out[f"auc_failures_{key}"] = f["detectors"]["roc"][key]["auc"]
    return out


def _across(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The headline numbers over the demonstrations: mean, min, max and a 95 % interval of the
    mean for each quantity; counts pooled, with a Wilson interval."""
    out: dict[str, Any] = {"n_demonstrations": len(rows)}
    counts = {"false_alarms": "n_nominal", "jams_flagged": "n_jams",
              "failures_right": "n_failure_runs", "failures_searched": "n_failure_runs",
              "stage_changes_one_per_boundary": "n_stage_runs"}  # fmt: skip
    for key in ("tolerant_10", *CALIBRATED):
        counts.update({f"false_alarms_{key}": "n_nominal", f"jams_flagged_{key}": "n_jams"})
    for key in rows[0]:
        if key in counts.values():
            continue
        vals = np.array([np.nan if r.get(key) is None else r[key] for r in rows], dtype=float)
        if key in counts:
            k, n = int(np.nansum(vals)), int(sum(r[counts[key]] for r in rows))
            out[key] = {"count": k, "of": n, "rate": k / n if n else math.nan,
                        "ci95": list(wilson(k, n))}  # fmt: skip
        else:
            out[key] = summarise(vals)
    return out


def evaluate(
    out_dir: Path,
    *,
    quick: bool = False,
    jobs: int | None = None,
    seeds: int = 20,
    demos: int | None = None,
    force_margin: float | None = LEARN.force_margin,
    ray: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Run (or resume) the evaluation into ``out_dir``; write ``report.md``, ``metrics.json``,
    figures; return the metrics. ``force_margin`` goes to the detector of the trained model (see
    :class:`tadmp.core.anomaly.FailureDetector`).

    Every experiment runs on each of ``demos`` simulated demonstrations (teleoperation seeds 0,
    1, ...; default :data:`DEFAULT_DEMOS`), each with its own model. The sections of the report and
    the top level of ``metrics.json`` are demonstration 0's (the paper's protocol: one
    demonstration); ``demonstrations`` lists every one's headline numbers and
    ``across_demonstrations`` sums them up.

    The trials of every demonstration run in one pool: ``jobs`` local processes, or Ray tasks
    when ``ray`` is an address (see :func:`tadmp.eval.cluster.trial_pool`); the results are the
    same either way.
    """
    from tadmp.eval.report import write_figures, write_report

    n_demos = DEFAULT_DEMOS["quick" if quick else "full"] if demos is None else int(demos)
    if n_demos < 1:
        raise ConfigError(f"demos must be at least 1, got {demos}")
    t0 = time.perf_counter()
    out_dir.mkdir(parents=True, exist_ok=True)
    # every demonstration's trials in one pool, and this process's own work between its calls:
    # a demonstration is prepared while the pool runs the trials of those before it, analysed
    # (and demonstration 0's figures drawn) while it runs those after it
    total = n_demos * len(build_specs(quick, seeds))
    prepared: list[tuple[Demonstration, TaskModel, Batch]] = []
    parts: list[dict[str, Any]] = []
    with TrialRunner(jobs=jobs, ray=ray, total=total, progress=progress) as runner:
        for seed in range(n_demos):
            prepared.append(_prepare_demo(out_dir, seed, quick=quick, seeds=seeds,
                                          force_margin=force_margin))  # fmt: skip
            runner.submit(prepared[seed][2])
        for seed in range(n_demos):
            parts.append(_analyse_demo(seed, quick, *prepared[seed], runner.results(seed)))
            if seed == 0:
                demo, model, batch = prepared[0]
                figs = write_figures(out_dir, parts[0], demo, model, list(batch.specs),
                                     batch.out_dir)  # fmt: skip
    per_demo = [{"seed": seed, "model_sha256_12": part["model_sha256_12"],
                 "metrics": _headline(part)} for seed, part in enumerate(parts)]  # fmt: skip
    metrics = parts[0]
    metrics["n_trials"] = total
    metrics["labels"] = dict(LABELS)
    metrics["demonstrations"] = per_demo
    metrics["across_demonstrations"] = _across([d["metrics"] for d in per_demo])
    metrics["summary"] = paper_summary(metrics)
    metrics["wall_time_s"] = time.perf_counter() - t0
    write_report(out_dir, metrics, figs)
    with atomic_write(out_dir / "metrics.json", "w") as fh:
        json.dump(metrics, fh, indent=2, default=float)
    return metrics
