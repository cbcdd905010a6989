"""How far a DMP resumed at the insertion's start passes its goal: from rest (what the executor's
resume did before session 32) against at the demonstrated velocity there (what a replay does now,
``ResumePlan.replays``).

A search that found the hole, or the entry watch, resumes the DMP at the start of the insertion
(``ResumePolicy``). From rest, the gains of eq. 1 are scaled by the whole demonstration's duration,
so a demonstration that moved there leaves a lag that decays over seconds and can carry the path
past the goal. Per model: the demonstration's velocity at the insertion start (along z), and the
lowest point of the path past the goal (along z, the way the insertion goes; positive: past it)
for the open-loop rollout itself, resumed from rest and resumed at the demonstrated velocity,
each from the demonstrated position at the insertion start, the goal unchanged.

Run: python benchmarks/resume_overshoot.py [--models FILE.npz ...] [--json OUT]
(default: the models of the scene's 5 simulated teleoperated demonstrations, learnt as
``tadmp evaluate`` learns them)
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write


def _scene_models(n: int) -> list[tuple[str, TaskModel]]:
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    k = np.array(SceneParams().stiffness)
    return [(f"scene demonstration {s}", TaskModel.learn(teleop_demonstration(s), stiffness=k))
            for s in range(n)]  # fmt: skip


def overshoot(model: TaskModel, dt: float = 1e-3) -> dict[str, float]:
    """The row of one model (mm, mm/s)."""
    dmp = model.dmp
    roll = dmp.rollout(dt=dt)
    i = int(np.searchsorted(roll.t, float(model.stage_starts[-1])))
    inward = float(np.sign(dmp.goal_[2] - dmp.start_[2])) or -1.0
    goal_z = float(dmp.goal_[2])

    def past(z: np.ndarray) -> float:
        return 1e3 * float(np.max(inward * (z - goal_z)))

    out = {"insertion_start_s": float(roll.t[i]), "velocity_z_mm_s": 1e3 * float(roll.velocity[i, 2]),
           "rollout_past_goal_mm": past(roll.position[i:, 2])}  # fmt: skip
    n = roll.t.shape[0] - i + int(2.0 / dt)
    for name, v in (("from_rest", None), ("at_demonstrated_velocity", roll.velocity[i].copy())):
        dmp.reset()
        dmp.resume(roll.position[i].copy(), v, time=float(roll.t[i]))
        z = np.array([dmp.step(dt)[0][2] for _ in range(n)])
        out[f"{name}_past_goal_mm"] = past(z)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--models", type=Path, nargs="+", default=None)
    ap.add_argument("--demos", type=int, default=5, help="scene demonstrations (without --models)")
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    models = ([(str(p), TaskModel.load(p)) for p in args.models] if args.models
              else _scene_models(args.demos))  # fmt: skip
    rows = []
    print("model | v_z at the insertion start [mm/s] | past the goal [mm]: rollout, from rest, "
          "at the demonstrated velocity")
    for name, m in models:
        r = {"model": name, **overshoot(m)}
        rows.append(r)
        print(f"{name} | {r['velocity_z_mm_s']:+.1f} | {r['rollout_past_goal_mm']:.2f}, "
              f"{r['from_rest_past_goal_mm']:.2f}, {r['at_demonstrated_velocity_past_goal_mm']:.2f}")
    if args.json:
        with atomic_write(args.json, "w") as fh:
            json.dump({"rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
