"""Start, spin and end the ROS 2 nodes: what ``tadmp ros2 run / sim / record`` do.

Each function initialises rclpy with the given ``--ros-args``, spins until Ctrl-C or SIGTERM (or
the node's own end), shuts down cleanly and returns a summary dict.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from tadmp.data.bag import BagTopics
from tadmp.errors import ConfigError
from tadmp.ros2.messages import import_rclpy

__all__ = [
    "check_robot",
    "record_bag",
    "run_executor_node",
    "run_sim_node",
    "set_realtime_priority",
]

_STOP = threading.Event()
"""Set by Ctrl-C or SIGTERM: the spinning loops end at their next turn."""


def set_realtime_priority(priority: int) -> None:
    """Run this thread, and every thread it starts afterwards, under Linux's ``SCHED_FIFO`` at
    ``priority`` (1-99; 0 leaves the scheduling alone).

    Called before rclpy starts, so the middleware's receive threads and the events executor
    inherit it, as a real-time controller manager runs (ros2_control's at 50): it keeps a 1 kHz
    loop's latency tail short on a loaded machine. It needs the permission: root, ``CAP_SYS_NICE`` or an ``rtprio``
    limit (``ulimit -r``); without it a :class:`~tadmp.errors.ConfigError` says so, rather than a
    loop that silently runs without it.
    """
    if isinstance(priority, bool) or int(priority) != priority:
        raise ConfigError(f"realtime priority must be a whole number 0-99, got {priority!r}")
    priority = int(priority)
    if priority == 0:
        return
    if not hasattr(os, "sched_setscheduler"):
        raise ConfigError("a realtime priority needs Linux's SCHED_FIFO; this system has none")
    top = os.sched_get_priority_max(os.SCHED_FIFO)
    if not 1 <= priority <= top:
        raise ConfigError(f"realtime priority must be 1-{top} (0: off), got {priority}")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        raise ConfigError(
            f"this process may not run at realtime priority {priority} (SCHED_FIFO): allow it "
            f"('ulimit -r {priority}', an rtprio line in /etc/security/limits.conf, or "
            "CAP_SYS_NICE), or leave --realtime-priority out"
        ) from None


@contextlib.contextmanager
def _ros(ros_args: Sequence[str], realtime_priority: int = 0) -> Iterator[Any]:
    """rclpy initialised for this process. Ctrl-C and SIGTERM set :data:`_STOP`, which ends the
    spinning loops within one turn (50 ms); a second one raises KeyboardInterrupt. rclpy's own
    handlers are off: they would not end a loop of ``spin_once``. The first signal must not raise:
    it arrives while the events executor runs a callback from C++, where a KeyboardInterrupt
    becomes rclpy's "Unable to convert call argument '0'" RuntimeError and the process dies
    without its summary. ``realtime_priority``: :func:`set_realtime_priority`, before rclpy
    starts its threads."""
    set_realtime_priority(realtime_priority)
    rclpy = import_rclpy()
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    rclpy.init(args=["tadmp", *ros_args], context=context,
               signal_handler_options=SignalHandlerOptions.NO)  # fmt: skip

    _STOP.clear()

    def _interrupt(signum: int, frame: Any) -> None:
        if _STOP.is_set():  # the second one: the user insists
            raise KeyboardInterrupt
        _STOP.set()

    previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield context
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        with contextlib.suppress(Exception):
            context.try_shutdown()


def _executor(context: Any) -> Any:
    """rclpy's events executor (callbacks dispatched from C++, several times less overhead per
    message than the Python executors: it is what lets Python keep up with three 1 kHz streams),
    or the single-threaded one where it is missing."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - older rclpy
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def _spin(node: Any, context: Any, until: Callable[[], bool] | None = None) -> None:
    from rclpy.executors import ExternalShutdownException

    executor = _executor(context)
    executor.add_node(node)
    try:
        while context.ok() and not _STOP.is_set() and not (until is not None and until()):
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError:
        if not _STOP.is_set():  # an insisting Ctrl-C inside a callback: stopping anyway
            raise
    finally:
        executor.remove_node(node)
        executor.shutdown(timeout_sec=0.5)


