"""Simulator + executor speed: steps per second and real-time factor, in contact and overall.

Run: python benchmarks/sim_speed.py
Trains on a simulated demonstration, then executes the 3 mm misaligned case (a long spiral search
under contact) and times every 1 ms control tick (physics step + observation + executor step).
Prints one JSON object. The physics step alone (mj_step) is timed on copies of the contact states
for reference: it bounds the real-time factor any controller could reach with this scene.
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


def measure() -> dict[str, object]:
    """Time every tick of the 3 mm misaligned execution; see the module docstring."""
    scene = SceneParams()
    demo = teleop_demonstration(0, scene)
    model = TaskModel.learn(demo, stiffness=np.array(scene.stiffness))
    env = PegInHoleEnv(scene.with_(grasp_offset=(0.003, 0.0)), SensorParams(), seed=1)
    ex = Executor(model)
    obs = env.reset(model.dmp.start_)
    tick_ns, env_ns, mj_ns, contact = [], [], [], []
    mj, m, d = env._mj, env.model, env.data
    step = mj.mj_step
    while env.t < 90.0 and not ex.finished:
        a = time.perf_counter_ns()
        cmd = ex.step(obs)
        b = time.perf_counter_ns()
        obs = env.step(cmd.position)
        c = time.perf_counter_ns()
        tick_ns.append(c - a)
        env_ns.append(c - b)
        contact.append(d.ncon > 0)
        # the physics step alone, on a copy of the same state (not part of the tick above)
        if len(tick_ns) % 10 == 0:
            d2 = mj.MjData(m)
            d2.qpos[:], d2.qvel[:], d2.ctrl[:] = d.qpos, d.qvel, d.ctrl
            d2.qacc_warmstart[:] = d.qacc_warmstart
            mj.mj_forward(m, d2)
            e = time.perf_counter_ns()
            step(m, d2)
            mj_ns.append((time.perf_counter_ns() - e, d.ncon > 0))
    tick = np.asarray(tick_ns) / 1e3
    phys = np.asarray(env_ns) / 1e3
    inc = np.asarray(contact)
    mj_arr = np.array([x for x, cont in mj_ns if cont]) / 1e3

    def stats(x: np.ndarray) -> dict[str, float]:
        return {
            "median_us": float(np.median(x)),
            "p99_us": float(np.percentile(x, 99)),
            "steps_per_s": float(1e6 / np.mean(x)),
            "real_time_factor": float(1e3 / np.mean(x)),
        }

    return {
        "machine": f"{platform.machine()}, Python {platform.python_version()}, executor fast={ex.fast}",
        "ticks": int(tick.size),
        "in_contact_ticks": int(inc.sum()),
        "status": ex.status.mode,
        "sim_plus_executor_in_contact": stats(tick[inc]),
        "sim_plus_executor_all": stats(tick),
        "env_step_in_contact": stats(phys[inc]),
        "mj_step_alone_in_contact": stats(mj_arr),
    }


def main() -> None:
    print(json.dumps(measure(), indent=2))


if __name__ == "__main__":
    main()
