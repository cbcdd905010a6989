"""Time one online tick of the executor, and check the fast posterior against scikit-learn.

Run: python benchmarks/online_tick.py [--runs 3]
Prints one JSON object: median and p99 of Executor.step (features + posterior + distance + DMP
step + mode logic + log row), the same with an orientation and a torque in the observations, the
6-DoF tick of a model with a learnt orientation (the commands follow it), the tick of a model with
the paper's one Gaussian per stage (tadmp's default: three phases), its parts, and the largest
|fast - predict_proba| difference.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from fake_robot import K
from synthetic import synthetic_demo, with_orientation
from tadmp import Executor, Observation, TaskModel
from tadmp.core.features import stage_features


def time_executor(
    model: TaskModel, obs: list[Observation], fast: bool, runs: int = 1
) -> tuple[list[int], bool]:
    """Nanoseconds of every Executor.step over ``obs``, ``runs`` executions one after the other
    (a fresh Executor each), and whether the kernels were used."""
    out = []
    for _ in range(runs):
        ex = Executor(model, fast=fast)
        for o in obs:
            a = time.perf_counter_ns()
            ex.step(o)
            out.append(time.perf_counter_ns() - a)
    return out, ex.fast


def time_lockstep(
    cases: dict[str, tuple[TaskModel, list[Observation]]], runs: int = 1
) -> dict[str, list[int]]:
    """Nanoseconds of every Executor.step of several executions run tick by tick side by side
    (one tick of each in turn): a host that changes speed during the run slows them alike."""
    out: dict[str, list[int]] = {name: [] for name in cases}
    for _ in range(runs):
        exs = {name: Executor(model) for name, (model, _obs) in cases.items()}
        n = min(len(obs) for _model, obs in cases.values())
        for i in range(n):
            for name, ex in exs.items():
                o = cases[name][1][i]
                a = time.perf_counter_ns()
                ex.step(o)
                out[name].append(time.perf_counter_ns() - a)
    return out


def percentiles(samples_ns: list[int]) -> dict[str, float]:
    a = np.asarray(samples_ns) / 1e3
    return {"median_us": float(np.median(a)), "p99_us": float(np.percentile(a, 99))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=3, help="executions of the 38 s demo (3: 114k ticks)")
    args = ap.parse_args()
    demo = synthetic_demo()
    t0 = time.perf_counter()
    model = TaskModel.learn(demo, stiffness=K)
    learn_s = time.perf_counter() - t0
    n = demo.n_samples
    obs = [Observation(demo.t[i], demo.position[i], demo.velocity[i], demo.force[i]) for i in range(n)]
    _, compiled = time_executor(model, obs[:10], fast=True)
    # side by side: the position-only tick; the same with a TCP orientation and a torque in every
    # observation (the commands then carry the orientation: the simulator's and a torque sensor's
    # case); a model with a learnt orientation (a 6-DoF recording), whose commands follow it
    q, tau = np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3)
    obs6 = [o._replace(orientation=q, torque=tau) for o in obs]
    demo6 = with_orientation(demo)
    model6 = TaskModel.learn(demo6, stiffness=K)
    obs_q = [o._replace(orientation=demo6.orientation[i]) for i, o in enumerate(obs)]
    one_phase = TaskModel.learn(demo, stiffness=K, phases=1)  # the paper's Gaussian per stage
    side = time_lockstep({"position": (model, obs), "orientation_torque": (model, obs6),
                          "six_dof": (model6, obs_q), "one_phase": (one_phase, obs)},
                         runs=args.runs)  # fmt: skip
    tick, tick6, tick_q = side["position"], side["orientation_torque"], side["six_dof"]
    ref_ticks, _ = time_executor(model, obs, fast=False)
    X = stage_features(demo.position, demo.force + 0.3, demo.velocity, demo.goal)
    clf = model.classifier
    per_class = clf.qda_.predict_proba((X - clf.scaler_mean_) / clf.scaler_scale_)
    ref = per_class.reshape(len(X), clf.n_stages_, -1).sum(axis=2)  # a stage: its phases
    err_batch = float(np.max(np.abs(clf.predict_proba(X) - ref)))
    err_online = float(max(np.max(np.abs(clf.update(X[i]) - ref[i])) for i in range(0, len(X), 37)))
    parts: dict[str, list[int]] = {"posterior": [], "distance": [], "dmp_step": []}
    model.dmp.reset()
    for i in range(0, n, 4):
        u = X[i]
        a = time.perf_counter_ns()
        post = clf.update(u)
        b = time.perf_counter_ns()
        model.detector.update(demo.force[i], int(np.argmax(post)))
        c = time.perf_counter_ns()
        model.dmp.step(1e-3)
        d = time.perf_counter_ns()
        parts["posterior"].append(b - a)
        parts["distance"].append(c - b)
        parts["dmp_step"].append(d - c)
    print(json.dumps({
        "machine": f"{platform.processor() or platform.machine()}, Python {platform.python_version()}",
        "ticks": len(tick),
        "executor_step": {**percentiles(tick), "compiled_kernels": compiled},
        "executor_step_with_orientation_and_torque": percentiles(tick6),
        "executor_step_6dof_learnt_orientation": percentiles(tick_q),
        "executor_step_one_phase_per_stage": percentiles(side["one_phase"]),
        "phases": model.classifier.phases,
        "side_by_side": "the four executor_step rows ran tick by tick side by side",
        "executor_step_numpy_reference": percentiles(ref_ticks),
        "speedup_median": float(np.median(ref_ticks) / np.median(tick)),
        "parts": {k: percentiles(v) for k, v in parts.items()},
        "posterior_max_abs_error_vs_sklearn": {"batch": err_batch, "online": err_online},
        "learn_s_including_rmse_rollout": learn_s,
    }, indent=2))  # fmt: skip


if __name__ == "__main__":
    main()
