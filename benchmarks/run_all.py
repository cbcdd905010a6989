"""tadmp benchmarks, side by side with the baselines a user would otherwise reach for.

Run: python benchmarks/run_all.py [--out benchmarks/results.json] [--quick]
Needs the test extra (scikit-learn, movement_primitives) and the sim extra (MuJoCo, numba).
Sections: online tick, batch classification, training, simulation, memory. Timings are medians of
repeats on this machine; every number lands in the JSON file.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
sys.path.insert(0, str(HERE))

from online_tick import percentiles, time_executor  # noqa: E402

from fake_robot import K  # noqa: E402
from synthetic import synthetic_demo  # noqa: E402
from tadmp import DMP, Executor, Observation, TaskModel  # noqa: E402
from tadmp._files import atomic_write  # noqa: E402
from tadmp.core.features import stage_features  # noqa: E402


def timed_ms(fn: Any, repeats: int = 5) -> float:
    fn()  # compiled kernels load from their cache, worker threads start: not part of the timing
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return float(np.median(out) * 1e3)


def online(demo: Any, model: TaskModel, n: int, runs: int) -> dict[str, Any]:
    from movement_primitives.dmp import DMP as MPDMP

    obs = [Observation(demo.t[i], demo.position[i], demo.velocity[i], demo.force[i]) for i in range(n)]
    res: dict[str, Any] = {}
    for fast in (True, False):
        ticks, _ = time_executor(model, obs, fast, runs=runs if fast else 1)
        res["tadmp_compiled" if fast else "tadmp_numpy"] = percentiles(ticks)
    res["ticks_compiled"] = runs * n
    # the baseline: scikit-learn predict_proba per sample + movement_primitives DMP.step
    clf = model.classifier
    X = (stage_features(demo.position, demo.force, demo.velocity, demo.goal) - clf.scaler_mean_) / clf.scaler_scale_
    mp = MPDMP(n_dims=3, execution_time=demo.duration, dt=0.001, n_weights_per_dim=200)
    mp.imitate(demo.t, demo.position)
    mp.configure(start_y=demo.position[0], goal_y=demo.goal)
    y, yd = demo.position[0].copy(), np.zeros(3)
    base = []
    for i in range(min(n, 5000)):
        a = time.perf_counter_ns()
        clf.qda_.predict_proba(X[i : i + 1])
        y, yd = mp.step(y, yd)
        base.append(time.perf_counter_ns() - a)
    res["baseline_sklearn_plus_movement_primitives"] = percentiles(base)
    res["ratio_baseline_over_tadmp"] = (
        res["baseline_sklearn_plus_movement_primitives"]["median_us"] / res["tadmp_compiled"]["median_us"]
    )
    res["ticks"] = n
    return res


def batch(demo: Any, model: TaskModel) -> dict[str, Any]:
    clf, det = model.classifier, model.detector
    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    Z = (X - clf.scaler_mean_) / clf.scaler_scale_

    def ours() -> None:
        pred = np.argmax(clf.predict_proba(X), axis=1)
        det.evaluate(demo.force, pred)

    return {
        "samples": int(X.shape[0]),
        "tadmp_posterior_plus_distances_ms": timed_ms(ours, 30),
        "tadmp_posterior_only_ms": timed_ms(lambda: clf.predict_proba(X), 30),
        "baseline_sklearn_predict_proba_ms": timed_ms(lambda: clf.qda_.predict_proba(Z), 30),
    }


def training(demo: Any) -> dict[str, Any]:
    from movement_primitives.dmp import DMP as MPDMP

    TaskModel.learn(demo)  # imports and caches once
    mp = MPDMP(n_dims=3, execution_time=demo.duration, dt=0.001, n_weights_per_dim=200)
    return {
        "tadmp_learn_ms": timed_ms(lambda: TaskModel.learn(demo), 3),
        "tadmp_dmp_fit_ms": timed_ms(lambda: DMP(n_basis=200).fit(demo.t, demo.position), 3),
        "baseline_movement_primitives_imitate_ms": timed_ms(lambda: mp.imitate(demo.t, demo.position), 3),
    }


def _rss_mb() -> float:
    """Resident set size of this process now (MB), from /proc."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1e3
    return float("nan")


def memory(model: TaskModel, minutes: float) -> dict[str, Any]:
    """A long execution: the log grows by its preallocated chunks and nothing else grows."""
    ex = Executor(model)
    n = int(minutes * 60_000)
    p = model.dmp.start_.copy()
    zero = np.zeros(3)
    rss = [_rss_mb()]
    for i in range(n):
        ex.step(Observation(i * 1e-3, p, zero, zero))
        if (i + 1) % 60_000 == 0:
            rss.append(_rss_mb())
    log = ex.log
    assert log is not None
    growth = rss[-1] - rss[0]
    return {
        "ticks": n,
        "log_mb": log.nbytes / 1e6,
        "log_bytes_per_tick": log.nbytes / n,
        "rss_mb_each_minute": rss,
        "rss_growth_mb": growth,
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=HERE / "results.json")
    ap.add_argument("--quick", action="store_true", help="fewer ticks, no simulation")
    args = ap.parse_args()
    demo = synthetic_demo()
    model = TaskModel.learn(demo, stiffness=K)
    out: dict[str, Any] = {"machine": f"{platform.machine()}, {platform.python_version()}, 2 cores"}
    out["online_tick"] = online(demo, model, 10_000 if args.quick else 38_000, 1 if args.quick else 3)
    out["batch_38s_1kHz"] = batch(demo, model)
    out["training_38s_1kHz"] = training(demo)
    if not args.quick:
        import sim_speed

        out["simulation"] = sim_speed.measure()
    out["memory_execution_log"] = memory(model, 1.0 if args.quick else 10.0)
    text = json.dumps(out, indent=2)
    with atomic_write(args.out, "w") as fh:
        fh.write(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
