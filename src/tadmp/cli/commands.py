"""The commands that learn, classify, simulate and evaluate: ``train``, ``classify``,
``sim-demo``, ``run``, ``demo``, ``evaluate``, ``tune``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from tadmp.cli.options import (
    atomic,
    bag_topics,
    emit,
    jsonable,
    per_recording_goals,
    sensor_model,
    setting_values,
)
from tadmp.errors import ConfigError


def cmd_train(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from tadmp.config import LEARN, LearnConfig
    from tadmp.data.io import load_demonstration
    from tadmp.model import TaskModel

    recordings, labels = list(args.recording), list(args.labels or [])
    if labels and len(labels) != len(recordings):
        raise ConfigError(f"{len(recordings)} recording(s) and {len(labels)} labels file(s): give "
                          "one labels file per recording, in order (or none: each recording's "
                          "stage column)")  # fmt: skip
    goals = per_recording_goals(args.goal, len(recordings))
    if not 0 <= args.reference < len(recordings):
        raise ConfigError(f"--reference must be 0..{len(recordings) - 1}, got {args.reference}")
    sensor = sensor_model(args)
    demos = [load_demonstration(rec, labels=labels[i] if labels else None, goal=goals[i],
                                topics=bag_topics(args.topic), sensor=sensor, tare_s=args.tare)
             for i, rec in enumerate(recordings)]  # fmt: skip
    demo = demos[args.reference]
    if args.no_stiffness and args.stiffness is not None:
        raise ConfigError("--stiffness and --no-stiffness exclude each other")
    config = LearnConfig(**setting_values(args, LEARN))
    if args.paper_detector:
        config = replace(config, persistence=1, transition_tolerant=False, force_margin=None,
                         sustained_s=None)  # fmt: skip
    model = TaskModel.learn(
        demos,
        config=config,
        reference=args.reference,
        stiffness=args.stiffness,
        measured_positions=args.no_stiffness,
        features=args.features,
        detector_features=args.detector_features,
        hold_out=args.hold_out,
        calibration_alpha=args.calibration_alpha,
    )
    model.save(args.out)
    counts = model.info["samples_per_stage"]
    rmse_mm = [1e3 * v for v in model.info["reproduction_rmse_m"]]
    record = {
        "n_samples": model.info["n_samples"],
        "n_demonstrations": model.info["n_demonstrations"],
        "reference": str(recordings[args.reference]),
        "stages": counts,
        "n_basis": config.n_basis,
        "reproduction_rmse_mm": rmse_mm,
        "thresholds": model.thresholds(),
        "stiffness_n_per_m": model.info["stiffness"],
        "orientation_rmse_deg": model.info.get("orientation_rmse_deg"),
        "features": list(model.features),
        "detector_features": model.detector_features,
        "calibration": None if model.calibration is None else model.calibration.to_json(),
        "stiffness_from": "option" if args.stiffness is not None
        else "recording" if model.info["stiffness"] is not None else None,
        "dmp_learnt_on": model.info["dmp_learnt_on"],
        "model": str(args.out),
    }  # fmt: skip
    if model.info["n_demonstrations"] == 1:
        lines = [f"learnt from {demo.n_samples} samples ({demo.duration:.1f} s) of {recordings[0]}"]
    else:
        lines = [f"learnt from {model.info['n_demonstrations']} demonstrations, {model.info['n_samples']} samples; the "
                 f"DMP from {recordings[args.reference]} ({demo.duration:.1f} s)"]  # fmt: skip
    lines += [f"  stage {name:<12} {n:>8} samples   threshold {model.thresholds()[name]:8.2f}"
              for name, n in counts.items()]  # fmt: skip
    lines.append(f"  DMP with {config.n_basis} basis functions, reproduction RMSE x/y/z = "
                 + " / ".join(f"{v:.3f}" for v in rmse_mm) + " mm")  # fmt: skip
    if record["orientation_rmse_deg"] is not None:
        lines.append(f"  orientation on the same phase, reproduction RMSE "
                     f"{record['orientation_rmse_deg']:.3f} deg (the executor follows it from "
                     "the observed start orientation)")  # fmt: skip
    if record["dmp_learnt_on"] == "command":
        lines.append("  replays the setpoints the demonstration sent its controller")
    if record["stiffness_from"] is not None:
        k = ",".join(f"{v:g}" for v in model.info["stiffness"])
        lines.append(f"  replays the controller's equilibrium, stiffness {k} N/m "
                     f"(from the {record['stiffness_from']})")  # fmt: skip
    if model.calibration is not None:
        c = model.calibration
        lines.append(f"  calibrated on the last {c.n} recording(s) to a false-alarm rate of at most "
                     f"{c.alpha:g}: thresholds x {c.scale:.3f} (quantile {c.quantile:.3f})")  # fmt: skip
    lines.append(f"model written to {args.out}")
    emit(args, record, lines)
    return 0


def cmd_classify(args: argparse.Namespace) -> int:
    from tadmp.data.io import load_demonstration
    from tadmp.model import TaskModel
    from tadmp.model.classify import classify_recording

    model = TaskModel.load(args.model)
    demo = load_demonstration(args.recording, labels=args.labels, topics=bag_topics(args.topic),
                              sensor=sensor_model(args), tare_s=args.tare)  # fmt: skip
    result = classify_recording(model, demo, goal=args.goal)
    record = result.summary()
    if args.out:
        _write_classification(result, args.out)
        record["out"] = str(args.out)
    lines = [f"classified {record['n_samples']} samples of {args.recording}"]
    if record["accuracy"] is not None:
        lines.append(f"  stage accuracy {100 * record['accuracy']:.1f} %")
    for iv in record["intervals"]:
        lines.append(f"  {iv['stage']:<12} {iv['start_s']:8.2f} .. {iv['end_s']:8.2f} s")
    if record["failure_detected"]:
        lines.append(f"  failure detected at {record['first_failure_s']:.2f} s "
                     f"(peak distance {record['max_distance_over_threshold']:.1f} x threshold)")  # fmt: skip
    else:
        lines.append(
            f"  no failure (peak distance {record['max_distance_over_threshold']:.2f} x threshold)"
        )
    emit(args, record, lines)
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    from tadmp.data.io import load_run
    from tadmp.model import TaskModel

    model = TaskModel.load(args.model)
    runs = list(args.run)
    goals = per_recording_goals(args.goal, len(runs))
    loaded = [load_run(r, goal=goals[i], topics=bag_topics(args.topic), sensor=sensor_model(args),
                       tare_s=args.tare) for i, r in enumerate(runs)]  # fmt: skip
    before = model.thresholds()
    cal = model.calibrate(loaded, alpha=args.alpha, names=[str(r) for r in runs], lower=args.lower)
    cal.save(args.out)
    c = cal.calibration
    if c is None:  # pragma: no cover - calibrate always records it
        raise TypeError("a calibrated model without its calibration record")
    rows: list[dict[str, Any]] = [
        {"run": name, "score": score, "flagged_before": score > model.detector.threshold_scale}
            for name, score in zip(c.runs, c.scores, strict=True)]  # fmt: skip
    record: dict[str, Any] = {
        "model": str(args.model), "out": str(args.out), "alpha": c.alpha, "n_runs": c.n,
        "quantile": c.quantile, "scale": c.scale, "lowered": c.lowered, "method": c.method,
        "runs": rows,
        "thresholds_before": before, "thresholds": cal.thresholds(),
    }  # fmt: skip
    flagged = sum(r["flagged_before"] for r in rows)
    lines = [f"calibrated on {c.n} successful run(s) to a per-run false-alarm rate of at most "
             f"{c.alpha:g} ({c.method}): the runs' quantile is {c.quantile:.3f}, every "
             f"threshold x {c.scale:.3f}" + ("" if c.scale == c.quantile else
                                             " (never below the fitted ones without --lower)"),
             f"  {flagged} of the {c.n} runs raised a false alarm under the model's thresholds"]  # fmt: skip
    lines += [f"  {r['run']}: score {r['score']:.3f}" for r in rows]
    lines += [f"  stage {name:<12} threshold {before[name]:8.2f} -> {v:8.2f}"
              for name, v in cal.thresholds().items()]  # fmt: skip
    lines.append(f"calibrated model written to {args.out}")
    emit(args, record, lines)
    return 0


def _write_classification(result: Any, path: Path) -> None:
    import csv

    from tadmp._files import atomic_write

    names = result.stage_names
    with atomic_write(path, "w") as fh:
        w = csv.writer(fh, lineterminator="\n")
        header = ["t", "stage", *[f"p_{n}" for n in names], "distance", "threshold", "failure"]
        if result.true is not None:
            header.append("true_stage")
        w.writerow(header)
        for i in range(result.t.shape[0]):
            row = [f"{result.t[i]:.6f}", names[result.predicted[i]]]
            row += [f"{p:.6g}" for p in result.posterior[i]]
            row += [
                f"{result.distance[i]:.6g}",
                f"{result.threshold[i]:.6g}",
                int(result.failure[i]),
            ]
            if result.true is not None:
                row.append(names[result.true[i]])
            w.writerow(row)


def cmd_sim_demo(args: argparse.Namespace) -> int:
    from tadmp.data.io import save_demonstration
    from tadmp.data.labels import write_labels
    from tadmp.sim.teleop import teleop_demonstration

    if args.robot == "scene":
        demo = teleop_demonstration(args.seed)
    else:
        from tadmp.sim.arm import arm_demonstration

        demo = arm_demonstration(args.robot, args.seed)
    save_demonstration(demo, args.out)
    if args.labels_out:
        write_labels(demo.stage_intervals(), args.labels_out, goal=demo.goal)
    ivs = demo.stage_intervals()
    record = {
        "out": str(args.out),
        "labels_out": None if args.labels_out is None else str(args.labels_out),
        "n_samples": demo.n_samples,
        "duration_s": demo.duration,
        "stages": [{"stage": iv.name, "start_s": iv.start, "end_s": iv.end} for iv in ivs],
    }
    where = "" if args.robot == "scene" else f" on the {args.robot}"
    lines = [f"simulated teleoperated demonstration{where} (seed {args.seed}): "
             f"{demo.duration:.1f} s, {demo.n_samples} samples at 1 kHz"]  # fmt: skip
    lines += [f"  {iv.name:<12} {iv.start:7.2f} .. {iv.end:7.2f} s" for iv in ivs]
    lines.append(f"written to {args.out}" + (f" and {args.labels_out}" if args.labels_out else ""))
    emit(args, record, lines)
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    if not args.sim:
        raise ConfigError("tadmp run needs --sim (a robot runs the model through 'tadmp ros2 run')")
    from tadmp.config import EXECUTOR
    from tadmp.model import TaskModel
    from tadmp.sim.case import SimCase, run_case

    model = TaskModel.load(args.model)
    online = setting_values(args, EXECUTOR)
    case = SimCase(
        offset_m=args.offset_mm * 1e-3,
        direction_deg=args.direction_deg,
        yaw_deg=args.yaw_deg,
        goal=None
        if args.goal is None
        else (float(args.goal[0]), float(args.goal[1]), float(args.goal[2])),
        fixture_dz_m=args.fixture_dz_mm * 1e-3,
        debris_m=None if args.debris_mm is None else args.debris_mm * 1e-3,
        peg=args.peg,
        roll_deg=args.roll_deg,
        pitch_deg=args.pitch_deg,
        press_limit_n=args.press_limit_n,
        drop_s=args.drop_s,
        grip_n=args.grip_n,
        friction=args.friction,
        noise_n=args.noise_n,
        seed=args.seed,
        recovery=online.pop("recovery"),
        strategy=online.pop("strategy"),
        executor_settings=tuple(online.items()),
        fault=args.fault,
        robot=args.robot,
    )
    run = run_case(model, case)
    s = run.summary
    if args.out:
        from tadmp.eval.figures import run_figures

        run.log.to_csv(args.out / "log.csv")
        run_figures(run.log, args.out)
        with atomic(args.out / "summary.json") as fh:
            json.dump(s, fh, indent=2, default=jsonable)
        s = {**s, "out": str(args.out)}
    lines = [f"{'SUCCESS' if s['success'] else 'FAILED'}: {s['message']}",
             f"  depth {s['final_depth_mm']:.1f} mm, max force {s['max_force_n']:.1f} N, "
             f"{s['duration_s']:.1f} s, stage accuracy {100 * (s['stage_accuracy'] or 0):.1f} %"]  # fmt: skip
    lines += [f"  {e['t']:6.2f} s  {e['message']}" for e in s["events"]]
    if args.out:
        lines.append(f"log and figures in {args.out}")
    emit(args, {k: v for k, v in s.items()}, lines)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from tadmp.eval.showcase import DEMO_RUNS, run_showcase

    steps = ["demonstration", "train", *[name for name, _, _ in DEMO_RUNS]]
    bar = tqdm(total=len(steps), unit="step", disable=args.json or None, file=sys.stderr,
               bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} [{elapsed}]")  # fmt: skip
    current = {"name": ""}

    def progress(name: str, sim_s: float) -> None:
        if name != current["name"]:
            if current["name"]:
                bar.update(1)
            current["name"] = name
        bar.set_description(f"{name} ({sim_s:.0f} s simulated)")

    record = run_showcase(args.out, seed=args.seed, progress=progress)
    bar.update(1)
    bar.close()
    lines = [f"{'run':<28} {'success':<8} {'depth':>8} {'detected':>9} {'accuracy':>9}"]
    for name, s in record["runs"].items():
        det = f"{s['detection_time_s']:.1f} s" if s["failure_detected"] else "no"
        lines.append(f"{name:<28} {('yes' if s['success'] else 'no'):<8} "
                     f"{s['final_depth_mm']:5.1f} mm {det:>9} {100 * s['stage_accuracy']:8.1f}%")  # fmt: skip
    lines.append(f"summary: {Path(args.out) / 'summary.md'}")
    lines.append(f"results in {Path(args.out).resolve()}")
    emit(args, record, lines)
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from tadmp.eval.experiments import evaluate

    bar = tqdm(total=1, unit="trial", disable=args.json or None, file=sys.stderr)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.n = done
        bar.refresh()

    metrics = evaluate(
        args.out,
        quick=args.quick,
        jobs=args.jobs,
        seeds=args.seeds,
        demos=args.demos,
        force_margin=args.force_margin,
        ray=args.ray,
        progress=progress,
    )
    bar.close()
    lines = [f"{'quantity':<46} {'paper':<26} ours"]
    lines += [
        f"{r['quantity'][:45]:<46} {r['paper'][:25]:<26} {r['ours']}" for r in metrics["summary"]
    ]
    lines.append(f"report: {args.out / 'report.md'}  metrics: {args.out / 'metrics.json'}")
    record = {
        "out": str(args.out),
        "summary": metrics["summary"],
        "wall_time_s": metrics["wall_time_s"],
    }
    emit(args, record, lines)
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    from tadmp.eval.tune import SPACE, tune

    def progress(done: int, total: int, row: dict[str, Any]) -> None:
        if not args.json:
            print(f"candidate {done}/{total}: mean recovery {row['objective_s']:.2f} s, "
                  f"{row['successes']} succeed, {row['false_alarms']} false alarms",
                  file=sys.stderr)  # fmt: skip

    r = tune(args.model, args.out, quick=args.quick, trials=args.trials, jobs=args.jobs,
             ray=args.ray, seed=args.seed, progress=progress)  # fmt: skip
    b, a = r["before"], r["after"]
    lines = [f"{'parameter':<26} {'before':>10} {'after':>10}"]
    lines += [f"{k:<26} {b['values'][k]:>10.4g} {a['values'][k]:>10.4g}" for k in SPACE]
    lines += [
        f"mean recovery time: {b['objective_s']:.2f} s -> {a['objective_s']:.2f} s; misaligned "
        f"cases that succeed {b['successes']}/{b['n_misaligned']} -> {a['successes']}/"
        f"{a['n_misaligned']}; false alarms {b['false_alarms']}/{b['n_nominal']} -> "
        f"{a['false_alarms']}/{a['n_nominal']}",
        f"held-out cases: mean recovery {r['validation']['before']['objective_s']:.2f} s -> "
        f"{r['validation']['after']['objective_s']:.2f} s, "
        f"{r['validation']['before']['successes']} -> {r['validation']['after']['successes']} "
        f"of {r['validation']['after']['n_misaligned']} succeed, false alarms "
        f"{r['validation']['before']['false_alarms']} -> {r['validation']['after']['false_alarms']}",
        f"tuned model: {args.out}  report: {args.out}.tune.md",
    ]
    record = {k: r[k] for k in ("tuned_model", "trials", "best_trial", "wall_time_s", "validation")}
    record.update(before=b, after=a)
    emit(args, record, lines)
    return 0
