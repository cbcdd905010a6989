"""Stage changes over ROS 2 loopback: how often the node's ``stage`` topic changes in a nominal
insertion, against the demonstration's boundaries.

Run: python benchmarks/ros2_stages.py [--demos 0 1 2] [--seeds 1 2 3] [--out FILE]

For each demonstration seed, a model learnt from the simulated teleoperated demonstration (as
``tadmp demo`` does); for each noise seed, ``tadmp ros2 sim --model M --seed S`` (the MuJoCo
scene as a robot on ROS 2, 1 kHz) and ``tadmp ros2 run M`` (the executor node, started through
its ``start`` service once the listener hears it) run as two processes, with discovery on this
host only and a ROS domain of their own. A listener in this process records every message of
``stage`` (the node publishes the sensed stage when it changes) and the node's ``status`` until
the execution ends. A run has "one change per boundary" when the stages it published are the
demonstrated ones, in order, each once. Needs the ros2 and
sim extras; about a minute a run here.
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

DOMAIN = str(100 + os.getpid() % 50)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = DOMAIN
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


def train(seed: int, folder: Path) -> tuple[Path, list[str]]:
    from tadmp import TaskModel
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    model = TaskModel.learn(teleop_demonstration(seed),
                            stiffness=np.array(SceneParams().stiffness))  # fmt: skip
    path = folder / f"model_demo{seed}.npz"
    model.save(path)
    return path, list(model.stage_names)


def one_run(model: Path, noise_seed: int, timeout_s: float = 150.0) -> dict:
    """One nominal execution over loopback: the stages the node published, its end."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    cli = [sys.executable, "-m", "tadmp.cli", "ros2"]
    sim = subprocess.Popen([*cli, "sim", "--model", str(model), "--seed", str(noise_seed)],
                           stderr=subprocess.DEVNULL, stdout=subprocess.DEVNULL)  # fmt: skip
    rclpy.init()
    node = rclpy.create_node("tadmp_bench_stages")
    stages: list[str] = []
    status: list[dict] = []
    truth: list[dict] = []
    node.create_subscription(String, "stage", lambda m: stages.append(m.data), 100)
    node.create_subscription(String, "status", lambda m: status.append(json.loads(m.data)), 10)
    node.create_subscription(String, "sim_state", lambda m: truth.append(json.loads(m.data)), 10)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    ex = None
    try:
        t_end = time.monotonic() + 60  # the simulated robot is up before the node starts
        while time.monotonic() < t_end and not truth:
            executor.spin_once(timeout_sec=0.05)
        ex = subprocess.Popen([*cli, "run", str(model)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        # start once this listener hears the node (a stage said before the topic matched would
        # be lost: the topic is volatile), through the node's start service
        t_end = time.monotonic() + 60
        while time.monotonic() < t_end and not status:
            executor.spin_once(timeout_sec=0.05)
        t_end = time.monotonic() + 1.0
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
        client = node.create_client(Trigger, "start")
        if not client.wait_for_service(timeout_sec=30):
            raise RuntimeError("the executor node offers no start service")
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=30)
        answer = future.result()
        if answer is None or not answer.success:
            raise RuntimeError(f"the node did not start: {answer}")
        t_end = time.monotonic() + timeout_s
        while time.monotonic() < t_end:
            executor.spin_once(timeout_sec=0.05)
            if status and status[-1].get("mode") in ("done", "aborted"):
                break
        for _ in range(10):  # the last ground truth after the end
            executor.spin_once(timeout_sec=0.05)
    finally:
        for p in (ex, sim):
            if p is not None and p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in (ex, sim):
            if p is not None:
                p.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
    last = status[-1] if status else {}
    return {
        "noise_seed": noise_seed,
        "stages": stages,
        "changes": max(len(stages) - 1, 0),
        "mode": last.get("mode"),
        "message": last.get("message"),
        "inserted": truth[-1].get("inserted") if truth else None,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demos", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    runs = []
    with tempfile.TemporaryDirectory(prefix="tadmp-ros2-stages-") as tmp:
        for demo in args.demos:
            model, names = train(demo, Path(tmp))
            for seed in args.seeds:
                r = {"demonstration": demo, **one_run(model, seed)}
                r["one_per_boundary"] = r["stages"] == names
                runs.append(r)
                print(json.dumps(r), flush=True)
    ok = sum(r["one_per_boundary"] for r in runs)
    result = {
        "runs": len(runs),
        "one_per_boundary": ok,
        "changes_median": float(np.median([r["changes"] for r in runs])) if runs else None,
        "changes_max": max((r["changes"] for r in runs), default=None),
        "done": sum(r["mode"] == "done" for r in runs),
        "by_run": runs,
    }
    print(json.dumps({k: v for k, v in result.items() if k != "by_run"}))
    if args.out is not None:
        with atomic_write(args.out, "w") as fh:
            json.dump(result, fh, indent=1)


if __name__ == "__main__":
    main()
