"""The payload watch in the simulator over several demonstrations: parts dropped during the
approach, against nominal runs under the same defaults.

Run: python benchmarks/dropped_parts.py [--seeds 0 1 2] [--jobs 2] [--json OUT]

For each simulated demonstration seed a model is learnt (as ``tadmp evaluate`` learns it). It
runs under the executor's defaults with the part dropped at 3, 8 and 13 s (noise seeds 21 and
22), and without a drop (noise seeds 1-4, and a 2 mm grasp offset in 4 directions, which can put
the part into the hole untouched). Prints, per seed, the outcomes, the delay from the drop to the
flag, and the largest |F| of a dropped run against the demonstration's largest |F|.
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


def _cases() -> list[SimCase]:
    cases = [SimCase(drop_s=d, seed=s) for d in DROPS_S for s in (21, 22)]
    cases += [SimCase(seed=s) for s in (1, 2, 3, 4)]
    cases += [SimCase.in_mm(offset_mm=2.0, direction_deg=a, seed=11) for a in (0.0, 90.0, 180.0, 270.0)]
    return cases


def _seed(seed: int) -> dict[str, object]:
    scene = SceneParams()
    model = TaskModel.learn(teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness))
    ends: dict[str, collections.Counter[str]] = {"dropped": collections.Counter(),
                                                 "nominal": collections.Counter()}  # fmt: skip
    delays, forces = [], []
    for case in _cases():
        s = run_case(model, case).summary
        end = s["abort_reason"] or ("done" if s["success"] else "done, short")
        if case.drop_s is None:
            ends["nominal"][end] += 1
            continue
        ends["dropped"][end] += 1
        forces.append(float(s["max_force_n"]))
        if s["abort_reason"] == "part_dropped":
            delays.append(float(s["detection_time_s"]) - case.drop_s)
    return {"seed": seed, "ends": {k: dict(v) for k, v in ends.items()},
            "delay_s": delays, "max_force_n": forces,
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
        d = r["delay_s"]
        print(f"seed {r['seed']}: dropped {r['ends']['dropped']}, nominal {r['ends']['nominal']}; "  # type: ignore[index]
              f"delay {min(d):.2f}-{max(d):.2f} s; |F| of a dropped run at most "  # type: ignore[arg-type]
              f"{max(r['max_force_n']):.2f} N (demonstration {r['demonstration_max_force_n']:.2f} N)")  # type: ignore[arg-type]
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump({"drops_s": DROPS_S, "seeds": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
