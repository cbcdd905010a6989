"""The ``tadmp ros2`` commands: ``run``, ``sim``, ``check``, ``record``."""

from __future__ import annotations

import argparse
import sys

from tadmp.cli.options import EXIT_FAILED, bag_topics, emit, ros2_overrides, sensor_model
from tadmp.errors import ConfigError

ROS2_RUN_NODE = ("command_mode", "goal", "autostart", "exit_on_finish")
"""The node parameters that ``tadmp ros2 run`` offers as options (``--ros-args -p`` sets any)."""
ROS2_RUN_EXECUTOR = ("recovery",)
"""The executor settings it offers as options."""


def cmd_ros2_run(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import run_executor_node

    params = ros2_overrides(args, (*ROS2_RUN_NODE, *ROS2_RUN_EXECUTOR))
    status = run_executor_node(args.model, args.ros_args, params, args.realtime_priority)
    emit(args, status, [f"tadmp executor node ended: {status['mode']} - {status['message']}"])
    return 0


def cmd_ros2_sim(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import run_sim_node

    params = ros2_overrides(
        args,
        (
            "offset_mm",
            "direction_deg",
            "yaw_deg",
            "friction",
            "noise_n",
            "seed",
            "rate_hz",
            "fault",
        ),
    )
    if args.model is not None:
        from tadmp.model import TaskModel

        model = TaskModel.load(args.model)
        params.setdefault("start", [float(v) for v in model.dmp.start_])
        params.setdefault("goal", [float(v) for v in model.goal])
    if args.goal is not None:
        params["goal"] = [float(v) for v in args.goal]
    if args.start is not None:
        params["start"] = [float(v) for v in args.start]
    state = run_sim_node(args.ros_args, params, args.realtime_priority)
    emit(args, state, [f"tadmp sim node ended at t = {state['t']:.2f} s: stage {state['stage']}, "
                        f"depth {state['depth_mm']:.1f} mm, peak force {state['max_force_n']:.1f} N"])  # fmt: skip
    return 0


def cmd_ros2_check(args: argparse.Namespace) -> int:
    from tadmp.ros2.check import CheckConfig, Item, render
    from tadmp.ros2.launch import check_robot

    if not args.duration > 0 or (args.sign_check is not None and not args.sign_check > 0):
        raise ConfigError("--duration and --sign-check need a positive number of seconds")
    rate = {} if args.min_rate_hz is None else {"min_rate_hz": args.min_rate_hz}
    cfg = CheckConfig(max_interval_s=args.sensor_timeout, **rate)
    result = check_robot(duration_s=args.duration, sensor=sensor_model(args), model_path=args.model,
                         config=cfg, sign_s=args.sign_check, tare=args.tare is not None,
                         prompt=lambda text: print(text, file=sys.stderr, flush=True),
                         ros_args=args.ros_args)  # fmt: skip
    items = [Item(**it) for it in result["items"]]
    verdict = "all checks passed" if result["passed"] else (
        f"{sum(not it.ok for it in items)} of {len(items)} checks failed")  # fmt: skip
    emit(args, result, [*render(items), verdict])
    return 0 if result["passed"] else EXIT_FAILED


def cmd_ros2_record(args: argparse.Namespace) -> int:
    from tadmp.ros2.launch import record_bag

    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f"--duration must be positive, got {args.duration}")
    topics = bag_topics(args.topic)
    result = record_bag(args.out, duration_s=args.duration, topics=topics, ros_args=args.ros_args,
                        stiffness=None if args.stiffness is None else list(args.stiffness))  # fmt: skip
    lines = [f"recorded {result['duration_s']:.1f} s into {result['out']}"]
    lines += [f"  {topic:<24} {n:>8} messages" for topic, n in result["messages"].items()]
    emit(args, result, lines)
    return 0
