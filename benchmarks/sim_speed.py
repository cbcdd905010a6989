"""Simulator + executor speed: steps per second and real-time factor, in contact and overall.

Run: python benchmarks/sim_speed.py [--repeats 5]
Trains on a simulated demonstration, then executes the 3 mm misaligned case (a long spiral search
under contact) ``repeats`` times and times every 1 ms control tick (physics step + observation +
executor step), on one core (the process is pinned to one CPU). Prints one JSON object: the
statistics over all repeats, and the in-contact real-time factor of each repeat (this VM's speed
drifts by up to 1.5x within minutes). One more identical run also times the physics step alone
(``mj_step`` inside ``env.step``): it bounds the real-time factor any controller could reach with
this scene.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numpy as np

from tadmp import Executor, TaskModel
from tadmp.sim.env import PegInHoleEnv, SensorParams
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration


def _execute(model: TaskModel, scene: SceneParams, wrap_physics: bool) -> dict[str, object]:
    """One 3 mm misaligned execution, timing every tick; with ``wrap_physics`` the MuJoCo step
    inside ``env.step`` is timed too (the wrapper adds its own call to those ticks)."""
    env = PegInHoleEnv(scene.with_(grasp_offset=(0.003, 0.0)), SensorParams(), seed=1)
    ex = Executor(model, strategy="spiral")  # the long search under contact: the paper's
    obs = env.reset(model.dmp.start_)
    clock = time.perf_counter_ns
    physics_ns: list[int] = []
    if wrap_physics:
        step = env._step_fn

        def timed(m: object, d: object) -> None:
            a = clock()
            step(m, d)
            physics_ns.append(clock() - a)

        env._step_fn = timed
    tick_ns, env_ns, contact = [], [], []
    while env.t < 90.0 and not ex.finished:
        a = clock()
        cmd = ex.step(obs)
        b = clock()
        obs = env.step(cmd.position)
        c = clock()
        tick_ns.append(c - a)
        env_ns.append(c - b)
        contact.append(env.data.ncon > 0)
    return {"tick": np.asarray(tick_ns) / 1e3, "env": np.asarray(env_ns) / 1e3,
            "physics": np.asarray(physics_ns) / 1e3, "contact": np.asarray(contact),
            "status": ex.status.mode, "fast": ex.fast}  # fmt: skip


def measure(repeats: int = 5) -> dict[str, object]:
    """Time every tick of the 3 mm misaligned execution on one CPU; see the module docstring."""
    if not hasattr(os, "sched_setaffinity"):  # not Linux: unpinned
        return _measure(repeats, None)
    allowed = os.sched_getaffinity(0)
    cpu = max(allowed)
    os.sched_setaffinity(0, {cpu})
    try:
        return _measure(repeats, cpu)
    finally:
        os.sched_setaffinity(0, allowed)


def _measure(repeats: int, cpu: int | None) -> dict[str, object]:
    scene = SceneParams()
    demo = teleop_demonstration(0, scene)
    model = TaskModel.learn(demo, stiffness=np.array(scene.stiffness))
    runs = [_execute(model, scene, wrap_physics=False) for _ in range(max(1, repeats))]
    timed = _execute(model, scene, wrap_physics=True)
    for r in runs:  # the same deterministic run each time
        if not np.array_equal(r["contact"], timed["contact"]):
            raise RuntimeError("the repeated executions differ: the simulation is not deterministic")
    plain = {key: np.concatenate([r[key] for r in runs]) for key in ("tick", "env", "contact")}
    plain.update(status=runs[0]["status"], fast=runs[0]["fast"])
    inc = plain["contact"]

    def stats(x: np.ndarray) -> dict[str, float]:
        return {
            "median_us": float(np.median(x)),
            "p99_us": float(np.percentile(x, 99)),
            "steps_per_s": float(1e6 / np.mean(x)),
            "real_time_factor": float(1e3 / np.mean(x)),
        }

    tick, env = plain["tick"], plain["env"]
    return {
        "machine": f"{platform.machine()}, Python {platform.python_version()}, "
        f"executor fast={plain['fast']}, pinned to CPU {cpu}",
        "repeats": len(runs),
        "ticks": int(tick.size),
        "in_contact_ticks": int(inc.sum()),
        "in_contact_real_time_factor_each_repeat": [
            round(1e3 / float(np.mean(r["tick"][r["contact"]])), 1) for r in runs
        ],
        "status": plain["status"],
        "sim_plus_executor_in_contact": stats(tick[inc]),
        "sim_plus_executor_all": stats(tick),
        "env_step_in_contact": stats(env[inc]),
        "executor_in_contact": stats(tick[inc] - env[inc]),
        "mj_step_alone_in_contact": stats(timed["physics"][timed["contact"]]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=5, help="timed executions (default 5)")
    print(json.dumps(measure(ap.parse_args().repeats), indent=2))


if __name__ == "__main__":
    main()
