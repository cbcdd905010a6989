"""Spinning and stopping the nodes (tadmp.ros2.launch): a signal ends the loop, it never raises
inside a callback."""

from __future__ import annotations

import os
import signal
import time

import pytest

pytest.importorskip("rclpy")

from tadmp.ros2 import launch


def test_the_first_signal_ends_the_spin_and_only_a_second_one_raises(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(40 + os.getpid() % 50))
    from rclpy.node import Node

    with launch._ros([]) as context:
        node = Node("tadmp_test_spin", context=context)
        calls = []

        def tick() -> None:  # a callback that the signal interrupts (it arrives in here)
            calls.append(time.monotonic())
            if len(calls) == 5:
                signal.raise_signal(signal.SIGINT)

        node.create_timer(0.002, tick)
        t0 = time.monotonic()
        launch._spin(node, context)  # returns on the signal, with no exception
        assert launch._STOP.is_set() and len(calls) >= 5 and time.monotonic() - t0 < 5.0
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)
        node.destroy_node()
    with launch._ros([]):
        assert not launch._STOP.is_set()  # a new run starts afresh


_CHILD = """
import os, sys, threading
from tadmp.ros2.launch import set_realtime_priority
set_realtime_priority(int(sys.argv[1]))
seen = []
t = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0)))
t.start(); t.join()
print(os.sched_getscheduler(0), os.sched_getparam(0).sched_priority, seen[0], os.SCHED_FIFO)
from tadmp.ros2.node import _scheduling
print(_scheduling().replace(" ", "_"))  # what the node's status says
"""


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux scheduling")
def test_a_realtime_priority_applies_to_the_thread_and_the_threads_it_starts():
    import subprocess
    import sys

    try:  # the permission is the machine's: without it the error must say what to allow
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except PermissionError:
        pytest.skip("this machine does not allow SCHED_FIFO (the refusal is tested below)")
    out = subprocess.run([sys.executable, "-c", _CHILD, "7"], capture_output=True, text=True,
                         check=True).stdout.split()  # fmt: skip
    policy, priority, thread_policy, fifo = map(int, out[:4])
    assert (policy, priority, thread_policy) == (fifo, 7, fifo)
    assert out[4] == "SCHED_FIFO_7"
    out = subprocess.run([sys.executable, "-c", _CHILD, "0"], capture_output=True, text=True,
                         check=True).stdout.split()  # fmt: skip
    assert int(out[0]) == os.SCHED_OTHER and out[4] == "normal"  # 0 leaves it alone


def test_a_realtime_priority_out_of_range_or_not_allowed_is_a_clear_error(monkeypatch):
    from tadmp.errors import ConfigError

    for bad in (-1, 100, 2.5, True):
        with pytest.raises(ConfigError, match="realtime priority"):
            launch.set_realtime_priority(bad)

    def refuse(*args):
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    with pytest.raises(ConfigError, match=r"ulimit -r 50.*--realtime-priority"):
        launch.set_realtime_priority(50)
