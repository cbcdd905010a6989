"""Does a model from several demonstrations classify another demonstration better than one from one?

Simulated teleoperated demonstrations of seeds 0..N-1 (each its own aim, timing and tremor). For
every seed held out: a model from the next three seeds (cyclically) classifies the held-out
recording (``tadmp classify``'s per-sample stage, against the simulator's ground truth), beside the
three single-demonstration models of those seeds. Also counts the samples the detector flags on the
held-out (nominal) recording.

Run: python benchmarks/several_demos.py [--seeds 8]
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from tadmp import TaskModel
from tadmp.model.classify import classify_recording
from tadmp.sim.teleop import teleop_demonstration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--train", type=int, default=3, help="demonstrations per model")
    args = ap.parse_args()
    demos = {s: teleop_demonstration(seed=s) for s in range(args.seeds)}
    rows = []
    for held in range(args.seeds):
        train = [(held + 1 + i) % args.seeds for i in range(args.train)]
        many = TaskModel.learn([demos[s] for s in train])
        test = demos[held]
        res = classify_recording(many, test, goal=test.goal).summary()
        single = [classify_recording(TaskModel.learn(demos[s]), test, goal=test.goal).summary()
                  for s in train]  # fmt: skip
        rows.append({
            "held_out": held, "trained_on": train, "several": res["accuracy"],
            "several_failure_flagged": res["failure_detected"],
            "single": [r["accuracy"] for r in single],
            "single_failure_flagged": [r["failure_detected"] for r in single],
        })  # fmt: skip
    several = np.array([r["several"] for r in rows])
    single = np.array([a for r in rows for a in r["single"]])
    summary = {
        "several": {"min": several.min(), "mean": several.mean(), "max": several.max(),
                    "flagged": sum(r["several_failure_flagged"] for r in rows), "n": len(rows)},
        "single": {"min": single.min(), "mean": single.mean(), "max": single.max(),
                   "flagged": sum(sum(r["single_failure_flagged"]) for r in rows),
                   "n": single.size},
    }  # fmt: skip
    print(json.dumps({"summary": summary, "rows": rows}, indent=1, default=float))


if __name__ == "__main__":
    main()
