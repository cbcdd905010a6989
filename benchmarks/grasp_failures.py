"""The payload and slip watches in the simulator over several demonstrations: parts dropped
during the approach, parts that slide up in the fingers on the rim, against runs without either
under the same defaults.

Run: python benchmarks/grasp_failures.py [--seeds 0 1 2] [--jobs 2] [--json OUT]

For each simulated demonstration seed a model is learnt (as ``tadmp evaluate`` learns it). It
runs under the executor's defaults with the part dropped at 3, 8 and 13 s (noise seeds 21 and
22); with a grip of 2, 3 and 5 N on a part held 3 mm off in 4 directions (on the rim: the press
passes the grip); and with neither (noise seeds 1-4, and a 2 mm grasp offset in 4 directions,
which can put the part into the hole untouched, and the same 3 mm offsets with a rigid grasp,
which the search recovers). Prints, per seed and class, the outcomes, the delay from the drop to
the flag, and the largest |F| of a dropped or slipping run against the demonstration's.
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

DROPS_S = (3.0, 8.0, 13.0)


GRIPS_N = (2.0, 3.0, 5.0)
DIRECTIONS_DEG = (0.0, 90.0, 180.0, 270.0)


def _cases() -> list[SimCase]:
    cases = [SimCase(drop_s=d, seed=s) for d in DROPS_S for s in (21, 22)]
    cases += [SimCase.in_mm(offset_mm=3.0, direction_deg=a, grip_n=g, seed=21)
              for g in GRIPS_N for a in DIRECTIONS_DEG]  # fmt: skip
    cases += [SimCase(seed=s) for s in (1, 2, 3, 4)]
    cases += [SimCase.in_mm(offset_mm=2.0, direction_deg=a, seed=11) for a in DIRECTIONS_DEG]
    cases += [SimCase.in_mm(offset_mm=3.0, direction_deg=a, seed=21) for a in DIRECTIONS_DEG]
    return cases


def _seed(seed: int) -> dict[str, object]:
    scene = SceneParams()
    model = TaskModel.learn(teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness))
    ends: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    delays: list[float] = []
    forces: dict[str, list[float]] = collections.defaultdict(list)
    for case in _cases():
        s = run_case(model, case).summary
        end = s["abort_reason"] or ("done" if s["success"] else "done, short")
        kind = case.failure or "neither"
        ends[kind][end] += 1
        forces[kind].append(float(s["max_force_n"]))
        if s["abort_reason"] == "part_dropped" and case.drop_s is not None:
            delays.append(float(s["detection_time_s"]) - case.drop_s)
    return {"seed": seed, "ends": {k: dict(v) for k, v in ends.items()},
            "drop_delay_s": delays, "max_force_n": {k: max(v) for k, v in forces.items()},
            "demonstration_max_force_n": float(model.detector.max_force_n_)}  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(_seed, args.seeds))
    for r in rows:
        print(f"seed {r['seed']} (demonstration's largest |F| {r['demonstration_max_force_n']:.2f} N):")
        for kind, ends in r["ends"].items():  # type: ignore[attr-defined]
            print(f"  {kind}: {ends}; largest |F| {r['max_force_n'][kind]:.2f} N")  # type: ignore[index]
        d = r["drop_delay_s"]
        if d:
            print(f"  drop to flag: {min(d):.2f}-{max(d):.2f} s")  # type: ignore[arg-type]
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump({"drops_s": DROPS_S, "grips_n": GRIPS_N, "seeds": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
