"""Trials at scale: seconds of CPU per trial, throughput with local processes and with Ray tasks,
Ray's overhead per task and per trial, and the time for 10,000 trials on N cores extrapolated
from these measurements. Not run in CI.

Run: python benchmarks/trial_scale.py [--jobs 2] [--full] [--no-ray] [--out scale.json]

The trials are ``evaluate``'s (``--quick`` set by default: 33 trials of every kind; ``--full``
takes every 8th of the full set's 385) on the model of demonstration 0. Each way runs the same
trials into its own folder and the records are compared: Ray's must equal the local ones.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from tadmp import TaskModel
from tadmp._files import atomic_write
from tadmp.eval.cluster import LOCAL, RayPool
from tadmp.eval.experiments import build_specs
from tadmp.eval.trials import compute_trial, run_all
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--full", action="store_true", help="every 8th trial of the full evaluation")
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--tiny", type=int, default=400, help="empty Ray tasks for the task overhead")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()

    specs = build_specs(False, 20)[::8] if args.full else build_specs(True, 20)
    tmp = Path(tempfile.mkdtemp(prefix="tadmp-scale-"))
    model_path = tmp / "model.npz"
    TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness)).save(
        model_path
    )
    blob = model_path.read_bytes()
    n = len(specs)
    out: dict[str, object] = {"trials": n, "jobs": args.jobs, "full": args.full}

    compute_trial(blob, specs[0])  # the compiled kernels loaded once, as a long-lived worker has
    t0 = time.perf_counter()
    serial = {s.key: compute_trial(blob, s)[0] for s in specs}
    cpu_s = (time.perf_counter() - t0) / n
    out["cpu_s_per_trial"] = cpu_s
    print(f"{n} trials, one core in this process: {cpu_s:.3f} s a trial "
          f"({1 / cpu_s:.2f} trials/s/core)", flush=True)  # fmt: skip

    t0 = time.perf_counter()
    local = run_all(model_path, specs, tmp / "local", jobs=args.jobs)
    wall_local = time.perf_counter() - t0
    out["local_wall_s"] = wall_local
    out["local_trials_per_s"] = n / wall_local
    print(f"local processes ({args.jobs}): {wall_local:.1f} s, {n / wall_local:.2f} trials/s "
          f"(with starting the processes)", flush=True)  # fmt: skip
    assert local == serial, "local processes gave other records than this process"

    if not args.no_ray:
        t0 = time.perf_counter()
        pool = RayPool(LOCAL, num_cpus=args.jobs)
        start_s = time.perf_counter() - t0
        # the task overhead: many empty tasks, after each worker ran one
        [f.result() for f in [pool.submit(json.dumps, i) for i in range(2 * args.jobs)]]
        t0 = time.perf_counter()
        [f.result() for f in [pool.submit(json.dumps, i) for i in range(args.tiny)]]
        task_s = (time.perf_counter() - t0) / args.tiny
        t0 = time.perf_counter()
        on_ray = run_all(model_path, specs, tmp / "ray", ray=LOCAL)
        wall_ray = time.perf_counter() - t0
        pool.shutdown()
        assert on_ray == local, "Ray gave other records than local processes"
        # per trial: what Ray adds over local processes (both include their workers' start)
        overhead = (wall_ray - wall_local) * args.jobs / n
        out |= {"ray_start_s": start_s, "ray_task_overhead_s": task_s, "ray_wall_s": wall_ray,
                "ray_trials_per_s": n / wall_ray, "ray_overhead_s_per_trial": overhead,
                "ray_equal_to_local": True}  # fmt: skip
        print(f"Ray, local instance of {args.jobs} CPUs: start {start_s:.1f} s; an empty task "
              f"{1e3 * task_s:.2f} ms a task; the trials {wall_ray:.1f} s, {n / wall_ray:.2f} "
              f"trials/s; {overhead:+.3f} s of CPU a trial against local processes; records "
              f"equal to the local ones", flush=True)  # fmt: skip

    # 10,000 trials on N cores: the CPU per trial, spread over N, plus Ray's per-task cost
    rows = {}
    for cores in (2, 16, 64, 256):
        t = 10_000 * cpu_s / cores
        rows[str(cores)] = {"local_or_ideal_s": t}
        if not args.no_ray:
            rows[str(cores)]["ray_s"] = t + 10_000 * max(out["ray_overhead_s_per_trial"], 0.0) / cores  # type: ignore[call-overload]
    out["extrapolated_10k"] = rows
    for cores, r in rows.items():
        print(f"10,000 trials on {cores:>3} cores: {r['local_or_ideal_s'] / 60:.1f} min of "
              "trials" + (f", {r['ray_s'] / 60:.1f} min on Ray" if "ray_s" in r else ""))
    if args.out:
        with atomic_write(args.out, "w") as fh:
            fh.write(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
