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
