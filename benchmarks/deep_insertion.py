"""Offline, on a finished ``tadmp evaluate`` folder: tadmp's detector with and without its
deep-insertion rule (``insertion_alone_m``, off by default: once the tool is that far below its
first contact and above the goal, the force is judged under the last stage, the insertion,
alone: :meth:`ContactWatch.deep <tadmp.executor.contact.ContactWatch.deep>`), on the same
logged runs.

Why the rule: without it a hole blocked 10-20 mm down was flagged at about 9-11 N, over 1.5 times
the demonstration's largest force. Deep in the hole the transition-tolerant rule still accepts
the stage before the insertion (the alignment, whose press on the rim allows a large force) as
the best fit, so the flag waits until the force passes the alignment's threshold too. The part
is in the hole by then: the contact stages before the insertion are over.

Every logged run of the folder (the ``.npz`` arrays its trials kept: nominal, calibration, goal,
recovery-off and failure runs, each with its sensed stage, force and position) is judged twice
by the product's own rule (:meth:`FailureDetector.failures`: persistence, force margin,
sustain): with the transition rule everywhere, and as the executor judges it (the deep samples,
:meth:`ContactWatch.deep_mask`, under the insertion alone). Prints and writes, per experiment,
the runs flagged each way and the runs whose verdict changes; for the blocked holes the force
and time at each flag.

Run: python benchmarks/deep_insertion.py DIR [--json OUT]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.config import EXECUTOR
from tadmp.eval.experiments import model_file
from tadmp.executor.contact import ContactWatch

ALONE_M = EXECUTOR.insertion_alone_m or EXECUTOR.jam_depth_m or 0.005
"""The ``insertion_alone_m`` judged (m): the executor's, or (off by default) ``jam_depth_m``."""


def model_files(folder: Path) -> dict[str, Path]:
    """The folder's models by the digest its trials are kept under (``metrics.json``)."""
    metrics = json.loads((folder / "metrics.json").read_text())
    return {d["model_sha256_12"]: model_file(folder, d["seed"]) for d in metrics["demonstrations"]}


def first(flags: np.ndarray) -> int | None:
    hit = np.flatnonzero(flags)
    return int(hit[0]) if hit.size else None


def judge(model: TaskModel, a: dict[str, np.ndarray]) -> tuple[int | None, int | None, np.ndarray]:
    """The first flagged sample without the deep-insertion rule and with it, and ``|F|`` (n,)."""
    det = model.detector
    force = a["force"].astype(np.float64)
    stage = a["stage"].astype(np.int64)
    fmag = np.linalg.norm(force, axis=1)
    d, thr = det.evaluate(force, stage)
    without = first(det.failures(d, thr, force=force))
    watch = ContactWatch(model, model.goal, 1.0, tolerance_m=EXECUTOR.contact_tolerance_m,
                         wait_s=None, force_n=EXECUTOR.contact_force_n,
                         jam_depth_m=EXECUTOR.jam_depth_m, alone_m=ALONE_M)  # fmt: skip
    deep = watch.deep_mask(a["position"][:, 2], fmag)
    last = len(model.stage_names) - 1
    d_last, thr_last = det.with_params(transition_tolerant=False).evaluate(force, last)
    d, thr = np.where(deep, d_last, d), np.where(deep, thr_last, thr)
    return without, first(det.failures(d, thr, force=force)), fmag


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="a finished `tadmp evaluate --out` folder")
    ap.add_argument("--json", type=Path, help="write the counts here")
    args = ap.parse_args(argv)
    counts: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    changed: list[dict[str, Any]] = []
    blocked: list[dict[str, Any]] = []
    for digest, path in sorted(model_files(args.folder).items()):
        model = TaskModel.load(path)
        limit = 1.5 * float(model.detector.max_force_n_)
        for npz in sorted((args.folder / "trials" / digest).glob("*.npz")):
            with np.load(npz) as z:
                a = {k: z[k] for k in z.files}
            without, deep, fmag = judge(model, a)
            experiment, name = npz.stem.split("__", 1)
            group = (
                experiment if experiment != "failures" else "failures: " + name.rsplit("_", 2)[0]
            )
            counts[group]["runs"] += 1
            counts[group]["flagged without"] += without is not None
            counts[group]["flagged deep"] += deep is not None
            if (without is None) != (deep is None):
                changed.append({"model": digest, "run": npz.stem, "without": without is not None,
                                "deep": deep is not None, "max_force_n": float(fmag.max())})  # fmt: skip
            if "_blocked_" in name:
                t = a["t"] - a["t"][0]
                row = {"model": digest, "run": npz.stem, "limit_n": limit}
                for key, i in (("without", without), ("deep", deep)):
                    row[key] = (
                        None if i is None else {"t_s": float(t[i]), "force_n": float(fmag[i])}
                    )
                blocked.append(row)
    out = {"insertion_alone_m": ALONE_M, "counts": {g: dict(c) for g, c in sorted(counts.items())},
           "changed": changed, "blocked": blocked}  # fmt: skip
    for g, c in sorted(counts.items()):
        print(
            f"{g:32s} runs {c['runs']:4d}  flagged without {c['flagged without']:4d}  deep {c['flagged deep']:4d}"
        )
    for r in blocked:
        without, deep = r["without"], r["deep"]
        w = f"{without['force_n']:.2f} N at {without['t_s']:.2f} s" if without else "-"
        print(f"  {r['run']:40s} without " + w
              + "  deep " + (f"{deep['force_n']:.2f} N at {deep['t_s']:.2f} s" if deep else "-")
              + f"  (1.5 x largest {r['limit_n']:.2f} N)")  # fmt: skip
    print(
        "verdicts changed:",
        *(f"{c['run']} ({c['model']}): {c['without']} -> {c['deep']}" for c in changed),
        sep="\n  ",
    )
    if args.json:
        with atomic_write(args.json, "w") as fh:
            fh.write(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
