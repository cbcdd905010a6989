"""Tilted grasps with and without the wedge rule: does the tilt search add anything over the
executor's other answers to a part wedged in the hole?

Per simulated demonstration (each its own model, as ``tadmp evaluate`` learns them), every grasp
tilt of the grid (pitch and roll, both signs, at 4 and 5 deg, and pitch at 1 and 3 deg) runs
twice under the default strategy rule: as the executor runs it by default (``wedge_ratio`` set: a
part pressing sideways deep in the hole is wedged, and the tilt search frees it), and with
``wedge_ratio`` none, the baseline (a failure deep in the hole aborts ``blocked``, a part held
short ends ``goal_not_reached``, elsewhere the lateral or rotational search). Two noise seeds
each. Resumable (the trials are kept in ``OUT/trials``).

Writes (``--json``) and prints, per tilt and rule: runs, how many went in (the simulator's ground
truth), how the others ended, how many ran the tilt search and its median time, and the largest
|F|.

Run: python benchmarks/tilt_recovery.py [--out tadmp-tilt] [--demos 5] [--jobs 2] [--json OUT]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.eval.trials import Batch, TrialSpec, run_batches, trial
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

TILTS: tuple[tuple[str, float], ...] = (
    ("pitch_deg", 1.0), ("pitch_deg", 3.0),
    *((axis, sign * size) for size in (4.0, 5.0) for axis in ("pitch_deg", "roll_deg")
      for sign in (1.0, -1.0)),
)  # fmt: skip
"""The grid's grasp tilts: (axis, deg)."""

RULES = {"tilt search": (), "without (baseline)": (("wedge_ratio", None),)}
"""The executor's settings of each rule."""

SEEDS = (21, 22)


def specs() -> list[TrialSpec]:
    out = []
    for settings in RULES.values():
        for axis, deg in TILTS:
            for seed in SEEDS:
                name = f"{'tilt' if not settings else 'base'}_{axis[:-4]}{deg:+g}_s{seed}"
                out.append(trial("tilt", name, strategy="auto", seed=seed, executor_settings=settings,
                                 **{axis: deg}))  # fmt: skip
    return out


def _rule(spec: TrialSpec) -> str:
    return next(r for r, s in RULES.items() if tuple(spec.case.executor_settings) == s)


def _tilt(spec: TrialSpec) -> str:
    c = spec.case
    return f"pitch {c.pitch_deg:+g} deg" if c.pitch_deg else f"roll {c.roll_deg:+g} deg"


def summarise(rows: list[tuple[TrialSpec, dict[str, Any]]]) -> dict[str, Any]:
    groups: dict[tuple[str, str], list[dict[str, Any]]] = collections.defaultdict(list)
    for spec, s in rows:
        groups[(_tilt(spec), _rule(spec))].append(s)
    table = []
    for (tilt, rule), runs in sorted(groups.items()):
        tilted = [
            s
            for s in runs
            if s["recovery"].get("strategy") == "tilt" and s["recovery"]["attempted"]
        ]
        times = [s["recovery"]["duration_s"] for s in tilted if s["recovery"]["succeeded"]]
        others = collections.Counter(
            s["status"] if s["status"] == "done" else s["abort_reason"]
            for s in runs
            if not s["success"]
        )
        table.append({"tilt": tilt, "rule": rule, "runs": len(runs), "went_in": sum(s["success"] for s in runs),
                      "others": dict(others), "tilt_searches": len(tilted),
                      "tilt_search_median_s": None if not times else round(float(np.median(times)), 2),
                      "max_force_n": round(max(s["max_force_n"] for s in runs), 2)})  # fmt: skip
    total = {rule: {"runs": sum(r["runs"] for r in table if r["rule"] == rule),
                    "went_in": sum(r["went_in"] for r in table if r["rule"] == rule)}
             for rule in RULES}  # fmt: skip
    return {"rows": table, "total": total}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("tadmp-tilt"))
    ap.add_argument("--demos", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scene = SceneParams()
    batches = []
    todo = specs()
    for seed in range(args.demos):
        path = args.out / f"model_demo{seed}.npz"
        if not path.exists():
            TaskModel.learn(
                teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness)
            ).save(path)
        batches.append(Batch(path, todo, args.out / "trials" / f"demo{seed}"))
    t0 = time.perf_counter()
    results = run_batches(batches, jobs=args.jobs)
    rows = [(spec, res[spec.key]["summary"]) for res in results for spec in todo if spec.key in res]
    report = {"demos": args.demos, "seeds": list(SEEDS), "wall_s": round(time.perf_counter() - t0, 1),
              **summarise(rows)}  # fmt: skip
    text = json.dumps(report, indent=2)
    print(text)
    if args.json is not None:
        with atomic_write(args.json, "w") as fh:
            fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
