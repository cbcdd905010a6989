"""The light-contact misalignment over demonstration seeds: a 3 mm grasp offset along x.

For each simulated demonstration seed: its model (tadmp's defaults, the recording's stiffness)
runs nominal and with the peg 3 mm off along x (recovery on). Prints, per seed and run: stage
accuracy, success, failure flagged, and the longest time the force distance stayed over its
threshold (what the sustained rule reads). ``--sustained-s 0`` turns the sustained rule off (the
detector before it).

Run: python benchmarks/light_contact.py [--seeds 12] [--jobs 2] [--sustained-s 2.0]
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from functools import partial

import numpy as np

from tadmp import TaskModel
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration


def longest_over(log) -> float:  # type: ignore[no-untyped-def]
    """Longest run (s) of samples with the distance over its threshold."""
    over = np.r_[False, log["distance"] > log["threshold"], False]
    edges = np.flatnonzero(np.diff(over.astype(int)))
    t = log["t"]
    runs = [t[b - 1] - t[a] for a, b in zip(edges[::2], edges[1::2], strict=True)]
    return float(max(runs, default=0.0))


def one(seed: int, sustained_s: float | None) -> dict:
    scene = SceneParams()
    model = TaskModel.learn(teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness),
                            sustained_s=sustained_s)  # fmt: skip
    out: dict = {"seed": seed}
    for name, case in (("nominal", SimCase()), ("x3mm", SimCase(offset_m=3e-3))):
        run = run_case(model, case)
        s = run.summary
        out[name] = {"stage_accuracy": s["stage_accuracy"], "success": s["success"],
                     "flagged": s["failure_detected"], "longest_over_s": longest_over(run.log)}  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--sustained-s", type=float, default=2.0, help="0: the rule off")
    args = ap.parse_args()
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(partial(one, sustained_s=args.sustained_s or None), range(args.seeds)))
    x3 = [r["x3mm"] for r in rows]
    summary = {
        "nominal_accuracy": [min(r["nominal"]["stage_accuracy"] for r in rows),
                             max(r["nominal"]["stage_accuracy"] for r in rows)],
        "x3mm_flagged": f"{sum(r['flagged'] for r in x3)}/{len(x3)}",
        "x3mm_succeeded": f"{sum(r['success'] for r in x3)}/{len(x3)}",
        "x3mm_unflagged_accuracy": [r["stage_accuracy"] for r in x3 if not r["flagged"]],
        "nominal_longest_over_s_max": max(r["nominal"]["longest_over_s"] for r in rows),
    }  # fmt: skip
    print(json.dumps({"summary": summary, "rows": rows}, indent=1, default=float))


if __name__ == "__main__":
    main()
