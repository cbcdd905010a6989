"""The ``tadmp`` command.

Every command has ``--help``; ``--json`` prints one JSON object on stdout. Usage and input errors
exit with code 2 and a one-line message (``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import traceback
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._version import __version__
from tadmp.config import EXECUTOR, LEARN, NODE, SIM
from tadmp.core.recovery import STRATEGIES
from tadmp.errors import ConfigError, TadmpError, TadmpWarning

EXIT_FAILED = 1
"""A check that ran and found a problem (``tadmp ros2 check``)."""
EXIT_USAGE = 2


def _ray_address(text: str) -> str:
    from tadmp.eval.cluster import check_address

    try:
        return check_address(text)
    except ConfigError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _add_ray(p: argparse.ArgumentParser) -> None:
    p.add_argument("--ray", nargs="?", const="local", default=None, type=_ray_address,
                   metavar="ADDRESS",
                   help="run the simulated trials as Ray tasks (extra 'cluster'): no ADDRESS "
                   "starts a local Ray instance of --jobs CPUs on loopback, 'auto' joins the "
                   "running cluster, ray://HOST:PORT a remote one; default: local processes")  # fmt: skip


def _margin(value: float) -> float | None:
    """``--force-margin``: 0 turns the margin off (the paper's distance alone)."""
    return None if value == 0 else value


def _numbers(text: str, names: str) -> np.ndarray:
    """``text`` as the comma-separated finite numbers ``names`` (``"X,Y,Z"``) stand for."""
    n = names.count(",") + 1
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {names} numbers, got {text!r}") from None
    if len(parts) != n or not all(np.isfinite(parts)):
        raise argparse.ArgumentTypeError(f"expected {n} finite numbers {names}, got {text!r}")
    return np.array(parts)


def _vector3(text: str) -> np.ndarray:
    return _numbers(text, "X,Y,Z")


def _quaternion(text: str) -> np.ndarray:
    return _numbers(text, "X,Y,Z,W")


def _sensor(args: argparse.Namespace) -> Any:
    """The raw sensor of ``--wrench-frame``, ``--sensor-rotation``, ``--tool-mass``,
    ``--tool-com`` (None when none is given: the recording's force is the environment's)."""
    from tadmp.data.wrench import SensorModel

    given = (args.wrench_frame, args.sensor_rotation, args.tool_mass, args.tool_com)
    if all(v is None for v in given):
        return None
    return SensorModel(
        frame=args.wrench_frame or "world",
        rotation=np.array([0.0, 0.0, 0.0, 1.0]) if args.sensor_rotation is None
        else args.sensor_rotation,
        tool_mass_kg=args.tool_mass or 0.0,
        tool_com_m=np.zeros(3) if args.tool_com is None else args.tool_com,
    )  # fmt: skip


def _topics(pairs: Sequence[str] | None) -> Any:
    """``--topic KEY=NAME`` options as a :class:`tadmp.data.bag.BagTopics` (None when none)."""
    if not pairs:
        return None
    from dataclasses import fields

    from tadmp.data.bag import BagTopics

    keys = [f.name for f in fields(BagTopics)]
    names: dict[str, str] = {}
    for pair in pairs:
        key, sep, name = pair.partition("=")
        if not sep or key not in keys or not name:
            raise ConfigError(f"--topic expects KEY=NAME with KEY one of {keys}, got {pair!r}")
        names[key] = name
    return BagTopics(**names)


def _emit(args: argparse.Namespace, record: dict[str, Any], lines: Sequence[str]) -> None:
    if args.json:
        print(json.dumps(record, default=_jsonable))
    else:
        print("\n".join(lines))


def _jsonable(o: object) -> object:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


# ------------------------------------------------------------------ train
def cmd_train(args: argparse.Namespace) -> int:
    from tadmp.data.io import load_demonstration
    from tadmp.model import TaskModel

    recordings, labels = list(args.recording), list(args.labels or [])
    if labels and len(labels) != len(recordings):
        raise ConfigError(f"{len(recordings)} recording(s) and {len(labels)} labels file(s): give "
                          "one labels file per recording, in order (or none: each recording's "
                          "stage column)")  # fmt: skip
    if args.goal is not None and len(recordings) > 1:
        raise ConfigError("--goal needs one recording (with several, each one's goal is its last "
                          "position)")  # fmt: skip
    if not 0 <= args.reference < len(recordings):
        raise ConfigError(f"--reference must be 0..{len(recordings) - 1}, got {args.reference}")
    sensor = _sensor(args)
    demos = [load_demonstration(rec, labels=labels[i] if labels else None, goal=args.goal,
                                topics=_topics(args.topic), sensor=sensor, tare_s=args.tare)
             for i, rec in enumerate(recordings)]  # fmt: skip
    demo = demos[args.reference]
    if args.no_stiffness and args.stiffness is not None:
        raise ConfigError("--stiffness and --no-stiffness exclude each other")
    model = TaskModel.learn(
        demos,
        reference=args.reference,
        n_basis=args.n_basis,
        reg_param=args.reg_param,
        temporal_filter=args.temporal_filter,
        n_sigma=args.n_sigma,
        persistence=1 if args.paper_detector else args.persistence,
        noise_floor_n=args.noise_floor,
        transition_tolerant=not args.paper_detector,
        force_margin=None if args.paper_detector else _margin(args.force_margin),
        sustained_s=None if args.paper_detector or not args.sustained_s else args.sustained_s,
        stiffness=args.stiffness,
        measured_positions=args.no_stiffness,
        features=args.features,
        detector_features=args.detector_features,
    )
    model.save(args.out)
    counts = model.info["samples_per_stage"]
    rmse_mm = [1e3 * v for v in model.info["reproduction_rmse_m"]]
    record = {
        "n_samples": model.info["n_samples"],
        "n_demonstrations": len(demos),
        "reference": str(recordings[args.reference]),
        "stages": counts,
        "n_basis": args.n_basis,
        "reproduction_rmse_mm": rmse_mm,
        "thresholds": model.thresholds(),
        "stiffness_n_per_m": model.info["stiffness"],
        "orientation_rmse_deg": model.info.get("orientation_rmse_deg"),
        "features": list(model.features),
        "detector_features": model.detector_features,
        "stiffness_from": "option" if args.stiffness is not None
        else "recording" if model.info["stiffness"] is not None else None,
        "model": str(args.out),
    }  # fmt: skip
    if len(demos) == 1:
        lines = [f"learnt from {demo.n_samples} samples ({demo.duration:.1f} s) of {recordings[0]}"]
    else:
        lines = [f"learnt from {len(demos)} demonstrations, {model.info['n_samples']} samples; the "
                 f"DMP from {recordings[args.reference]} ({demo.duration:.1f} s)"]  # fmt: skip
    lines += [f"  stage {name:<12} {n:>8} samples   threshold {model.thresholds()[name]:8.2f}"
              for name, n in counts.items()]  # fmt: skip
    lines.append(f"  DMP with {args.n_basis} basis functions, reproduction RMSE x/y/z = "
                 + " / ".join(f"{v:.3f}" for v in rmse_mm) + " mm")  # fmt: skip
    if record["orientation_rmse_deg"] is not None:
        lines.append(f"  orientation on the same phase, reproduction RMSE "
                     f"{record['orientation_rmse_deg']:.3f} deg (the executor follows it from "
                     "the observed start orientation)")  # fmt: skip
    if record["stiffness_from"] is not None:
        k = ",".join(f"{v:g}" for v in model.info["stiffness"])
        lines.append(f"  replays the controller's equilibrium, stiffness {k} N/m "
                     f"(from the {record['stiffness_from']})")  # fmt: skip
    lines.append(f"model written to {args.out}")
    _emit(args, record, lines)
    return 0


# --------------------------------------------------------------- classify
def cmd_classify(args: argparse.Namespace) -> int:
    from tadmp.data.io import load_demonstration
    from tadmp.eval.classify import classify_recording
    from tadmp.model import TaskModel

    model = TaskModel.load(args.model)
    demo = load_demonstration(args.recording, labels=args.labels, topics=_topics(args.topic),
                              sensor=_sensor(args), tare_s=args.tare)  # fmt: skip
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
    _emit(args, record, lines)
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


# ---------------------------------------------------------------- sim-demo
def _mm_vector(text: str) -> np.ndarray:
    return _vector3(text) * 1e-3


def cmd_sim_demo(args: argparse.Namespace) -> int:
    from tadmp.data.io import save_demonstration
    from tadmp.data.labels import write_labels
    from tadmp.sim.teleop import teleop_demonstration

    demo = teleop_demonstration(args.seed)
    save_demonstration(demo, args.out)
    if args.labels_out:
        write_labels(demo.stage_intervals(), args.labels_out)
    ivs = demo.stage_intervals()
    record = {
        "out": str(args.out),
        "labels_out": None if args.labels_out is None else str(args.labels_out),
        "n_samples": demo.n_samples,
        "duration_s": demo.duration,
        "stages": [{"stage": iv.name, "start_s": iv.start, "end_s": iv.end} for iv in ivs],
    }
    lines = [f"simulated teleoperated demonstration (seed {args.seed}): {demo.duration:.1f} s, "
             f"{demo.n_samples} samples at 1 kHz"]  # fmt: skip
    lines += [f"  {iv.name:<12} {iv.start:7.2f} .. {iv.end:7.2f} s" for iv in ivs]
    lines.append(f"written to {args.out}" + (f" and {args.labels_out}" if args.labels_out else ""))
    _emit(args, record, lines)
    return 0


# --------------------------------------------------------------------- run
def cmd_run(args: argparse.Namespace) -> int:
    if not args.sim:
        raise ConfigError("tadmp run needs --sim (a robot runs the model through 'tadmp ros2 run')")
    from tadmp.eval.simrun import SimCase, run_case
    from tadmp.model import TaskModel

    model = TaskModel.load(args.model)
    case = SimCase(
        offset_m=args.offset_mm * 1e-3,
        direction_deg=args.direction_deg,
        yaw_deg=args.yaw_deg,
        goal=None
        if args.goal is None
        else (float(args.goal[0]), float(args.goal[1]), float(args.goal[2])),
        friction=args.friction,
        noise_n=args.noise_n,
        seed=args.seed,
        recovery=not args.no_recovery,
        strategy=args.strategy,
        fault=args.fault,
    )
    run = run_case(model, case)
    s = run.summary
    if args.out:
        from tadmp.eval.figures import run_figures

        run.log.to_csv(args.out / "log.csv")
        run_figures(run.log, args.out)
        with _atomic(args.out / "summary.json") as fh:
            json.dump(s, fh, indent=2, default=_jsonable)
        s = {**s, "out": str(args.out)}
    lines = [f"{'SUCCESS' if s['success'] else 'FAILED'}: {s['message']}",
             f"  depth {s['final_depth_mm']:.1f} mm, max force {s['max_force_n']:.1f} N, "
             f"{s['duration_s']:.1f} s, stage accuracy {100 * (s['stage_accuracy'] or 0):.1f} %"]  # fmt: skip
    lines += [f"  {e['t']:6.2f} s  {e['message']}" for e in s["events"]]
    if args.out:
        lines.append(f"log and figures in {args.out}")
    _emit(args, {k: v for k, v in s.items()}, lines)
    return 0


def _atomic(path: Path) -> Any:
    from tadmp._files import atomic_write

    return atomic_write(path, "w")


# -------------------------------------------------------------------- demo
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
    _emit(args, record, lines)
    return 0


# ---------------------------------------------------------------- evaluate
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
        force_margin=_margin(args.force_margin),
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
    _emit(args, record, lines)
    return 0


# -------------------------------------------------------------------- tune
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
    _emit(args, record, lines)
    return 0


# -------------------------------------------------------------------- ros2
def _ros2_overrides(args: argparse.Namespace, names: Sequence[str]) -> dict[str, Any]:
    """The node parameters given as command-line options (``--ros-args -p`` sets the rest)."""
    out: dict[str, Any] = {}
    for name in names:
        value = getattr(args, name, None)
        if value is None:
            continue
        if isinstance(value, np.ndarray):
            value = [float(v) for v in value]
        out[name] = value
    return out


def cmd_ros2_run(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import run_executor_node

    params = _ros2_overrides(args, ("command_mode", "goal"))
    if args.autostart:
        params["autostart"] = True
    if args.exit_on_finish:
        params["exit_on_finish"] = True
    if args.no_recovery:
        params["recovery"] = False
    status = run_executor_node(args.model, args.ros_args, params, args.realtime_priority)
    _emit(args, status, [f"tadmp executor node ended: {status['mode']} - {status['message']}"])
    return 0


def cmd_ros2_sim(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import run_sim_node

    params = _ros2_overrides(
        args,
        (
            "offset_mm",
            "direction_deg",
            "yaw_deg",
            "friction",
            "noise_n",
            "seed",
            "rate_hz",
            "fault",
        ),
    )
    if args.model is not None:
        from tadmp.model import TaskModel

        model = TaskModel.load(args.model)
        params.setdefault("start", [float(v) for v in model.dmp.start_])
        params.setdefault("goal", [float(v) for v in model.goal])
    if args.goal is not None:
        params["goal"] = [float(v) for v in args.goal]
    if args.start is not None:
        params["start"] = [float(v) for v in args.start]
    state = run_sim_node(args.ros_args, params, args.realtime_priority)
    _emit(args, state, [f"tadmp sim node ended at t = {state['t']:.2f} s: stage {state['stage']}, "
                        f"depth {state['depth_mm']:.1f} mm, peak force {state['max_force_n']:.1f} N"])  # fmt: skip
    return 0


def cmd_ros2_check(args: argparse.Namespace) -> int:
    from tadmp.ros2.check import CheckConfig, Item, render
    from tadmp.ros2.launch import check_robot

    if not args.duration > 0 or (args.sign_check is not None and not args.sign_check > 0):
        raise ConfigError("--duration and --sign-check need a positive number of seconds")
    rate = {} if args.min_rate_hz is None else {"min_rate_hz": args.min_rate_hz}
    cfg = CheckConfig(max_interval_s=args.sensor_timeout, **rate)
    result = check_robot(duration_s=args.duration, sensor=_sensor(args), model_path=args.model,
                         config=cfg, sign_s=args.sign_check, tare=args.tare is not None,
                         prompt=lambda text: print(text, file=sys.stderr, flush=True),
                         ros_args=args.ros_args)  # fmt: skip
    items = [Item(**it) for it in result["items"]]
    verdict = "all checks passed" if result["passed"] else (
        f"{sum(not it.ok for it in items)} of {len(items)} checks failed")  # fmt: skip
    _emit(args, result, [*render(items), verdict])
    return 0 if result["passed"] else EXIT_FAILED


def cmd_ros2_record(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import record_bag

    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration must be positive, got {args.duration}")
    topics = _topics(args.topic)
    result = record_bag(args.out, duration_s=args.duration, topics=topics, ros_args=args.ros_args,
                        stiffness=None if args.stiffness is None else list(args.stiffness))  # fmt: skip
    lines = [f"recorded {result['duration_s']:.1f} s into {result['out']}"]
    lines += [f"  {topic:<24} {n:>8} messages" for topic, n in result["messages"].items()]
    _emit(args, result, lines)
    return 0


# ------------------------------------------------------------------ parser
def _add_scene_options(p: argparse.ArgumentParser, *, with_defaults: bool) -> None:
    """The simulated set-up's options of ``run --sim`` and ``ros2 sim``. Without defaults they
    stay None when not given, so that the node's parameters (``--ros-args -p``) still apply."""

    def default(value: float) -> float | None:
        return value if with_defaults else None

    p.add_argument("--offset-mm", type=float, default=default(0.0),
                   help="grasp offset, mm (default 0)")  # fmt: skip
    p.add_argument("--direction-deg", type=float, default=default(0.0),
                   help="offset direction, deg (default 0)")  # fmt: skip
    p.add_argument("--yaw-deg", type=float, default=default(0.0),
                   help="grasp yaw about the insertion axis, deg (default 0; the square peg "
                   "jams beyond about 3.4)")  # fmt: skip
    p.add_argument("--goal-mm", type=_mm_vector, dest="goal",  # metres once parsed
                   help="goal X,Y,Z in mm; the fixture follows (default: the model's goal)")  # fmt: skip
    p.add_argument("--friction", type=float, default=default(SIM.friction),
                   help=f"friction coefficient (default {SIM.friction})")  # fmt: skip
    p.add_argument("--noise-n", type=float, default=default(SIM.noise_n),
                   help=f"force sensor noise, N (default {SIM.noise_n})")  # fmt: skip
    p.add_argument("--seed", type=int, default=default(SIM.seed),
                   help=f"sensor noise seed (default {SIM.seed})")  # fmt: skip


_NEGATIVE_VALUE = re.compile(r"^-(\d|\.\d)[\d.eE+\-]*(,\s*[+-]?(\d|\.\d)[\d.eE+\-]*)*$")
"""A value that starts with a minus: ``-400,-100,200``, ``-3``, ``-1e-3,0,0``."""


def _node_parameters_help() -> str:
    """The node's parameters for ``tadmp ros2 run --help``, from their declarations."""
    import textwrap

    from tadmp.ros2.parameters import PARAMETERS

    lines = ["node parameters (docs/ros2.md has the table):"]
    for p in PARAMETERS:
        lines += textwrap.wrap(f"{p.name}: {p.describe()}", 88, initial_indent="  ",
                               subsequent_indent="      ")  # fmt: skip
    return "\n".join(lines)


class _Parser(argparse.ArgumentParser):
    def parse_known_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:
        """Negative values parse: ``--goal-mm -400,-100,200`` reads as ``--goal-mm=-400,...``
        (argparse alone takes ``-400,-100,200`` for an option and refuses it)."""
        tokens = list(sys.argv[1:] if args is None else args)
        joined: list[str] = []
        i = 0
        while i < len(tokens):
            tok = tokens[i]
            action = self._option_string_actions.get(tok)
            if (action is not None and action.nargs is None and i + 1 < len(tokens)
                    and _NEGATIVE_VALUE.match(tokens[i + 1])):  # fmt: skip
                joined.append(f"{tok}={tokens[i + 1]}")
                i += 2
                continue
            if tok == "--":
                joined += tokens[i:]
                break
            joined.append(tok)
            i += 1
        return super().parse_known_args(joined, namespace)

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n(see '{self.prog} --help')\n")


def _add_realtime(p: argparse.ArgumentParser) -> None:
    p.add_argument("--realtime-priority", type=int, default=0, metavar="N",
                   help="run the node under SCHED_FIFO at priority N (1-99; needs the "
                   "permission, e.g. ulimit -r): a short latency tail on a loaded machine "
                   "(default 0: normal scheduling)")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    bag = _Parser(add_help=False)
    bag.add_argument("--topic", action="append", metavar="KEY=NAME",
                     help="topic of a bag recording, KEY one of pose, twist, wrench, stage "
                     "(default /current_pose, /current_twist, /ft_sensor_wrench, /stage)")  # fmt: skip
    sensor = _Parser(add_help=False)
    raw = sensor.add_argument_group(
        "raw sensor",
        "a recording's wrench as a real sensor reads it: tadmp turns it into the "
        "force the environment applies, in the world frame (f_s = R_ws^T (f_env + m g) + b)",
    )
    raw.add_argument("--wrench-frame", choices=("world", "tool"),
                     help="frame of the recorded wrench: world (default), or tool: a sensor frame "
                     "fixed to the TCP (a bag: rotated with the pose's orientation)")  # fmt: skip
    raw.add_argument("--sensor-rotation", type=_quaternion, metavar="X,Y,Z,W",
                     help="the sensor's orientation in the TCP frame (default 0,0,0,1)")  # fmt: skip
    raw.add_argument("--tool-mass", type=float, metavar="KG", help="mass below the sensor (kg)")
    raw.add_argument("--tool-com", type=_vector3, metavar="X,Y,Z",
                     help="its centre of mass in the sensor frame (m)")  # fmt: skip
    raw.add_argument("--tare", type=float, metavar="SECONDS",
                     help="estimate the bias from the recording's first SECONDS (the tool still "
                     "in free space)")  # fmt: skip

    parser = _Parser(
        prog="tadmp",
        description="Task-aware DMPs: learn a contact-rich insertion from one demonstration, "
        "tell its stage online, detect contact failures and recover with a spiral search.",
        epilog="example: tadmp train demo.csv --labels labels.yaml --out model.npz",
    )
    parser.add_argument("--version", action="version", version=f"tadmp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser(
        "train",
        parents=[common, bag, sensor],
        help="learn a model (DMP + stage classifier + failure detector) from one demonstration",
        description="Learn a task model from one labelled demonstration (CSV, NPZ or a ROS 2 "
        "bag: .mcap, .db3 or a bag folder) and write the model file.",
        epilog="example: tadmp train demo.csv --labels labels.yaml --out model.npz",
    )
    p.add_argument("recording", type=Path, nargs="+",
                   help="the demonstration(s) (.csv, .npz, .mcap, .db3 or bag folder)")  # fmt: skip
    p.add_argument("--labels", type=Path, nargs="+",
                   help="labels YAML (stage intervals, s), one per recording in order")  # fmt: skip
    p.add_argument("--reference", type=int, default=0,
                   help="the recording the DMP replays (index, default 0: the first); the "
                   "classifier and detector learn from all")  # fmt: skip
    p.add_argument("--goal", type=_vector3, help="goal X,Y,Z in metres (default: last position)")
    p.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    p.add_argument("--n-basis", type=int, default=LEARN.n_basis,
                   help=f"DMP basis functions (default {LEARN.n_basis})")  # fmt: skip
    p.add_argument("--reg-param", type=float, default=LEARN.reg_param,
                   help=f"QDA regularisation (default {LEARN.reg_param})")  # fmt: skip
    p.add_argument("--n-sigma", type=float, default=LEARN.n_sigma,
                   help=f"failure threshold in sigma (default {LEARN.n_sigma:g})")  # fmt: skip
    p.add_argument("--persistence", type=int, default=LEARN.persistence,
                   help="consecutive samples over the threshold that make a failure (default "
                   f"{LEARN.persistence}; the paper: 1)")  # fmt: skip
    p.add_argument("--noise-floor", type=float, default=LEARN.noise_floor_n,
                   help="force noise floor added to each stage covariance, N (default "
                   f"{LEARN.noise_floor_n})")  # fmt: skip
    p.add_argument("--temporal-filter", action="store_true",
                   help="forward-filter the stage posterior (left-to-right stages)")  # fmt: skip
    p.add_argument("--paper-detector", action="store_true",
                   help="the paper's rule: force judged only under the predicted stage, one sample "
                   "over the threshold is a failure")  # fmt: skip
    p.add_argument("--force-margin", type=float, default=LEARN.force_margin,
                   help="a failure must also push harder than this many times the "
                   f"demonstration's largest |F| (default {LEARN.force_margin}; 0: off, the "
                   "paper's detector)")  # fmt: skip
    p.add_argument("--sustained-s", type=float, default=LEARN.sustained_s,
                   help="with the force margin, the distance alone over its threshold for this "
                   f"long is a failure too, s (default {LEARN.sustained_s}; 0: off)")  # fmt: skip
    p.add_argument("--stiffness", type=_vector3,
                   help="controller stiffness KX,KY,KZ (N/m): learn the impedance equilibrium "
                   "(default: the recording's, when it gives one)")  # fmt: skip
    p.add_argument("--no-stiffness", action="store_true",
                   help="learn the measured positions (a stiff, position-controlled robot), even "
                   "if the recording gives a stiffness")  # fmt: skip
    p.add_argument("--features", default="paper",
                   help="the stage classifier's features: paper ([p - p_g, F, v], the default), "
                   "or with torque, orientation, angular_velocity, e.g. paper+torque, or all "
                   "(the recording must carry them; such a model runs the numpy tick)")  # fmt: skip
    p.add_argument("--detector-features", choices=("force", "force+torque"), default="force",
                   help="what the failure detector judges: the force (the paper, the default) or "
                   "force and torque in one distance (the recording must carry the torque)")  # fmt: skip
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "classify",
        parents=[common, bag, sensor],
        help="tell the stage of every sample of a recording and flag failures",
        description="Classify every sample of a recording with a model; report accuracy (with "
        "labels), stage intervals (the best left-to-right fit of the predicted stages) and failures.",
        epilog="example: tadmp classify model.npz run.csv --labels labels.yaml --json",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument(
        "recording", type=Path, help="recording to classify (.csv, .npz, .mcap, .db3 or bag folder)"
    )
    p.add_argument("--labels", type=Path, help="labels YAML, for accuracy")
    p.add_argument(
        "--goal", type=_vector3, help="goal X,Y,Z of the recording, m (default: the model's)"
    )
    p.add_argument("--out", type=Path, help="write per-sample results to this CSV")
    p.set_defaults(func=cmd_classify)

    p = sub.add_parser(
        "sim-demo",
        parents=[common],
        help="record a simulated teleoperated demonstration (MuJoCo)",
        description="Record one simulated teleoperated demonstration of the paper's peg-in-hole "
        "(about 38 s at 1 kHz) with ground-truth stage labels.",
        epilog="example: tadmp sim-demo --out demo.csv --labels-out labels.yaml --seed 3",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="recording to write (.csv, .npz, .mcap, .db3; no extension: a bag folder)",
    )
    p.add_argument("--labels-out", type=Path, help="also write the stage labels as YAML")
    p.add_argument("--seed", type=int, default=0, help="varies aim, timing, tremor (default 0)")
    p.set_defaults(func=cmd_sim_demo)

    p = sub.add_parser(
        "run",
        parents=[common],
        help="execute a model once in the simulator (misalignment, goal, friction, noise)",
        description="Execute a model in the MuJoCo peg-in-hole and report success, detection and "
        "recovery. The peg sits OFFSET mm off-centre in the gripper at DIRECTION degrees.",
        epilog="example: tadmp run model.npz --sim --offset-mm 3 --direction-deg 45 --out run3mm",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument("--sim", action="store_true", help="run in the MuJoCo simulator")
    _add_scene_options(p, with_defaults=True)
    p.add_argument("--no-recovery", action="store_true", help="detect failures but do not recover")
    p.add_argument("--strategy", choices=("auto", "model", *STRATEGIES),
                   default=EXECUTOR.strategy,
                   help="recovery strategy: auto (default: the rotational search when the sensor "
                   "gives torque, else the model's), model, or a strategy by name")  # fmt: skip
    p.add_argument("--fault", metavar="KIND[@T[:D]]",
                   help="inject a fault at T s for D s: dropout, stale, nan, inf, spike, bias, "
                   "workspace (e.g. nan@12:0.1)")  # fmt: skip
    p.add_argument("--out", type=Path, help="folder for the execution log (CSV) and figures")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "demo",
        parents=[common],
        help="the showcase: simulated demonstration, training and five executions with figures",
        description="Simulated teleoperated demonstration -> train -> nominal run -> shifted-goal "
        "run -> 3 mm misaligned run with detection and recovery (and the same without recovery) "
        "-> a peg turned 6 deg and 2 mm off in the gripper, recovered by the rotational search. "
        "Writes figures, logs and summary.md.",
        epilog="example: tadmp demo --out tadmp-demo",
    )
    p.add_argument("--out", type=Path, default=Path("tadmp-demo"),
                   help="output folder (default ./tadmp-demo)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="demonstration seed (default 0)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="reproduce the paper's evidence in simulation: statistics, baselines, figures",
        description="Run the evaluation trials in parallel (resumable: finished trials are kept) "
        "and write report.md, metrics.json and figures.",
        epilog="example: tadmp evaluate --quick --out tadmp-eval",
    )
    p.add_argument("--out", type=Path, default=Path("tadmp-eval"), help="output folder")
    p.add_argument("--quick", action="store_true", help="few trials (about a minute)")
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--seeds", type=int, default=20, help="classification trials (default 20)")
    p.add_argument("--demos", type=int, default=None,
                   help="simulated demonstrations, each with its own model, every experiment on "
                   "each (default 5; 2 with --quick)")  # fmt: skip
    p.add_argument("--force-margin", type=float, default=LEARN.force_margin,
                   help="the detector's force margin (see 'tadmp train'; default "
                   f"{LEARN.force_margin}, 0: off)")  # fmt: skip
    _add_ray(p)
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser(
        "tune",
        parents=[common],
        help="optimise the spiral search's and the detector's parameters on simulated runs",
        description="Run the model on misaligned and nominal simulated cases for each candidate "
        "(Optuna's TPE); the objective is the mean recovery time, with no fewer successes and "
        "no more false alarms than the model's own parameters. Writes the tuned model and "
        "TUNED.npz.tune.md / .tune.json (before and after, per case).",
        epilog="example: tadmp tune model.npz --out tuned.npz --quick",
    )
    p.add_argument("model", type=Path, help="model file (tadmp train)")
    p.add_argument("--out", type=Path, required=True, help="the tuned model file to write")
    p.add_argument("--quick", action="store_true", help="4 cases, 8 candidates")
    p.add_argument(
        "--trials", type=int, default=None, help="candidates (default 30; 8 with --quick)"
    )
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    _add_ray(p)
    p.set_defaults(func=cmd_tune)

    ros2 = sub.add_parser(
        "ros2",
        help="ROS 2: the executor node, the simulated robot node, bag recording",
        description="ROS 2 nodes (extra 'ros2'). Options after --ros-args go to ROS "
        "(remapping, parameters).",
        epilog="example: tadmp ros2 run model.npz --ros-args -p command_mode:=twist",
    )
    rsub = ros2.add_subparsers(dest="ros2_command", metavar="ROS2_COMMAND", parser_class=_Parser)
    p = rsub.add_parser(
        "run",
        parents=[common],
        help="run a model as an rclpy node beside a Cartesian controller",
        description="Subscribe current_pose, current_twist, ft_sensor_wrench; publish "
        "target_frame (pose mode) or target_twist (twist mode), stage and status (JSON); "
        "services start, stop and tare. Every node parameter is listed below; set one with "
        "--ros-args -p NAME:=VALUE.",
        epilog=_node_parameters_help()
        + "\n\nexample: tadmp ros2 run model.npz --autostart --ros-args -r __ns:=/robot",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument(
        "--command-mode",
        choices=("pose", "twist"),
        help=f"command topic (default {NODE.command_mode})",
    )
    p.add_argument("--goal", type=_vector3, help="goal X,Y,Z in metres (default: the model's)")
    p.add_argument("--autostart", action="store_true", help="start without the start service")
    p.add_argument("--exit-on-finish", action="store_true",
                   help="end the node when the execution is done or aborted")  # fmt: skip
    p.add_argument("--no-recovery", action="store_true", help="detect failures but do not recover")
    _add_realtime(p)
    p.set_defaults(func=cmd_ros2_run)

    p = rsub.add_parser(
        "sim",
        parents=[common],
        help="the MuJoCo peg-in-hole as a ROS 2 robot (1 kHz pose, twist, wrench)",
        description="Publish current_pose, current_twist, ft_sensor_wrench at 1 kHz and follow "
        "target_frame or target_twist; ground truth on sim_state (JSON). Ends on Ctrl-C.",
        epilog="example: tadmp ros2 sim --model model.npz --offset-mm 3",
    )
    p.add_argument("--model", type=Path, help="take the start pose and goal from this model")
    _add_scene_options(p, with_defaults=False)
    p.add_argument("--start-mm", type=_mm_vector, dest="start", help="start X,Y,Z in mm")
    p.add_argument(
        "--rate-hz", type=float, help=f"publish and physics rate (default {SIM.rate_hz:g})"
    )
    p.add_argument("--fault", metavar="KIND[@T[:D]]",
                   help="inject a sensor fault: dropout, stale, nan, inf, spike, bias (e.g. nan@5:0.1)")  # fmt: skip
    _add_realtime(p)
    p.set_defaults(func=cmd_ros2_sim)

    p = rsub.add_parser(
        "check",
        parents=[common, sensor],
        help="listen to the robot's streams and check them, item by item, before a run",
        description="Listen to current_pose, current_twist and ft_sensor_wrench (the robot "
        "standing still in free space) and judge: each topic's rate and stamp jitter, frame_ids, "
        "stamps in the future or far past, the wrench bias, gravity (with --tool-mass) and, with "
        "--sign-check, the force's sign while you press the tool. With --tare the bias is judged as "
        "the node's tare at its start removes it. Exit code 0 only if all pass.",
        epilog="example: tadmp ros2 check --model model.npz --wrench-frame tool --tool-mass 1.2",
    )
    p.add_argument("--model", type=Path, help="judge the bias against this model's free space")
    p.add_argument("--duration", type=float, default=3.0, help="seconds to listen (default 3)")
    p.add_argument("--sign-check", type=float, metavar="SECONDS",
                   help="then ask you to press the tool down for SECONDS: Fz must rise")  # fmt: skip
    p.add_argument("--min-rate-hz", type=float,
                   help="least rate of each stream (default: tadmp.ros2.check.CheckConfig's, "
                   "500 Hz)")  # fmt: skip
    p.add_argument("--sensor-timeout", type=float, default=EXECUTOR.sensor_timeout_s,
                   help="longest interval between messages, s (default: the node's "
                   f"sensor_timeout_s, {EXECUTOR.sensor_timeout_s})")  # fmt: skip
    p.set_defaults(func=cmd_ros2_check)

    p = rsub.add_parser(
        "record",
        parents=[common, bag],
        help="record pose, twist, wrench (and stage) topics into a bag",
        description="Record the robot's topics into a ROS 2 bag with rosbags (the PyPI wheels "
        "have no 'ros2 bag'). .mcap/.db3 write one file, other names a bag folder. Ends after "
        "--duration or on Ctrl-C; the bag appears only when the recording ends.",
        epilog="example: tadmp ros2 record --out demo.mcap --duration 40",
    )
    p.add_argument("--out", type=Path, required=True, help="bag to write")
    p.add_argument("--duration", type=float, help="seconds to record (default: until Ctrl-C)")
    p.add_argument("--stiffness", type=_vector3,
                   help="the Cartesian controller's stiffness KX,KY,KZ (N/m), stored for training")  # fmt: skip
    p.set_defaults(func=cmd_ros2_record)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: list[str] = []
    if "--ros-args" in argv:  # everything from --ros-args on belongs to ROS
        i = argv.index("--ros-args")
        argv, ros_args = argv[:i], argv[i:]
    args = parser.parse_args(argv)
    args.ros_args = ros_args
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning(args)
        return _run(args, parser)


def _show_warning(args: argparse.Namespace) -> Callable[..., None]:
    """tadmp's warnings as one line on stderr, named by the command (others as Python shows)."""
    default = warnings.showwarning

    def show(message: Any, category: type[Warning], *rest: Any, **kw: Any) -> None:
        if issubclass(category, TadmpWarning):
            print(f"tadmp {args.command}: warning: {message}", file=sys.stderr)
        else:
            default(message, category, *rest, **kw)

    return show


def _run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    func: Callable[[argparse.Namespace], int] | None = getattr(args, "func", None)
    if func is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        return func(args)
    except TadmpError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"tadmp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"tadmp {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
