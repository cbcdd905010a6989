"""ROS 2 loop over loopback: rate held and command latency, over 10 s of a nominal insertion.

Run: python benchmarks/ros2_loop.py [--seconds 10] [--realtime-priority 50] [--rounds 1]
     [--out FILE]

``--realtime-priority N`` runs the robot, the node and the bare responder under SCHED_FIFO at
priority N (``tadmp ros2 run/sim --realtime-priority``), as a real-time robot driver runs; it needs
the permission (root, CAP_SYS_NICE or ``ulimit -r``). The listener stays at normal scheduling.

Then, in the same run, with the same simulated robot and listener, a bare rclpy responder in the
node's place (this file with ``--bare``): it subscribes the same three streams with the same QoS
and executor and publishes a PoseStamped on every wrench, with nothing in between. The difference
between the two is what tadmp's node costs; the rest is the transport and the machine.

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

from tadmp._files import atomic_write

DOMAIN = os.environ.get("TADMP_BENCH_DOMAIN", str(150 + os.getpid() % 50))  # --bare: the parent's
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = DOMAIN
os.environ["TADMP_BENCH_DOMAIN"] = DOMAIN
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


def train(folder: Path) -> Path:
    from tadmp import TaskModel
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    model = TaskModel.learn(teleop_demonstration(0), stiffness=np.array(SceneParams().stiffness))
    path = folder / "model.npz"
    model.save(path)
    return path


def measure(seconds: float, mode: str, bare: bool = False, priority: int = 0) -> dict:
    """The loop with tadmp's node, or (``bare``) with the bare responder in its place; the same
    robot and the same listener either way."""
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    tmp = tempfile.TemporaryDirectory(prefix="tadmp-ros2-bench-")
    model = train(Path(tmp.name))
    window = int(seconds * 1000)
    cli = [sys.executable, "-m", "tadmp.cli", "ros2"]
    rt = ["--realtime-priority", str(priority)]
    sim = subprocess.Popen([*cli, "sim", "--model", str(model), *rt], stderr=subprocess.DEVNULL)
    if bare:
        ex = subprocess.Popen([sys.executable, __file__, "--bare", "--seconds", str(seconds), *rt],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)  # fmt: skip
    else:
        ex = subprocess.Popen([*cli, "run", str(model), "--autostart", "--command-mode", mode, *rt,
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
        while time.monotonic() < t_end and not (any(s.get("ticks", 0) > 0 for s in status)
                                                or (bare and counts["command"] > 100)):  # fmt: skip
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
        last = status[-1] if status else {}
        if bare:  # it measures its own 3 + seconds s and prints them
            out, _ = ex.communicate(timeout=seconds + 60)
    finally:
        for p in (ex, sim):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            p.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
        tmp.cleanup()
    if bare:
        return {**json.loads(out), "listener_commands_per_s": (c1["command"] - c0["command"]) / elapsed}
    return {
        "command_mode": mode,
        "realtime_priority": priority,
        "seconds": round(elapsed, 2),
        "node_rate_hz": last.get("rate_hz"),
        "latency_us": last.get("latency_us"),
        "receive_latency_us": last.get("receive_latency_us"),
        "wrench_gaps": last.get("wrench_gaps"),
        "listener_commands_per_s": (c1["command"] - c0["command"]) / elapsed,
        "mode_at_end": last.get("mode"),
        "message_at_end": last.get("message"),
    }


def bare_responder(seconds: float, priority: int) -> dict:
    """The bare pair's subscriber: on each wrench, one PoseStamped out; stamp -> publication."""
    from tadmp.ros2.launch import set_realtime_priority

    set_realtime_priority(priority)
    import rclpy
    from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
    from rclpy.experimental import EventsExecutor

    from tadmp.ros2.messages import sensor_qos

    rclpy.init()
    node = rclpy.create_node("tadmp_bench_bare")
    pub = node.create_publisher(PoseStamped, "target_frame", 10)
    out = PoseStamped()
    lat: list[float] = []
    rx: list[float] = []
    state = {"p": None}

    def on_pose(m) -> None:
        state["p"] = m.pose.position

    def on_wrench(m) -> None:
        r = node.get_clock().now().nanoseconds
        st = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        if state["p"] is not None:
            out.pose.position = state["p"]
        out.header.stamp = m.header.stamp
        pub.publish(out)
        done = node.get_clock().now().nanoseconds
        rx.append((r - st) * 1e-3)
        lat.append((done - st) * 1e-3)

    qos = sensor_qos("reliable")
    node.create_subscription(PoseStamped, "current_pose", on_pose, qos)
    node.create_subscription(TwistStamped, "current_twist", lambda m: None, qos)
    node.create_subscription(WrenchStamped, "ft_sensor_wrench", on_wrench, qos)
    executor = EventsExecutor()
    executor.add_node(node)
    t_end = time.monotonic() + 60
    while time.monotonic() < t_end and len(lat) < 100:  # the streams are up
        executor.spin_once(timeout_sec=0.05)
    lat.clear()
    rx.clear()
    t0 = time.monotonic()
    while time.monotonic() - t0 < 3.0 + seconds:
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() - t0 < 3.0:
            lat.clear()
            rx.clear()
    n = len(lat)
    node.destroy_node()
    rclpy.shutdown()
    return {"responses_per_s": n / seconds,
            "latency_us": {"median": float(np.median(lat)), "p99": float(np.percentile(lat, 99))},
            "receive_latency_us": {"median": float(np.median(rx)),
                                   "p99": float(np.percentile(rx, 99))}}  # fmt: skip


def summarise(rounds: list[dict]) -> dict:
    """Ranges over the rounds (us): the node's and the bare pair's median and p99 latency, and
    what the node adds to the bare pair's median within each round."""

    def span(values: list[float]) -> list[float]:
        return [round(min(values), 1), round(max(values), 1)]

    node = [r["latency_us"] for r in rounds]
    bare = [r["bare_rclpy_pair"]["latency_us"] for r in rounds]
    return {
        "node_median_us": span([n["median"] for n in node]),
        "node_p99_us": span([n["p99"] for n in node]),
        "bare_median_us": span([b["median"] for b in bare]),
        "bare_p99_us": span([b["p99"] for b in bare]),
        "node_minus_bare_median_us": span(
            [n["median"] - b["median"] for n, b in zip(node, bare, strict=True)]
        ),
        "node_rate_hz": span([r["node_rate_hz"] for r in rounds]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--mode", choices=("pose", "twist"), default="pose")
    ap.add_argument("--out", type=Path)
    ap.add_argument("--realtime-priority", type=int, default=0, metavar="N",
                    help="SCHED_FIFO priority of the robot, the node and the bare responder")  # fmt: skip
    ap.add_argument("--rounds", type=int, default=1,
                    help="node and bare pair measured in turn this many times (this VM's speed "
                    "drifts between minutes: each pair is compared within its round)")  # fmt: skip
    ap.add_argument("--bare", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.bare:
        print(json.dumps(bare_responder(args.seconds, args.realtime_priority)))
        return
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    rounds = []
    for _ in range(args.rounds):  # node, then bare, in turn: pairs measured minutes apart at most
        res = measure(args.seconds, args.mode, priority=args.realtime_priority)
        res["bare_rclpy_pair"] = measure(args.seconds, "pose", bare=True,
                                         priority=args.realtime_priority)  # fmt: skip
        rounds.append(res)
    if len(rounds) > 1:
        res = {"rounds": rounds, "summary": summarise(rounds)}
    text = json.dumps(res, indent=2)
    print(text)
    if args.out:
        with atomic_write(args.out, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
