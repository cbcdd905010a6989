"""Trials of ``tadmp evaluate``: picklable specs, a pure trial function, a resumable parallel runner.

A trial is a :class:`TrialSpec` (plain data); :func:`compute_trial` turns one and the bytes of a
model file into a result record and arrays, touching no file, so that any process pool or a Ray
cluster can run it; the driver stores the result (:func:`write_result`). A trial whose result
file exists is not run again.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from concurrent.futures import as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.config import SIM

__all__ = [
    "Batch",
    "TrialSpec",
    "compute_trial",
    "load_result",
    "run_all",
    "run_batches",
    "write_result",
]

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
    recovery_params: tuple[tuple[str, Any], ...] = ()
    strategy: str = "spiral"
    """The executor's strategy rule; the paper's experiments run the paper's spiral."""
    keep_arrays: bool = False
    fault: str | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def key(self) -> str:
        return f"{self.experiment}__{self.name}"


def compute_trial(
    model: bytes, spec: TrialSpec
) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """Run one trial on the bytes of a model file, in any process or on any machine; write nothing.

    Returns the result record and, when ``spec.keep_arrays``, the logged columns of :data:`KEEP`
    (float32). Deterministic: the same model and spec give the same result anywhere.
    """
    from tadmp.model import TaskModel
    from tadmp.sim.case import SimCase, run_case

    task = TaskModel.from_bytes(model, source=f"model of trial {spec.key}")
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
        recovery_params=spec.recovery_params,
        strategy=spec.strategy,
        fault=spec.fault,
    )
    run = run_case(task, case)
    record = {"spec": asdict(spec), "summary": run.summary}
    arrays = None
    if spec.keep_arrays:
        arrays = {name: np.asarray(run.log[name], dtype=np.float32) for name in KEEP}
    # through JSON, as a stored record reads back: a fresh and a resumed run give equal records
    return json.loads(json.dumps(record, default=float)), arrays


def write_result(
    out_dir: Path, spec: TrialSpec, record: dict[str, Any], arrays: dict[str, np.ndarray] | None
) -> None:
    """Store a trial's result: ``<key>.npz`` (the arrays, if any), then ``<key>.json``, each
    atomically; the JSON last, so that a record on disk always has its arrays."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if arrays is not None:
        with atomic_write(out_dir / f"{spec.key}.npz", "wb") as fh:
            np.savez_compressed(fh, **arrays)  # type: ignore[arg-type]
    with atomic_write(out_dir / f"{spec.key}.json", "w") as fh:
        json.dump(record, fh, default=float)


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


@dataclass(frozen=True)
class Batch:
    """Trials of one model: its file, the specs, the folder their results go to."""

    model_path: Path
    specs: Sequence[TrialSpec]
    out_dir: Path


def run_batches(
    batches: Sequence[Batch],
    *,
    jobs: int | None = None,
    ray: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, dict[str, Any]]]:
    """Run every trial of every batch not yet done, all in one pool; return each batch's records
    by trial key.

    The pool is :func:`tadmp.eval.cluster.trial_pool`: ``jobs`` local processes (all cores by
    default), or Ray tasks when ``ray`` is given (``"local"``: a local Ray instance; else the
    address of a cluster, e.g. ``"auto"``). The workers get the model's bytes and return their
    results; this process writes them, so the workers need no shared file system.
    """
    from tadmp.eval.cluster import trial_pool

    results: list[dict[str, dict[str, Any]]] = []
    todo: list[tuple[int, bytes, TrialSpec]] = []
    for i, b in enumerate(batches):
        b.out_dir.mkdir(parents=True, exist_ok=True)
        found: dict[str, dict[str, Any]] = {}
        blob = b.model_path.read_bytes()
        for s in b.specs:
            rec = load_result(b.out_dir, s)
            if rec is None:
                todo.append((i, blob, s))
            else:
                found[s.key] = rec
        results.append(found)
    total = sum(len(b.specs) for b in batches)
    done = total - len(todo)
    if progress:
        progress(done, total)
    if not todo:
        return results

    def store(i: int, spec: TrialSpec, out: tuple[dict[str, Any], Any]) -> None:
        nonlocal done
        write_result(batches[i].out_dir, spec, *out)
        results[i][spec.key] = out[0]
        done += 1
        if progress:
            progress(done, total)

    if ray is None and len(todo) == 1:
        jobs = 1  # in this process: no pool to start for one trial
    with trial_pool(jobs=jobs, ray=ray) as pool:
        futures = {pool.submit(compute_trial, blob, s): (i, s) for i, blob, s in todo}
        for fut in as_completed(futures):
            store(*futures[fut], fut.result())
    return results


def run_all(
    model_path: Path,
    specs: Sequence[TrialSpec],
    out_dir: Path,
    *,
    jobs: int | None = None,
    ray: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, dict[str, Any]]:
    """Run every trial of one model not yet done (see :func:`run_batches`)."""
    return run_batches([Batch(model_path, specs, out_dir)], jobs=jobs, ray=ray,
                       progress=progress)[0]  # fmt: skip
