"""Trials of ``tadmp evaluate``: picklable specs, a pure trial function, a resumable parallel runner.

A trial is a :class:`TrialSpec` (plain data); :func:`compute_trial` turns one and the bytes of a
model file into a result record and arrays, touching no file, so that any process pool or a Ray
cluster can run it; the driver stores the result (:func:`write_result`). A trial whose result
file exists is not run again.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from concurrent.futures import Executor as FuturesExecutor
from contextlib import ExitStack
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tadmp._files import atomic_write
from tadmp.sim.case import SimCase, run_case

__all__ = [
    "Batch",
    "TrialRunner",
    "TrialSpec",
    "compute_trial",
    "is_stored",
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


def is_stored(out_dir: Path, spec: TrialSpec) -> bool:
    """Whether a finished trial's files are in ``out_dir``: its record, and its arrays if kept."""
    if not (out_dir / f"{spec.key}.json").exists():
        return False
    return not spec.keep_arrays or (out_dir / f"{spec.key}.npz").exists()


def load_result(out_dir: Path, spec: TrialSpec) -> dict[str, Any] | None:
    """The stored record of a finished trial (:func:`is_stored`), or None."""
    if not is_stored(out_dir, spec):
        return None
    with open(out_dir / f"{spec.key}.json", encoding="utf-8") as fh:
        rec: dict[str, Any] = json.load(fh)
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


class TrialRunner:
    """Batches of trials submitted one at a time into one pool, each batch's records handed back
    once its last trial is in: between the calls, this process may prepare the next batch or
    analyse a finished one while the pool runs the others.

    The pool is :func:`tadmp.eval.cluster.trial_pool` (``jobs`` local processes, all cores by
    default, or Ray tasks when ``ray`` is given: ``"local"``, a local Ray instance, else the
    address of a cluster); it starts at the first trial to run, so none starts when every trial
    is stored. The workers get the model's bytes and return their results; this process writes
    them (:func:`write_result`), so the workers need no shared file system. A context manager:
    leaving it shuts the pool down. ``progress(done, total)`` is told each stored trial; ``total``
    is ``total`` if given, else the trials submitted so far.
    """

    def __init__(
        self,
        *,
        jobs: int | None = None,
        ray: str | None = None,
        total: int | None = None,
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        self._jobs, self._ray = jobs, ray
        self._total, self._progress = total, progress
        self._stack = ExitStack()
        self._pool: FuturesExecutor | None = None
        self._batches: list[Batch] = []
        self._records: list[dict[str, dict[str, Any]]] = []
        self._left: list[int] = []  # per batch, its trials not yet stored
        self._running: dict[Future[Any], tuple[int, TrialSpec]] = {}
        self._submitted = self._done = 0

    def __enter__(self) -> TrialRunner:
        return self

    def __exit__(self, *exc: object) -> None:
        self._stack.close()

    def submit(self, batch: Batch) -> int:
        """Read the stored records of ``batch``, send the rest of its trials to the pool; its
        index for :meth:`results`."""
        from tadmp.eval.cluster import trial_pool

        i = len(self._batches)
        batch.out_dir.mkdir(parents=True, exist_ok=True)
        found: dict[str, dict[str, Any]] = {}
        todo: list[TrialSpec] = []
        for s in batch.specs:
            rec = load_result(batch.out_dir, s)
            if rec is None:
                todo.append(s)
            else:
                found[s.key] = rec
        self._batches.append(batch)
        self._records.append(found)
        self._left.append(len(todo))
        self._submitted += len(batch.specs)
        self._done += len(found)
        self._tell()
        if not todo:
            return i
        if self._pool is None:
            self._pool = self._stack.enter_context(trial_pool(jobs=self._jobs, ray=self._ray))
        blob = batch.model_path.read_bytes()
        for s in todo:
            fut = self._pool.submit(compute_trial, blob, s)
            if fut.done() and fut.exception() is None:
                self._store(i, s, fut.result())  # run here (one job): kept now, so a rerun resumes
            else:
                self._running[fut] = (i, s)
        return i

    def results(self, i: int) -> dict[str, dict[str, Any]]:
        """Batch ``i``'s records by trial key, once every one is stored (those of other batches
        that end meanwhile are stored too); a trial that raised raises here."""
        while self._left[i]:
            finished, _ = wait(list(self._running), return_when=FIRST_COMPLETED)
            for fut in finished:
                self._store(*self._running.pop(fut), fut.result())
        return self._records[i]

    def _store(self, i: int, spec: TrialSpec, out: tuple[dict[str, Any], Any]) -> None:
        write_result(self._batches[i].out_dir, spec, *out)
        self._records[i][spec.key] = out[0]
        self._left[i] -= 1
        self._done += 1
        self._tell()

    def _tell(self) -> None:
        if self._progress:
            self._progress(self._done, self._total or self._submitted)


def run_batches(
    batches: Sequence[Batch],
    *,
    jobs: int | None = None,
    ray: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, dict[str, Any]]]:
    """Run every trial of every batch not yet done, all in one pool (:class:`TrialRunner`);
    return each batch's records by trial key. One trial to run runs in this process."""
    missing = sum(not is_stored(b.out_dir, s) for b in batches for s in b.specs)
    if ray is None and missing == 1:
        jobs = 1  # no pool to start for one trial
    total = sum(len(b.specs) for b in batches)
    with TrialRunner(jobs=jobs, ray=ray, total=total, progress=progress) as runner:
        for b in batches:
            runner.submit(b)
        return [runner.results(i) for i in range(len(batches))]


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
