"""Trials of ``tadmp evaluate``: picklable specs, a pure trial function, a resumable parallel runner.

A trial is a :class:`TrialSpec` (plain data); :func:`run_trial` turns one into a result record and
arrays, touching nothing but its own output file, so that any process pool (or a distributed
engine later) can run it. A trial whose result file exists is not run again.
"""

from __future__ import annotations

import json
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.config import SIM

__all__ = ["TrialSpec", "load_result", "run_all", "run_trial"]

# columns kept per trial for the offline analyses (classification baselines, detector sweeps)
KEEP = ("t", "position", "velocity", "force", "stage", "gt_stage", "distance", "threshold", "mode")


@dataclass(frozen=True)
class TrialSpec:
    """One simulated execution of the evaluation."""

    experiment: str
    name: str
    offset_mm: float = 0.0
    direction_deg: float = 0.0
    yaw_deg: float = 0.0
    goal_mm: tuple[float, float, float] | None = None
    friction: float = SIM.friction
    noise_n: float = SIM.noise_n
    seed: int = SIM.seed
    recovery: bool = True
    spiral: tuple[tuple[str, Any], ...] = ()
    strategy: str = "spiral"
    """The executor's strategy rule; the paper's experiments run the paper's spiral."""
    keep_arrays: bool = False
    fault: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        return f"{self.experiment}__{self.name}"


def run_trial(model_path: str, spec: TrialSpec, out_dir: str) -> dict[str, Any]:
    """Run one trial (in any process) and write ``<key>.json`` (+ ``<key>.npz``) atomically."""
    from tadmp.eval.simrun import SimCase, run_case
    from tadmp.model import TaskModel

    model = TaskModel.load(model_path)
    goal = None if spec.goal_mm is None else tuple(1e-3 * v for v in spec.goal_mm)
    case = SimCase(
        offset_m=1e-3 * spec.offset_mm,
        direction_deg=spec.direction_deg,
        yaw_deg=spec.yaw_deg,
        goal=goal,  # type: ignore[arg-type]
        friction=spec.friction,
        noise_n=spec.noise_n,
        seed=spec.seed,
        recovery=spec.recovery,
        spiral=spec.spiral,
        strategy=spec.strategy,
        fault=spec.fault,
    )
    run = run_case(model, case)
    record = {"spec": asdict(spec), "summary": run.summary}
    out = Path(out_dir)
    if spec.keep_arrays:
        arrays = {name: np.asarray(run.log[name], dtype=np.float32) for name in KEEP}
        with atomic_write(out / f"{spec.key}.npz", "wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]
    with atomic_write(out / f"{spec.key}.json", "w") as fh:
        json.dump(record, fh, default=float)
    return record


def load_result(out_dir: Path, spec: TrialSpec) -> dict[str, Any] | None:
    """The stored record of a finished trial, or None."""
    path = out_dir / f"{spec.key}.json"
    if not path.exists():
        return None
    with open(path, encoding="utf-8") as fh:
        rec: dict[str, Any] = json.load(fh)
    if spec.keep_arrays and not (out_dir / f"{spec.key}.npz").exists():
        return None
    return rec


def load_arrays(out_dir: Path, spec: TrialSpec) -> dict[str, np.ndarray]:
    with np.load(out_dir / f"{spec.key}.npz", allow_pickle=False) as z:
        return {k: z[k].astype(np.float64) for k in z.files}


def run_all(
    model_path: Path,
    specs: Sequence[TrialSpec],
    out_dir: Path,
    *,
    jobs: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every trial not yet done, ``jobs`` processes at a time (all cores by default)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, Any]] = {}
    todo = []
    for s in specs:
        rec = load_result(out_dir, s)
        if rec is None:
            todo.append(s)
        else:
            results[s.key] = rec
    n_jobs = max(1, jobs or os.cpu_count() or 1)
    done = len(results)
    if progress:
        progress(done, len(specs))
    if n_jobs == 1 or len(todo) <= 1:
        for s in todo:
            results[s.key] = run_trial(str(model_path), s, str(out_dir))
            done += 1
            if progress:
                progress(done, len(specs))
    else:
        # fresh interpreters, not forks: a fork of a process whose compiled kernels already run
        # an OpenMP thread pool (numba's parallel batch kernels) dies in the child
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=n_jobs, mp_context=context) as pool:
            futures = {pool.submit(run_trial, str(model_path), s, str(out_dir)): s for s in todo}
            for fut in as_completed(futures):
                s = futures[fut]
                results[s.key] = fut.result()
                done += 1
                if progress:
                    progress(done, len(specs))
    return results
