"""Where the rotational search stops working: grasp yaws and lateral offsets beyond the grid of
``tadmp evaluate``'s rotational section (|yaw| <= 10 deg, offsets <= 4 mm), under the executor's
default rule, through the evaluate machinery (resumable, all cores). Not run in CI.

Run: python benchmarks/rotational_limits.py [--out tadmp-rotational-limits] [--jobs 2]

Prints one JSON object: per case the outcome, how it ended and the recovery time.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from tadmp import TaskModel
from tadmp.eval.trials import TrialSpec, run_all, trial
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

YAWS = (-16.0, -14.0, -12.0, 12.0, 14.0, 16.0, 20.0)
OFFSETS = ((0.0, 0.0), (4.0, 45.0), (6.0, 0.0), (6.0, 135.0), (8.0, 90.0))


def specs() -> list[TrialSpec]:
    out = [trial("limits", f"yaw{yaw:+.0f}_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                     direction_deg=d, yaw_deg=yaw, seed=13, strategy="auto")
           for yaw in YAWS for off, d in OFFSETS[:2]]  # fmt: skip
    out += [trial("limits", f"yaw{yaw:+.0f}_{off:.0f}mm_{d:.0f}deg", offset_mm=off,
                      direction_deg=d, yaw_deg=yaw, seed=13, strategy="auto")
            for yaw in (0.0, 6.0) for off, d in OFFSETS[2:]]  # fmt: skip
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("tadmp-rotational-limits"))
    ap.add_argument("--jobs", type=int, default=None)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    model_path = args.out / "model.npz"
    if not model_path.exists():
        model = TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness))
        model.save(model_path)
    todo = specs()
    t0 = time.perf_counter()
    results = run_all(model_path, todo, args.out / "trials", jobs=args.jobs)
    rows = []
    for spec in todo:
        s = results[spec.key]["summary"]
        rows.append({"yaw_deg": spec.case.yaw_deg, "offset_mm": spec.case.offset_mm,
                     "direction_deg": spec.case.direction_deg, "success": s["success"],
                     "end": s["abort_reason"] or s["status"],
                     "recovery_s": round(s["recovery"]["duration_s"], 2),
                     "yaw_found_deg": round(s["recovery"]["yaw_deg"], 1)})  # fmt: skip
    print(json.dumps({"runs": rows, "wall_time_s": round(time.perf_counter() - t0, 1)}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
