"""tadmp on a robosuite arm beside tadmp's own scene, on one grid of cases.

``--demos`` simulated teleoperated demonstrations are recorded on ``--robot`` (``scene``: tadmp's
own floating wrist; ``panda`` or ``ur5e``: robosuite's arm under its OSC, in the arm extra's
environment, docs/arms.md). One model per demonstration is learnt, with the stiffness the
demonstrations recorded: from that demonstration alone (``--per-model 1``), or from it and the
next ``--per-model - 1`` ones (in turn, wrapping round), that one the reference (the DMP, the goal,
the stage starts; the classifier and the detector's thresholds from all of them). Each model
runs, with the executor's default rule (``strategy auto``):

- ``--nominal`` nominal executions (a grasp offset under 0.3 mm at any angle, friction 0.8-1.2
  times the default, sensor noise 0.02-0.2 N, each its own seed): success (the peg 95 % of the
  depth in, not aborted), stage accuracy against the ground truth, false alarms (any failure
  flagged);
- a 3 mm grasp offset at 0, 90, 180 and 270 deg, and a grasp yaw of +6 and -6 deg: recovered
  (success after a failure was flagged), the recovery's duration, and whether a search left its
  travel bound (``abort_reason`` ``search_bound``).

With ``--calibrate N``, each model is first calibrated as a user would calibrate theirs on their
own successful runs: ``N`` more nominal executions (other seeds, recovery off, so that a false
alarm leaves the rest of the run as it was), and every failure threshold scaled by the split
conformal quantile of their scores at ``--alpha`` (:func:`tadmp.eval.calibration.calibrated`, as
``tadmp evaluate``'s calibrated detectors; never below 1). The grid then runs on the calibrated
models, and the force threshold beside it is calibrated on the same runs the same way (its margin
scaled by the quantile of each run's highest persistent ``|F|`` over it).

A run that raises stops the script with its exception (none may). Results are kept per
model as ``tadmp evaluate`` keeps its trials (a rerun resumes). The same command on each robot,
each in its own environment, writes one JSON per robot; ``tools/generate_docs.py`` sets them side
by side in docs/arms.md.

Run: python benchmarks/arm_eval.py --robot panda [--demos 3] [--per-model 3] [--nominal 7]
                                   [--calibrate N [--alpha 0.1]]
                                   [--jobs 2] [--out tadmp-arm-eval] [--json FILE.json]
"""

from __future__ import annotations

import argparse
import dataclasses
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
from tadmp.core.calibration import persisted, threshold_scale
from tadmp.data.io import load_demonstration, save_demonstration
from tadmp.eval.calibration import calibrated
from tadmp.eval.detection import ForceThreshold, first_flag
from tadmp.eval.plan import nominal_draw
from tadmp.eval.stats import clopper_pearson
from tadmp.eval.trials import Batch, TrialSpec, load_arrays, run_batches, trial
from tadmp.model.calibrate import calibrated_from_scores

OFFSET_DIRS_DEG = (0.0, 90.0, 180.0, 270.0)
YAWS_DEG = (6.0, -6.0)


def specs(n_nominal: int, robot: str) -> list[TrialSpec]:
    """The grid: nominal runs, then the 3 mm offsets and the 6 deg yaws."""
    out = []
    for i in range(n_nominal):
        out.append(trial("nominal", f"run{i:02d}", seed=8100 + i, strategy="auto", robot=robot,
                         keep_arrays=True,
                         **nominal_draw(np.random.default_rng(8000 + i))))  # fmt: skip
    for k, d in enumerate(OFFSET_DIRS_DEG):
        out.append(trial("offset", f"3mm_{d:.0f}deg", offset_mm=3.0, direction_deg=d, seed=8200 + k,
                         strategy="auto", robot=robot, keep_arrays=True))  # fmt: skip
    for k, y in enumerate(YAWS_DEG):
        out.append(trial("yaw", f"{y:+.0f}deg", yaw_deg=y, seed=8300 + k, strategy="auto",
                         robot=robot, keep_arrays=True))  # fmt: skip
    return out


