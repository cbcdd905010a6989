"""The executor node's own share of the ROS 2 loop: its callbacks timed in one process.

Run: python benchmarks/node_callback.py [--command-mode pose|twist] [--wrench-frame world|tool]

``benchmarks/ros2_loop.py`` measures the whole path, wrench stamp to command publication, over
loopback; most of it is the middleware and the machine (a bare rclpy responder is measured beside
it). This benchmark measures what tadmp's node itself adds: an ``ExecutorNode`` in this process,
no spinning, its callbacks called directly with the simulated teleoperated demonstration replayed
at 1 kHz (pose, twist, wrench per tick, messages built before the clock starts). The wrench
callback is the tick: stream checks, the tare window, the sensor's compensation, the executor's
step and the command's publication (rclpy's ``publish`` on a topic with no subscriber: its
serialisation, not the transport). Prints one JSON object: median and p99 in microseconds of the
wrench callback, of the pose and twist callbacks together, and of ``publish`` alone
(``median_us``, ``p99_us``).

Needs the ros2 and sim extras. Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a domain of
its own.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from online_tick import percentiles

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(200 + os.getpid() % 30)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--command-mode", choices=("pose", "twist"), default="pose")
    ap.add_argument("--wrench-frame", choices=("world", "tool"), default="world")
    args = ap.parse_args()

    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from tadmp import TaskModel
    from tadmp.ros2.messages import pose_msg, twist_msg, wrench_msg
    from tadmp.ros2.node import ExecutorNode
    from tadmp.sim.scene import SceneParams
    from tadmp.sim.teleop import teleop_demonstration

    demo = teleop_demonstration(0)
    model = TaskModel.learn(demo, stiffness=np.array(SceneParams().stiffness))
    params = {"command_mode": args.command_mode, "wrench_frame": args.wrench_frame,
              "tare_on_start": False}  # fmt: skip
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    node = ExecutorNode(model, context=ctx,
                        parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])  # fmt: skip
    try:
        # the demonstration's samples as the robot's messages; a tool-frame sensor reads here as
        # the world (identity orientation, no tool mass): its compensation runs all the same
        t = 1.0 + np.arange(demo.n_samples) * demo.sample_period
        poses = [pose_msg(ti, p) for ti, p in zip(t, demo.position, strict=True)]
        twists = [twist_msg(ti, v) for ti, v in zip(t, demo.velocity, strict=True)]
        wrenches = [wrench_msg(ti, f) for ti, f in zip(t, demo.force, strict=True)]
        warm = 300  # 0.3 s at rest before the replay: the start needs tare_s of data
        for i in range(warm):
            ti = t[0] - (warm - i) * 1e-3
            node._on_pose(pose_msg(ti, demo.position[0]))
            node._on_twist(twist_msg(ti, np.zeros(3)))
            node._on_wrench(wrench_msg(ti, demo.force[0]))
        node.start()
        n = demo.n_samples
        cb = np.empty(n, dtype=np.int64)
        inputs = np.empty(n, dtype=np.int64)
        clock = time.perf_counter_ns
        for i in range(n):
            a = clock()
            node._on_pose(poses[i])
            node._on_twist(twists[i])
            b = clock()
            node._on_wrench(wrenches[i])
            cb[i] = clock() - b
            inputs[i] = b - a
        ex = node.execution
        assert ex is not None and node.ticks > 0.9 * n, "the node did not tick on the replay"
        pub = np.empty(5000, dtype=np.int64)
        msg = node._cmd_msg
        for i in range(pub.size):
            a = clock()
            node._cmd_pub.publish(msg)
            pub[i] = clock() - a
        skip = 1000  # the first second: caches and the allocator settle
        out = {
            "command_mode": args.command_mode,
            "wrench_frame": args.wrench_frame,
            "ticks": node.ticks,
            "mode_at_end": ex.status.mode,
            "stage_at_end": ex.status.stage,
            "wrench_callback": percentiles(cb[skip:].tolist()),
            "pose_and_twist_callbacks": percentiles(inputs[skip:].tolist()),
            "publish_alone": percentiles(pub.tolist()),
        }
        print(json.dumps(out, indent=2))
    finally:
        node.destroy_node()
        ctx.try_shutdown()


if __name__ == "__main__":
    main()
