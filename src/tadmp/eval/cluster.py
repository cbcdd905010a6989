"""Where the trials run: local processes (the default) or Ray tasks on a cluster.

Both are :class:`concurrent.futures.Executor`\\ s, so the evaluation and the tuner submit the same
pure trial function (:func:`tadmp.eval.trials.compute_trial`) to either and collect futures.

Ray is optional (``pip install 'tadmp[cluster]'``). ``--ray`` with no address starts a Ray
instance on this machine for the run: its processes talk over loopback only (127.0.0.1, no
dashboard, usage statistics off) and it ends with the run. ``--ray auto`` joins the cluster this
machine belongs to (``ray start`` before); ``--ray ray://HOST:10001`` a remote one through Ray
Client. A cluster's workers need tadmp installed; they need no shared file system: a task gets
the model's bytes and returns its result, which the driver writes.
"""

from __future__ import annotations

import multiprocessing
import os
import re
from collections.abc import Callable, Iterator
from concurrent.futures import Executor, Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

from tadmp.errors import ConfigError

__all__ = ["LOCAL", "InProcess", "RayPool", "check_address", "trial_pool"]

LOCAL = "local"
"""The ``ray`` address that starts a Ray instance on this machine, for this run only."""

_ADDRESS = re.compile(r"^(local|auto|ray://[^\s/]+:\d+|[A-Za-z0-9_.-]+:\d+)$")


def check_address(address: str) -> str:
    """``address`` if it is a Ray address (``local``, ``auto``, ``ray://HOST:PORT`` or
    ``HOST:PORT``); else a :class:`ConfigError` (``--ray model.npz`` took the model file)."""
    if not _ADDRESS.match(address):
        raise ConfigError(
            f"{address!r} is not a Ray address: give 'auto', 'ray://HOST:PORT' or HOST:PORT, or "
            "nothing for a local instance (write --ray=ADDRESS, or put --ray after the files)"
        )
    return address


class RayPool(Executor):
    """A :class:`~concurrent.futures.Executor` whose tasks are Ray tasks of one CPU each.

    ``address``: :data:`LOCAL` starts a local instance of ``num_cpus`` CPUs (all cores by default)
    on loopback; anything else is given to ``ray.init`` (``"auto"``, ``"ray://host:port"``). A
    process already connected to Ray keeps its connection, and it is not shut down at the end.
    The loopback settings are environment variables that Ray reads when it is first imported: in
    a process that imported Ray before, a local instance takes Ray's default node address.
    """

    def __init__(self, address: str = LOCAL, *, num_cpus: int | None = None) -> None:
        check_address(address)
        if num_cpus is not None and num_cpus < 1:
            raise ConfigError(f"num_cpus must be at least 1, got {num_cpus}")
        if address == LOCAL:
            # set before Ray is imported: its constants read them once. A cluster-less instance
            # binds 127.0.0.1 (not the address the default route would pick) and reports nothing
            os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
            os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
        try:
            import ray
        except ImportError as exc:
            raise ConfigError(
                "--ray needs Ray: pip install 'tadmp[cluster]' (or leave --ray out to run the "
                "trials in local processes)"
            ) from exc
        self._ray = ray
        self._remote: dict[Callable[..., Any], Any] = {}
        self._owned = not ray.is_initialized()
        if self._owned:
            options: dict[str, Any] = {"logging_level": "warning", "log_to_driver": False}
            if address == LOCAL:
                options |= {"num_cpus": num_cpus or os.cpu_count() or 1,
                            "include_dashboard": False}  # fmt: skip
            try:
                ray.init(address=address, **options)
            except (ConnectionError, ValueError, RuntimeError) as exc:
                raise ConfigError(f"cannot reach the Ray cluster at {address!r}: {exc}") from None
        self.address = address

    @property
    def cpus(self) -> int:
        """CPUs the cluster offers (tasks running at once)."""
        return int(self._ray.cluster_resources().get("CPU", 0))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` as a Ray task of one CPU; its future."""
        remote = self._remote.get(fn)
        if remote is None:
            remote = self._remote[fn] = self._ray.remote(num_cpus=1)(fn)
        future: Future[Any] = remote.remote(*args, **kwargs).future()
        return future

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """End the Ray instance this pool started (a connection it found is left open)."""
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False


class InProcess(Executor):
    """An :class:`~concurrent.futures.Executor` that runs each task in this process when it is
    submitted (``jobs=1``: no process to start)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        future: Future[Any] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # the caller's result() raises it, as a pool's would
            future.set_exception(exc)
        return future


@contextmanager
def trial_pool(*, jobs: int | None = None, ray: str | None = None) -> Iterator[Executor]:
    """The executor trials run in: ``jobs`` local processes (all cores by default; one: this
    process), or Ray tasks when ``ray`` is an address (:data:`LOCAL`: a local instance of
    ``jobs`` CPUs)."""
    if jobs is not None and jobs < 1:
        raise ConfigError(f"jobs must be at least 1, got {jobs}")
    if ray is None and jobs == 1:
        yield InProcess()
        return
    if ray is not None:
        pool = RayPool(ray, num_cpus=jobs)
        try:
            yield pool
        finally:
            pool.shutdown()
        return
    # fresh interpreters, not forks: a fork of a process whose compiled kernels already run an
    # OpenMP thread pool (numba's parallel batch kernels) dies in the child
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=jobs or os.cpu_count() or 1, mp_context=context) as p:
        yield p