def calibration_specs(n: int, robot: str) -> list[TrialSpec]:
    """The user's own successful runs: nominal executions on other seeds, recovery off."""
    return [trial("calibration", f"run{i:02d}", seed=8400 + i, strategy="auto", robot=robot,
                  keep_arrays=True, recovery=False,
                  **nominal_draw(np.random.default_rng(8500 + i))) for i in range(n)]  # fmt: skip


def threshold_run_score(arrays: dict[str, np.ndarray], max_force_n: float) -> float:
    """The force threshold's score of a run: the highest ``|F| / max_force_n`` held over its
    persistence, over the threshold (1: at it)."""
    base = ForceThreshold(max_force_n)
    return persisted(base.scores(arrays["force"]), base.persistence) / base.threshold


def calibrate_models(
    models: list[TaskModel],
    found: list[dict[str, Any]],
    folders: list[Path],
    cal: list[TrialSpec],
    max_force_n: list[float],
    alpha: float,
) -> tuple[list[TaskModel], list[float], list[dict[str, Any]]]:
    """Each model calibrated on its own calibration runs that succeeded, the force threshold's
    largest force scaled alike, and the records. A model none of whose runs succeeded stays as it
    was: without a search its replay does not go in, and what it flags are no false alarms."""
    out, forces, records = [], [], []
    for model, results, folder, f_max in zip(models, found, folders, max_force_n, strict=True):
        ok = [spec for spec in cal if results[spec.key]["summary"]["success"]]
        flagged = sum(results[s.key]["summary"]["failure_detected"] for s in cal)
        ends = sorted({results[s.key]["summary"]["abort_reason"] or "done" for s in cal
                       if not results[s.key]["summary"]["success"]})  # fmt: skip
        if not ok:  # the replay does not go in unaided: its flags are no false alarms
            record = {"alpha": alpha, "n": 0, "scores": [], "quantile": math.nan, "scale": 1.0}
            f_scale = 1.0
        else:
            runs = [load_arrays(folder, spec) for spec in ok]
            _, record = calibrated(model.detector, runs, alpha)
            model = calibrated_from_scores(model, record["scores"], alpha=alpha,
                                           runs=[spec.key for spec in ok])  # fmt: skip
            _, f_scale = threshold_scale([threshold_run_score(a, f_max) for a in runs], alpha)
        record.update(runs_succeeded=len(ok), runs=len(cal), force_threshold_scale=f_scale,
                      false_alarms_uncalibrated=flagged, failed_ends=ends)  # fmt: skip
        out.append(model)
        forces.append(f_max * f_scale)
        records.append(record)
    return out, forces, records


def demonstration(robot: str, seed: int) -> Any:
    if robot == "scene":
        from tadmp.sim.teleop import teleop_demonstration

        return teleop_demonstration(seed)
    from tadmp.sim.arm import arm_demonstration

    return arm_demonstration(robot, seed)


def threshold_flag_s(arrays: dict[str, np.ndarray], max_force_n: float) -> float | None:
    """When the force threshold (:class:`ForceThreshold`: |F| over 1.25 times the
    demonstrations' largest on 10 consecutive samples) flags the run's logged force, or None
    (s, from the start). After tadmp's own flag the run is not the one the baseline would have
    made: the table counts the baseline's flags up to tadmp's."""
    base = ForceThreshold(max_force_n)
    i = first_flag(base.scores(arrays["force"]), base.threshold, base.persistence)
    return None if i < 0 else float(arrays["t"][i] - arrays["t"][0])


