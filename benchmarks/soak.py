"""Soak: many simulated executions with random grasp offsets, directions, grasp yaws and seeds (and
a share of injected sensor faults, and a share of the scene's failures: an empty gripper, debris
10-20 mm down the hole, a fixture 3-10 mm higher or lower, a grasp tilted 1-5 deg, a controller
that clips its force at 3-5 N), through the
evaluate machinery (resumable, all cores), under the executor's default strategy rule. Not run in
CI.

Run: python benchmarks/soak.py [--n 1000] [--out tadmp-soak] [--jobs 2] [--fault-share 0.1]
                               [--failure-share 0.2]

Every run must end ``done``, or ``aborted`` with a reason, with no exception and no non-finite
command; the script prints and writes (``soak.json``) the counts and exits 1 otherwise. Runs that
end ``done`` with the part short of its depth (silent failures) are listed (``done_short``).
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.eval.trials import TrialSpec, run_all, trial
from tadmp.sim.case import SCENE_FAILURES
from tadmp.sim.faults import FAULT_KINDS
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration


def scene_failure(rng: np.random.Generator) -> dict[str, object]:
    """One of the scene's failures (tadmp.sim.case.SCENE_FAILURES) at a random size."""
    kind = str(rng.choice(SCENE_FAILURES))
    if kind == "no_peg":
        return {"peg": False}
    if kind == "dropped":  # any time: in the approach, on the rim, in the hole
        return {"drop_s": float(rng.uniform(1.0, 35.0))}
    if kind == "slip":  # the run's offset decides whether the press passes the grip
        return {"grip_n": float(rng.uniform(2.0, 8.0))}
    if kind == "blocked":
        return {"debris_mm": float(rng.uniform(10.0, 20.0))}
    if kind in ("fixture_high", "fixture_low"):
        sign = 1.0 if kind == "fixture_high" else -1.0
        return {"fixture_dz_mm": sign * float(rng.uniform(3.0, 10.0))}
    if kind == "light_contact":  # the controller clips its force; the run's offset sets the rim
        return {"press_limit_n": float(rng.uniform(3.0, 5.0))}
    axis = str(rng.choice(["roll_deg", "pitch_deg"]))
    return {axis: float(rng.uniform(1.0, 5.0)) * float(rng.choice([-1.0, 1.0]))}


def specs(n: int, fault_share: float, failure_share: float = 0.0, seed: int = 7) -> list[TrialSpec]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        fault = None
        if rng.random() < fault_share:
            kind = str(rng.choice(FAULT_KINDS))
            fault = kind if kind == "workspace" else f"{kind}@{rng.uniform(1, 35):.2f}:{rng.choice([0.005, 0.05, 0.2])}"
        failure = scene_failure(rng) if rng.random() < failure_share else {}
        out.append(trial(
            experiment="soak", name=f"{i:04d}",
            offset_mm=float(rng.uniform(0.0, 8.0)), direction_deg=float(rng.uniform(0.0, 360.0)),
            yaw_deg=float(rng.uniform(-10.0, 10.0)), strategy="auto",
            seed=int(rng.integers(1, 1_000_000)), fault=fault, **failure,
        ))  # fmt: skip
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--out", type=Path, default=Path("tadmp-soak"))
    ap.add_argument("--jobs", type=int, default=None)
    ap.add_argument("--fault-share", type=float, default=0.1)
    ap.add_argument("--failure-share", type=float, default=0.2)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    model_path = args.out / "model.npz"
    if not model_path.exists():
        model = TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness))
        model.save(model_path)
    todo = specs(args.n, args.fault_share, args.failure_share)
    t0 = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done % 50 == 0 or done == total:
            print(f"{done}/{total} runs, {time.perf_counter() - t0:.0f} s", flush=True)

    errors: list[str] = []
    try:
        results = run_all(model_path, todo, args.out / "trials", jobs=args.jobs, progress=progress)
    except Exception as exc:  # a soak reports what broke instead of dying with a traceback
        errors.append(f"{type(exc).__name__}: {exc}")
        results = {}
    ends: collections.Counter[str] = collections.Counter()
    bad: list[str] = []
    short: list[str] = []
    for spec in todo:
        rec = results.get(spec.key)
        if rec is None:
            continue
        s = rec["summary"]
        end = s["status"] if s["status"] == "done" else f"aborted: {s['abort_reason']}"
        tag = " (fault)" if spec.case.fault else ""
        if spec.case.failure:
            tag += f" ({spec.case.failure})"
        ends[end + tag] += 1
        if not s["finite_commands"] or (s["status"] == "aborted" and not s["abort_reason"]):
            bad.append(spec.key)
        if s["status"] not in ("done", "aborted"):
            bad.append(spec.key)
        if s["status"] == "done" and not s["success"]:
            short.append(spec.key)  # a silent failure: done, the part short of its depth
    plain = [s for s in todo if s.key in results and not s.case.fault and not s.case.failure]
    no_fault = [results[s.key]["summary"] for s in plain]
    by_offset = collections.defaultdict(list)
    for s in plain:
        by_offset[math.floor(s.case.offset_mm)].append(results[s.key]["summary"]["success"])
    report = {
        "runs": len(results),
        "requested": len(todo),
        "wall_s": round(time.perf_counter() - t0, 1),
        "exceptions": errors,
        "ends": dict(sorted(ends.items())),
        "bad_runs": bad,
        "done_short": short,
        "success_without_fault": sum(s["success"] for s in no_fault) / max(1, len(no_fault)),
        "success_by_offset_mm": {f"{k}-{k + 1}": round(float(np.mean(v)), 3) for k, v in sorted(by_offset.items())},
    }
    text = json.dumps(report, indent=2)
    print(text)
    with atomic_write(args.out / "soak.json", "w") as fh:
        fh.write(text + "\n")
    return 0 if not errors and not bad and len(results) == len(todo) else 1


if __name__ == "__main__":
    sys.exit(main())
