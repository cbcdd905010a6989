"""Simulator + executor speed: steps per second and real-time factor, in contact and overall.

Run: python benchmarks/sim_speed.py
Trains on a simulated demonstration, then executes the 3 mm misaligned case (a long spiral search
under contact) and times every 1 ms control tick (physics step + observation + executor step).
Prints one JSON object. A second, identical run also times the physics step alone (``mj_step``
inside ``env.step``): it bounds the real-time factor any controller could reach with this scene.
"""

from __future__ import annotations

import json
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
    ex = Executor(model)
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


def measure() -> dict[str, object]:
    """Time every tick of the 3 mm misaligned execution; see the module docstring."""
    scene = SceneParams()
    demo = teleop_demonstration(0, scene)
    model = TaskModel.learn(demo, stiffness=np.array(scene.stiffness))
    plain = _execute(model, scene, wrap_physics=False)
    timed = _execute(model, scene, wrap_physics=True)
    inc = plain["contact"]
    assert np.array_equal(inc, timed["contact"])  # the same deterministic run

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
        f"executor fast={plain['fast']}",
        "ticks": int(tick.size),
        "in_contact_ticks": int(inc.sum()),
        "status": plain["status"],
        "sim_plus_executor_in_contact": stats(tick[inc]),
        "sim_plus_executor_all": stats(tick),
        "env_step_in_contact": stats(env[inc]),
        "executor_in_contact": stats(tick[inc] - env[inc]),
        "mj_step_alone_in_contact": stats(timed["physics"][inc]),
    }


def main() -> None:
    print(json.dumps(measure(), indent=2))


if __name__ == "__main__":
    main()