def row(rec: dict[str, Any], baseline_s: float | None = None) -> dict[str, Any]:
    """What the tables need of one trial's record, and the force threshold's flag time."""
    s = rec["summary"]
    r = s["recovery"]
    return {"success": s["success"], "status": s["status"], "abort_reason": s["abort_reason"],
            "failure_detected": s["failure_detected"], "stage_accuracy": s["stage_accuracy"],
            "recovered": bool(s["success"] and s["failure_detected"] and r["succeeded"]),
            "recovery_s": r["duration_s"], "strategy": r["strategy"],
            "max_force_n": s["max_force_n"], "duration_s": s["duration_s"],
            "final_depth_mm": s["final_depth_mm"], "message": s["message"],
            "grasp_drift": s.get("grasp_drift"),
            "detection_time_s": s["detection_time_s"], "threshold_flag_s": baseline_s}  # fmt: skip


def aggregate(rows: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    nom, hard = rows["nominal"], rows["offset"] + rows["yaw"]
    acc = [r["stage_accuracy"] for r in nom if r["stage_accuracy"] is not None]
    ok = sum(r["success"] for r in nom)
    fa = sum(r["failure_detected"] for r in nom)
    out: dict[str, Any] = {
        "nominal": {"n": len(nom), "success": ok, "success_ci95": clopper_pearson(ok, len(nom)),
                    "false_alarms": fa, "false_alarm_ci95": clopper_pearson(fa, len(nom)),
                    "stage_accuracy_mean": float(np.mean(acc)) if acc else math.nan,
                    "stage_accuracy_min": float(np.min(acc)) if acc else math.nan},
        "search_bound": sum(r["abort_reason"] == "search_bound" for r in hard),
    }  # fmt: skip
    out["force_threshold"] = baseline(rows)
    for name in ("offset", "yaw"):
        rs = rows[name]
        rec = [r for r in rs if r["recovered"]]
        times = [r["recovery_s"] for r in rec]
        out[name] = {"n": len(rs), "recovered": len(rec), "recovered_ci95": clopper_pearson(len(rec), len(rs)),
                     "success": sum(r["success"] for r in rs),
                     "flagged": sum(r["failure_detected"] for r in rs),
                     "median_recovery_s": float(np.median(times)) if times else math.nan,
                     "max_recovery_s": float(np.max(times)) if times else math.nan}  # fmt: skip
    return out


def _first_of_the_two(r: dict[str, Any]) -> str:
    """Who flagged first on a run: ``tadmp``, ``threshold``, ``both`` (the same sample),
    ``tadmp only`` (the threshold had not by then), ``threshold only``, or ``neither``."""
    a, b = r["detection_time_s"] if r["failure_detected"] else None, r["threshold_flag_s"]
    if a is None:
        return "neither" if b is None else "threshold only"
    if b is None or b > a:
        return "tadmp only" if b is None else "tadmp"
    return "both" if b == a else "threshold"


def baseline(rows: dict[str, list[dict[str, Any]]]) -> dict[str, Any]:
    """The force threshold beside tadmp's default on the same runs: per experiment, how many
    runs each flagged first (up to tadmp's flag: after it the run diverged), and the median
    of (threshold - tadmp) flag times where both flagged."""
    out: dict[str, Any] = {}
    for name, rs in rows.items():
        who = [_first_of_the_two(r) for r in rs]
        lead = [r["threshold_flag_s"] - r["detection_time_s"] for r, w in zip(rs, who, strict=True)
                if w in ("tadmp", "threshold", "both")]  # fmt: skip
        out[name] = {w: who.count(w) for w in ("tadmp", "threshold", "both", "tadmp only",
                                               "threshold only", "neither")}  # fmt: skip
        out[name]["threshold_flagged"] = sum(w in ("threshold", "both", "threshold only")
                                             for w in who)  # fmt: skip
        out[name]["median_threshold_minus_tadmp_s"] = float(np.median(lead)) if lead else math.nan
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", choices=("scene", "panda", "ur5e"), default="panda")
    ap.add_argument("--demos", type=int, default=3)
    ap.add_argument(
        "--per-model",
        type=int,
        default=3,
        help="demonstrations each model learns from (its own and the next ones)",
    )
    ap.add_argument("--nominal", type=int, default=7, help="nominal runs per demonstration")
    ap.add_argument(
        "--calibrate",
        type=int,
        default=0,
        metavar="N",
        help="calibrate each model on N nominal runs of its own first (0: not)",
    )
    ap.add_argument("--alpha", type=float, default=0.1, help="the calibration's false-alarm rate")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("tadmp-arm-eval"))
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    t0 = time.perf_counter()
    grid = specs(args.nominal, args.robot)
    if not 1 <= args.per_model <= args.demos:
        ap.error(f"--per-model must be 1 to --demos ({args.demos})")
    recorded = []
    for seed in range(args.demos):  # the slow part on an arm: each recorded once, and kept
        path = args.out / args.robot / "demos" / f"demo{seed}.npz"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            save_demonstration(demonstration(args.robot, seed), path)
        recorded.append(load_demonstration(path))
    batches, demos, max_force_n, models, folders = [], [], [], [], []
    for seed in range(args.demos):
        which = [(seed + j) % args.demos for j in range(args.per_model)]
        folder = args.out / args.robot / f"model{seed}_of{args.per_model}"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / "model.npz"
        if not path.exists():
            model = TaskModel.learn([recorded[i] for i in which])  # the reference's stiffness
            model.save(path)
        model = TaskModel.load(path)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
        demos.append({"seed": seed, "demos": which,
                      "model_sha256_12": digest,
                      "stage_starts_s": [float(v) for v in model.stage_starts],
                      "duration_s": float(model.dmp.duration_)})  # fmt: skip
        batches.append(Batch(path, grid, folder / "trials" / digest))
        max_force_n.append(model.detector.max_force_n_)
        models.append(model)
        folders.append(folder / "trials" / digest)
        print(f"{args.robot} model {seed} (demonstrations {which}): {digest}", flush=True)

    def progress(done: int, total: int) -> None:
        print(f"  {done}/{total} runs ({time.perf_counter() - t0:.0f} s)", flush=True)

    calibration = None
    if args.calibrate:
        cal = calibration_specs(args.calibrate, args.robot)
        found = run_batches([dataclasses.replace(b, specs=cal) for b in batches], jobs=args.jobs,
                            progress=progress)  # fmt: skip
        cal_models, max_force_n, calibration = calibrate_models(models, found, folders, cal,
                                                                max_force_n, args.alpha)  # fmt: skip
        for seed, (b, m) in enumerate(zip(batches, cal_models, strict=True)):
            path = b.model_path.with_name("model_calibrated.npz")
            m.save(path)
            digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
            demos[seed]["calibrated_sha256_12"] = digest
            batches[seed] = Batch(path, grid, b.model_path.parent / "trials_calibrated" / digest)
    results = run_batches(batches, jobs=args.jobs, progress=progress)
    rows: dict[str, list[dict[str, Any]]] = {"nominal": [], "offset": [], "yaw": []}
    per_run = []
    for seed, found in enumerate(results):
        for spec in grid:
            arrays = load_arrays(batches[seed].out_dir, spec)
            r = row(found[spec.key], threshold_flag_s(arrays, max_force_n[seed]))
            rows[spec.experiment].append(r)
            per_run.append({"demo": seed, "key": spec.key, **r})
    out = {"robot": args.robot, "demos": demos, "per_model": args.per_model,
           "calibration": calibration and {"n": args.calibrate, "alpha": args.alpha,
                                           "models": calibration},
           "nominal_per_demo": args.nominal,
           "offset_dirs_deg": list(OFFSET_DIRS_DEG), "yaws_deg": list(YAWS_DEG),
           **aggregate(rows), "runs": per_run,
           "wall_s": round(time.perf_counter() - t0, 1), "jobs": args.jobs}  # fmt: skip
    print(json.dumps({k: v for k, v in out.items() if k != "runs"}, indent=1))
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
