"""The ``tadmp`` command.

Every command has ``--help``; ``--json`` prints one JSON object on stdout. Usage and input errors
exit with code 2 and a one-line message (``--debug`` shows the traceback).
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tadmp import __version__
from tadmp.errors import TadmpError

EXIT_USAGE = 2


def _vector3(text: str) -> np.ndarray:
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z numbers, got {text!r}") from None
    if len(parts) != 3 or not all(np.isfinite(parts)):
        raise argparse.ArgumentTypeError(f"expected 3 finite numbers X,Y,Z, got {text!r}")
    return np.array(parts)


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

    demo = load_demonstration(args.recording, labels=args.labels, goal=args.goal)
    model = TaskModel.learn(
        demo,
        n_basis=args.n_basis,
        reg_param=args.reg_param,
        temporal_filter=args.temporal_filter,
        n_sigma=args.n_sigma,
        persistence=args.persistence,
        noise_floor_n=args.noise_floor,
        transition_tolerant=not args.paper_detector,
        stiffness=args.stiffness,
    )
    model.save(args.out)
    counts = model.info["samples_per_stage"]
    rmse_mm = [1e3 * v for v in model.info["reproduction_rmse_m"]]
    record = {
        "n_samples": demo.n_samples,
        "stages": counts,
        "n_basis": args.n_basis,
        "reproduction_rmse_mm": rmse_mm,
        "thresholds": model.thresholds(),
        "model": str(args.out),
    }
    lines = [f"learnt from {demo.n_samples} samples ({demo.duration:.1f} s) of {args.recording}"]
    lines += [f"  stage {name:<12} {n:>8} samples   threshold {model.thresholds()[name]:8.2f}"
              for name, n in counts.items()]  # fmt: skip
    lines.append(f"  DMP with {args.n_basis} basis functions, reproduction RMSE x/y/z = "
                 + " / ".join(f"{v:.3f}" for v in rmse_mm) + " mm")  # fmt: skip
    lines.append(f"model written to {args.out}")
    _emit(args, record, lines)
    return 0


# --------------------------------------------------------------- classify
def cmd_classify(args: argparse.Namespace) -> int:
    from tadmp.data.io import load_demonstration
    from tadmp.eval.classify import classify_recording
    from tadmp.model import TaskModel

    model = TaskModel.load(args.model)
    demo = load_demonstration(args.recording, labels=args.labels)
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


# ------------------------------------------------------------------ parser
class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n(see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    common = _Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")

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
        parents=[common],
        help="learn a model (DMP + stage classifier + failure detector) from one demonstration",
        description="Learn a task model from one labelled demonstration (CSV or NPZ) and write "
        "the model file.",
        epilog="example: tadmp train demo.csv --labels labels.yaml --out model.npz",
    )
    p.add_argument("recording", type=Path, help="the demonstration (.csv or .npz)")
    p.add_argument("--labels", type=Path, help="labels YAML (stage intervals, s)")
    p.add_argument("--goal", type=_vector3, help="goal X,Y,Z in metres (default: last position)")
    p.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    p.add_argument("--n-basis", type=int, default=200, help="DMP basis functions (default 200)")
    p.add_argument(
        "--reg-param", type=float, default=0.01, help="QDA regularisation (default 0.01)"
    )
    p.add_argument(
        "--n-sigma", type=float, default=6.0, help="failure threshold in sigma (default 6)"
    )
    p.add_argument("--persistence", type=int, default=1,
                   help="consecutive samples over the threshold that make a failure (default 1)")  # fmt: skip
    p.add_argument("--noise-floor", type=float, default=1.0,
                   help="force noise floor added to each stage covariance, N (default 1.0)")  # fmt: skip
    p.add_argument("--temporal-filter", action="store_true",
                   help="forward-filter the stage posterior (left-to-right stages)")  # fmt: skip
    p.add_argument("--paper-detector", action="store_true",
                   help="judge force only under the predicted stage (the paper's rule)")  # fmt: skip
    p.add_argument("--stiffness", type=_vector3,
                   help="controller stiffness KX,KY,KZ (N/m): learn the impedance equilibrium")  # fmt: skip
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "classify",
        parents=[common],
        help="tell the stage of every sample of a recording and flag failures",
        description="Classify every sample of a recording with a model; report accuracy (with "
        "labels), stage intervals (running maximum of the predicted stage) and failures.",
        epilog="example: tadmp classify model.npz run.csv --labels labels.yaml --json",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument("recording", type=Path, help="recording to classify (.csv or .npz)")
    p.add_argument("--labels", type=Path, help="labels YAML, for accuracy")
    p.add_argument(
        "--goal", type=_vector3, help="goal X,Y,Z of the recording, m (default: the model's)"
    )
    p.add_argument("--out", type=Path, help="write per-sample results to this CSV")
    p.set_defaults(func=cmd_classify)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