def run_executor_node(
    model_path: str | os.PathLike[str] | None,
    ros_args: Sequence[str] = (),
    overrides: dict[str, Any] | None = None,
    realtime_priority: int = 0,
) -> dict[str, Any]:
    """Run the executor node until stopped (or, with ``exit_on_finish``, until the execution
    ends); return its last status. ``realtime_priority``: :func:`set_realtime_priority`."""
    with _ros(ros_args, realtime_priority) as context:
        from rclpy.parameter import Parameter

        from tadmp.ros2.node import ExecutorNode

        params = dict(overrides or {})
        if model_path is not None:
            params["model_path"] = str(model_path)
        node = ExecutorNode(
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
            context=context,
        )
        try:

            def finished() -> bool:
                return (node.exit_on_finish and node.finished_at is not None
                        and time.monotonic() - node.finished_at > 0.3)  # fmt: skip

            _spin(node, context, until=finished)
            node.publish_status()
            return node.status()
        finally:
            node.destroy_node()


def run_sim_node(
    ros_args: Sequence[str] = (),
    overrides: dict[str, Any] | None = None,
    realtime_priority: int = 0,
) -> dict[str, Any]:
    """Run the simulated robot until stopped; return its final ground truth.
    ``realtime_priority``: :func:`set_realtime_priority` (a real robot's driver runs so)."""
    with _ros(ros_args, realtime_priority) as context:
        from rclpy.parameter import Parameter

        from tadmp.ros2.sim_node import SimNode

        node = SimNode(
            parameter_overrides=[Parameter(k, value=v) for k, v in (overrides or {}).items()],
            context=context,
        )
        try:
            node.start_publishing()
            _spin(node, context)
        finally:
            node.stop_publishing()
            state = node.state()
            node.destroy_node()
        return state


def record_bag(
    out: str | os.PathLike[str],
    *,
    duration_s: float | None = None,
    topics: BagTopics | None = None,
    ros_args: Sequence[str] = (),
    stiffness: Sequence[float] | None = None,
) -> dict[str, Any]:
    """Record into the bag ``out`` for ``duration_s`` seconds (or until Ctrl-C / SIGTERM);
    ``stiffness`` (N/m), the controller's, is stored for training."""
    with _ros(ros_args) as context:
        from tadmp.ros2.record import BagRecorder

        recorder = BagRecorder(out, topics=topics, stiffness=stiffness, context=context)
        t0 = time.monotonic()
        try:
            with recorder:
                _spin(recorder, context, until=None if duration_s is None
                      else (lambda: time.monotonic() - t0 >= duration_s))  # fmt: skip
        finally:
            recorder.destroy_node()
        return {"out": str(out), "duration_s": time.monotonic() - t0, "messages": recorder.counts}


def check_robot(
    *,
    duration_s: float = 3.0,
    sensor: Any = None,
    model_path: str | os.PathLike[str] | None = None,
    config: Any = None,
    sign_s: float | None = None,
    tare: bool = False,
    prompt: Callable[[str], None] = print,
    ros_args: Sequence[str] = (),
) -> dict[str, Any]:
    """Listen to the robot for ``duration_s`` (then, with ``sign_s``, ``prompt`` the user to
    press the tool and listen that long again) and judge the streams
    (:func:`tadmp.ros2.check.judge`): ``{"passed": bool, "items": [...]}``."""
    from tadmp.model import TaskModel

    model = None if model_path is None else TaskModel.load(model_path)
    with _ros(ros_args) as context:
        from tadmp.ros2.check import CheckNode, judge, listen

        node = CheckNode(context=context)
        executor = _executor(context)
        executor.add_node(node)
        try:
            listen(node, lambda: executor.spin_once(timeout_sec=0.05), duration_s)
            if sign_s is not None:
                prompt(f"press the tool down onto a surface (or lift it from below) now, for "
                       f"{sign_s:g} s: Fz must rise")  # fmt: skip
                node.pressing = True
                listen(node, lambda: executor.spin_once(timeout_sec=0.05), sign_s)
        finally:
            executor.remove_node(node)
            executor.shutdown(timeout_sec=0.5)
            heard = node.heard
            node.destroy_node()
    items = judge(heard, sensor=sensor, model=model, config=config, sign_check=sign_s is not None,
                  tare=tare)  # fmt: skip
    return {"passed": all(it.ok for it in items),
            "items": [{"name": it.name, "ok": it.ok, "detail": it.detail} for it in items],
            "messages": {k: len(v) for k, v in heard.stamps.items()}}  # fmt: skip
