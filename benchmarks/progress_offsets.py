"""The progress watch against the grasp offsets that put a part into the hole without touching its
rim: how many such runs it stops, with and without its gap condition.

Run: python benchmarks/progress_offsets.py [--seeds 0 1 2] [--gap-mm 5] [--json OUT]

For each simulated demonstration seed a model is learnt (as ``tadmp evaluate`` learns it) and run
under the executor's defaults with grasp offsets of 1.5, 2, 2.5 and 3 mm in 8 directions (noise
seed 11), with the progress watch's ``progress_gap_m`` set to ``--gap-mm``; a tiny value (1e-6)
is the watch without its gap condition. Prints the outcomes per seed; every run went in with the
watch off (``--off``).
"""

from __future__ import annotations

import argparse
import collections
import json
import sys

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration

OFFSETS_MM = (1.5, 2.0, 2.5, 3.0)
DIRECTIONS_DEG = tuple(float(d) for d in range(0, 360, 45))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--gap-mm", type=float, default=5.0)
    ap.add_argument("--off", action="store_true", help="the progress watch off")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    settings = (("progress_slack_s", None),) if args.off else (("progress_gap_m", 1e-3 * args.gap_mm),)
    out: dict[str, object] = {"gap_mm": args.gap_mm, "off": args.off, "seeds": {}}
    scene = SceneParams()
    for seed in args.seeds:
        model = TaskModel.learn(teleop_demonstration(seed, scene), stiffness=np.array(scene.stiffness))
        counts: collections.Counter[str] = collections.Counter()
        stopped = []
        for off in OFFSETS_MM:
            for d in DIRECTIONS_DEG:
                s = run_case(model, SimCase.in_mm(offset_mm=off, direction_deg=d, seed=11,
                                                  executor_settings=settings)).summary  # fmt: skip
                end = s["abort_reason"] or ("done" if s["success"] else "done, short")
                counts[end] += 1
                if end != "done":
                    stopped.append({"offset_mm": off, "direction_deg": d, "end": end,
                                    "message": s["message"]})  # fmt: skip
        print(f"seed {seed}: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), flush=True)
        for r in stopped:
            print(f"  {r['offset_mm']} mm at {r['direction_deg']:.0f} deg: {r['end']}")
        out["seeds"][str(seed)] = {"counts": dict(counts), "stopped": stopped}  # type: ignore[index]
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
