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
from tadmp.sim.case import SimCase, run_case

__all__ = [
    "Batch",
    "TrialSpec",
    "compute_trial",
    "load_result",
    "run_all",
    "run_batches",
    "trial",
    "write_result",
]

# columns kept per trial for the offline analyses (classification baselines, detector sweeps)
KEEP = ("t", "position", "velocity", "force", "stage", "gt_stage", "distance", "threshold", "mode",
        "command_position")  # fmt: skip


EVALUATION_STRATEGY = "spiral"
"""The executor's strategy rule of a trial that names none: the paper's spiral."""


@dataclass(frozen=True)
class TrialSpec:
    """One simulated execution of the evaluation: its experiment, its name, and the
    :class:`~tadmp.sim.case.SimCase` it runs."""

    experiment: str
    name: str
    case: SimCase = field(default_factory=lambda: SimCase(strategy=EVALUATION_STRATEGY))
    keep_arrays: bool = False

    @property
    def key(self) -> str:
        return f"{self.experiment}__{self.name}"


def trial(
    experiment: str,
    name: str,
    *,
    keep_arrays: bool = False,
    strategy: str = EVALUATION_STRATEGY,
    **case: Any,
) -> TrialSpec:
    """A trial whose case is given as :meth:`SimCase.in_mm <tadmp.sim.case.SimCase.in_mm>` takes
    it (``offset_mm``, ``goal_mm`` and the other fields by name)."""
    return TrialSpec(experiment, name, SimCase.in_mm(strategy=strategy, **case), keep_arrays)


def compute_trial(
    model: bytes, spec: TrialSpec
) -> tuple[dict[str, Any], dict[str, np.ndarray] | None]:
    """Run one trial on the bytes of a model file, in any process or on any machine; write nothing.

    Returns the result record and, when ``spec.keep_arrays``, the logged columns of :data:`KEEP`
    (float32). Deterministic: the same model and spec give the same result anywhere.
    """
    from tadmp.model import TaskModel

    task = TaskModel.from_bytes(model, source=f"model of trial {spec.key}")
    run = run_case(task, spec.case)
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
        futures = {}
        for i, blob, s in todo:
            fut = pool.submit(compute_trial, blob, s)
            if fut.done() and fut.exception() is None:
                store(i, s, fut.result())  # run here (one job): kept now, so that a rerun resumes
            else:
                futures[fut] = (i, s)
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
