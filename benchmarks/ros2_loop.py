"""ROS 2 loop over loopback: rate held and command latency, over 10 s of a nominal insertion.

Run: python benchmarks/ros2_loop.py [--seconds 10] [--out benchmarks/ros2_loop.json]
Needs the ros2 and sim extras. Starts ``tadmp ros2 sim`` and ``tadmp ros2 run`` as two processes
(discovery on this host only, a ROS domain of their own), lets the execution run 3 s, then reads
over the next ``--seconds``:
- the executor node's own figures (status topic): ticks a second, and the latency from the wrench
  message's stamp to the publication of the command it caused (median, p99);
- what a listener in this process counts: commands a second (it does not subscribe to the 1 kHz
  sensor streams: a third Python subscriber to them costs this 2-core machine about 200 ticks a
  second).
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DOMAIN = str(150 + os.getpid() % 50)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = DOMAIN
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


def train(folder: Path) -> Path:
    from tadmp import TaskModel
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    model = TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness))
    path = folder / "model.npz"
    model.save(path)
    return path


def measure(seconds: float, mode: str) -> dict:
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    folder = Path(tempfile.mkdtemp(prefix="tadmp-ros2-bench-"))
    model = train(folder)
    window = int(seconds * 1000)
    cli = [sys.executable, "-m", "tadmp.cli", "ros2"]
    sim = subprocess.Popen([*cli, "sim", "--model", str(model)], stderr=subprocess.DEVNULL)
    ex = subprocess.Popen([*cli, "run", str(model), "--autostart", "--command-mode", mode,
                           "--ros-args", "-p", f"stats_window:={window}"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    rclpy.init()
    node = rclpy.create_node("tadmp_bench_listener")
    counts = {"command": 0}
    status: list[dict] = []
    cmd_type, cmd_topic = (PoseStamped, "target_frame") if mode == "pose" else (TwistStamped, "target_twist")

    def count(key):
        def cb(_msg) -> None:
            counts[key] += 1

        return cb

    node.create_subscription(cmd_type, cmd_topic, count("command"), 10)
    node.create_subscription(String, "status", lambda m: status.append(json.loads(m.data)), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and not any(s.get("ticks", 0) > 0 for s in status):
            executor.spin_once(timeout_sec=0.05)
        t_start = time.monotonic() + 3.0
        while time.monotonic() < t_start:
            executor.spin_once(timeout_sec=0.05)
        c0 = dict(counts)
        t0 = time.monotonic()
        while time.monotonic() - t0 < seconds:
            executor.spin_once(timeout_sec=0.05)
        elapsed = time.monotonic() - t0
        c1 = dict(counts)
        last = status[-1]
    finally:
        for p in (ex, sim):
            p.send_signal(signal.SIGINT)
            p.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
    return {
        "command_mode": mode,
        "seconds": round(elapsed, 2),
        "node_rate_hz": last.get("rate_hz"),
        "latency_us": last.get("latency_us"),
        "receive_latency_us": last.get("receive_latency_us"),
        "wrench_gaps": last.get("wrench_gaps"),
        "listener_commands_per_s": (c1["command"] - c0["command"]) / elapsed,
        "mode_at_end": last["mode"],
        "message_at_end": last["message"],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--mode", choices=("pose", "twist"), default="pose")
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    res = measure(args.seconds, args.mode)
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
