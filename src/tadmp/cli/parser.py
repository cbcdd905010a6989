"""The ``tadmp`` argument parser: every command, its options and help."""

from __future__ import annotations

import argparse
from pathlib import Path

from tadmp._version import __version__
from tadmp.cli.commands import (
    cmd_calibrate,
    cmd_classify,
    cmd_demo,
    cmd_evaluate,
    cmd_run,
    cmd_sim_demo,
    cmd_train,
    cmd_tune,
)
from tadmp.cli.options import (
    Parser,
    add_ray,
    add_realtime,
    add_scene_options,
    add_settings,
    mm_vector,
    node_parameters_help,
    quaternion,
    vector3,
)
from tadmp.cli.ros2 import (
    ROS2_RUN_EXECUTOR,
    ROS2_RUN_NODE,
    cmd_ros2_check,
    cmd_ros2_record,
    cmd_ros2_run,
    cmd_ros2_sim,
)
from tadmp.config import EXECUTOR, LEARN, NODE, SIM
from tadmp.core.recovery import STRATEGIES


def build_parser() -> argparse.ArgumentParser:
    common = Parser(add_help=False)
    common.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    common.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    bag = Parser(add_help=False)
    bag.add_argument("--topic", action="append", metavar="KEY=NAME",
                     help="topic of a bag recording, KEY one of pose, twist, wrench, stage "
                     "(default /current_pose, /current_twist, /ft_sensor_wrench, /stage), or "
                     "command: the setpoints a teleoperation sent (PoseStamped; none by "
                     "default), which train then learns")  # fmt: skip
    sensor = Parser(add_help=False)
    raw = sensor.add_argument_group(
        "raw sensor",
        "a recording's wrench as a real sensor reads it: tadmp turns it into the "
        "force the environment applies, in the world frame (f_s = R_ws^T (f_env + m g) + b)",
    )
    raw.add_argument("--wrench-frame", choices=("world", "tool"),
                     help="frame of the recorded wrench: world (default), or tool: a sensor frame "
                     "fixed to the TCP (a bag: rotated with the pose's orientation)")  # fmt: skip
    raw.add_argument("--sensor-rotation", type=quaternion, metavar="X,Y,Z,W",
                     help="the sensor's orientation in the TCP frame (default 0,0,0,1)")  # fmt: skip
    raw.add_argument("--tool-mass", type=float, metavar="KG", help="mass below the sensor (kg)")
    raw.add_argument("--tool-com", type=vector3, metavar="X,Y,Z",
                     help="its centre of mass in the sensor frame (m)")  # fmt: skip
    raw.add_argument("--tare", type=float, metavar="SECONDS",
                     help="estimate the bias from the recording's first SECONDS (the tool still "
                     "in free space)")  # fmt: skip

    parser = Parser(
        prog="tadmp",
        description="Task-aware DMPs: learn a contact-rich insertion from one demonstration, "
        "tell its stage online, detect contact failures and recover with a spiral search.",
        epilog="example: tadmp train demo.csv --labels labels.yaml --out model.npz",
    )
    parser.add_argument("--version", action="version", version=f"tadmp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    p = sub.add_parser(
        "train",
        parents=[common, bag, sensor],
        help="learn a model (DMP + stage classifier + failure detector) from one demonstration",
        description="Learn a task model from one labelled demonstration (CSV, NPZ or a ROS 2 "
        "bag: .mcap, .db3 or a bag folder) and write the model file.",
        epilog="example: tadmp train demo.csv --labels labels.yaml --out model.npz",
    )
    p.add_argument("recording", type=Path, nargs="+",
                   help="the demonstration(s) (.csv, .npz, .mcap, .db3 or bag folder)")  # fmt: skip
    p.add_argument("--labels", type=Path, nargs="+",
                   help="labels YAML (stage intervals, s), one per recording in order")  # fmt: skip
    p.add_argument("--reference", type=int, default=0,
                   help="the recording the DMP replays (index, default 0: the first); the "
                   "classifier and detector learn from all")  # fmt: skip
    p.add_argument("--goal", type=vector3, action="append", metavar="X,Y,Z",
                   help="goal in metres, once per recording in order (default: the labels YAML's "
                   "'goal:', else the recording's last position)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, help="model file to write (.npz)")
    p.add_argument("--hold-out", type=int, default=0, metavar="N",
                   help="learn from all but the last N recordings and calibrate the thresholds "
                   "on those N (successes) to the false-alarm rate --calibration-alpha (as "
                   "tadmp calibrate does)")  # fmt: skip
    p.add_argument("--calibration-alpha", type=float, metavar="RATE",
                   help="with --hold-out: the per-run false-alarm rate (--alpha is the DMP's gain)")  # fmt: skip
    learn = p.add_argument_group(
        "learning settings", "every setting of tadmp.LearnConfig (docs/configuration.md)"
    )
    add_settings(learn, LEARN, flags={"noise_floor_n": ("--noise-floor",)},
                 choices={"recovery_strategy": tuple(STRATEGIES)})  # fmt: skip
    p.add_argument("--paper-detector", action="store_true",
                   help="the paper's rule: force judged only under the predicted stage, one sample "
                   "over the threshold is a failure (persistence 1, no transition tolerance, no "
                   "force margin, no sustained rule)")  # fmt: skip
    p.add_argument("--stiffness", type=vector3,
                   help="controller stiffness KX,KY,KZ (N/m): learn the impedance equilibrium "
                   "(default: the recording's, when it gives one)")  # fmt: skip
    p.add_argument("--no-stiffness", action="store_true",
                   help="learn the measured positions (a stiff, position-controlled robot), even "
                   "if the recording gives a stiffness")  # fmt: skip
    p.add_argument("--features", default="paper",
                   help="the stage classifier's features: paper ([p - p_g, F, v], the default), "
                   "or with torque, orientation, angular_velocity, e.g. paper+torque, or all "
                   "(the recording must carry them; such a model runs the numpy tick)")  # fmt: skip
    p.add_argument("--detector-features", choices=("force", "force+torque"), default="force",
                   help="what the failure detector judges: the force (the paper, the default) or "
                   "force and torque in one distance (the recording must carry the torque)")  # fmt: skip
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "classify",
        parents=[common, bag, sensor],
        help="tell the stage of every sample of a recording and flag failures",
        description="Classify every sample of a recording with a model; report accuracy (with "
        "labels), stage intervals (the best left-to-right fit of the predicted stages) and failures.",
        epilog="example: tadmp classify model.npz run.csv --labels labels.yaml --json",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument(
        "recording", type=Path, help="recording to classify (.csv, .npz, .mcap, .db3 or bag folder)"
    )
    p.add_argument("--labels", type=Path, help="labels YAML, for accuracy")
    p.add_argument(
        "--goal", type=vector3, help="goal X,Y,Z of the recording, m (default: the model's)"
    )
    p.add_argument("--out", type=Path, help="write per-sample results to this CSV")
    p.set_defaults(func=cmd_classify)

    p = sub.add_parser(
        "calibrate",
        parents=[common, bag, sensor],
        help="calibrate a model's failure thresholds to a false-alarm rate on successful runs",
        description="Scale every failure threshold of a model so that a new successful run "
        "raises a false alarm with probability at most ALPHA (split conformal prediction over "
        "the runs' scores). The runs are successes the model was not trained on: recordings "
        "(.csv, .npz, bags), or execution logs of 'tadmp run --out' or the node (log.csv) that "
        "ended done without a recovery. Writes the calibrated model.",
        epilog="example: tadmp calibrate model.npz run1.csv run2.csv ... run19.csv --alpha 0.05 "
        "--out calibrated.npz",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument("run", type=Path, nargs="+", help="successful runs (recordings or logs)")
    p.add_argument("--alpha", type=float, required=True,
                   help="the per-run false-alarm rate to hold (n runs allow 1/(n+1) and up)")  # fmt: skip
    p.add_argument("--goal", type=vector3, action="append", metavar="X,Y,Z",
                   help="goal of a recording in metres, once per run in order (default: the "
                   "model's)")  # fmt: skip
    p.add_argument("--lower", action="store_true",
                   help="let the thresholds go below the fitted ones when the runs are quieter "
                   "(default: never below; successes alone do not show that a lower threshold "
                   "still flags the failures)")  # fmt: skip
    p.add_argument("--out", type=Path, required=True, help="calibrated model file to write (.npz)")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser(
        "sim-demo",
        parents=[common],
        help="record a simulated teleoperated demonstration (MuJoCo)",
        description="Record one simulated teleoperated demonstration of the paper's peg-in-hole "
        "(about 38 s at 1 kHz) with ground-truth stage labels.",
        epilog="example: tadmp sim-demo --out demo.csv --labels-out labels.yaml --seed 3",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="recording to write (.csv, .npz, .mcap, .db3; no extension: a bag folder)",
    )
    p.add_argument("--labels-out", type=Path, help="also write the stage labels as YAML")
    p.add_argument("--seed", type=int, default=0, help="varies aim, timing, tremor (default 0)")
    add_settings(p, SIM, ("robot",))
    p.set_defaults(func=cmd_sim_demo)

    p = sub.add_parser(
        "run",
        parents=[common],
        help="execute a model once in the simulator (misalignment, goal, friction, noise)",
        description="Execute a model in the MuJoCo peg-in-hole and report success, detection and "
        "recovery. The peg sits OFFSET mm off-centre in the gripper at DIRECTION degrees.",
        epilog="example: tadmp run model.npz --sim --offset-mm 3 --direction-deg 45 --out run3mm",
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    p.add_argument("--sim", action="store_true", help="run in the MuJoCo simulator")
    add_scene_options(p, with_defaults=True, failures=True, robot=True)
    online = p.add_argument_group(
        "executor settings", "every setting of tadmp.ExecutorConfig (docs/configuration.md)"
    )
    add_settings(online, EXECUTOR, choices={"strategy": ("auto", "model", *STRATEGIES)})
    p.add_argument("--fault", metavar="KIND[@T[:D]]",
                   help="inject a fault at T s for D s: dropout, stale, nan, inf, spike, bias, "
                   "workspace (e.g. nan@12:0.1)")  # fmt: skip
    p.add_argument("--out", type=Path, help="folder for the execution log (CSV) and figures")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "demo",
        parents=[common],
        help="the showcase: simulated demonstration, training and five executions with figures",
        description="Simulated teleoperated demonstration -> train -> nominal run -> shifted-goal "
        "run -> 3 mm misaligned run with detection and recovery (and the same without recovery) "
        "-> a peg turned 6 deg and 2 mm off in the gripper, recovered by the rotational search. "
        "Writes figures, logs and summary.md.",
        epilog="example: tadmp demo --out tadmp-demo",
    )
    p.add_argument("--out", type=Path, default=Path("tadmp-demo"),
                   help="output folder (default ./tadmp-demo)")  # fmt: skip
    p.add_argument("--seed", type=int, default=0, help="demonstration seed (default 0)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser(
        "evaluate",
        parents=[common],
        help="reproduce the paper's evidence in simulation: statistics, baselines, figures",
        description="Run the evaluation trials in parallel (resumable: finished trials are kept) "
        "and write report.md, metrics.json and figures.",
        epilog="example: tadmp evaluate --quick --out tadmp-eval",
    )
    p.add_argument("--out", type=Path, default=Path("tadmp-eval"), help="output folder")
    p.add_argument("--quick", action="store_true", help="86 trials, about 1.5 min")
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--seeds", type=int, default=20, help="classification trials (default 20)")
    p.add_argument("--demos", type=int, default=None,
                   help="simulated demonstrations, each with its own model, every experiment on "
                   "each (default 5; 2 with --quick)")  # fmt: skip
    add_settings(p, LEARN, ("force_margin",))
    add_ray(p)
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser(
        "tune",
        parents=[common],
        help="optimise the spiral search's and the detector's parameters on simulated runs",
        description="Run the model on misaligned and nominal simulated cases for each candidate "
        "(Optuna's TPE); the objective is the mean recovery time, with no fewer successes and "
        "no more false alarms than the model's own parameters. Writes the tuned model and "
        "TUNED.npz.tune.md / .tune.json (before and after, per case).",
        epilog="example: tadmp tune model.npz --out tuned.npz --quick",
    )
    p.add_argument("model", type=Path, help="model file (tadmp train)")
    p.add_argument("--out", type=Path, required=True, help="the tuned model file to write")
    p.add_argument("--quick", action="store_true", help="4 cases, 8 candidates")
    p.add_argument(
        "--trials", type=int, default=None, help="candidates (default 30; 8 with --quick)"
    )
    p.add_argument("--jobs", type=int, default=None, help="parallel processes (default: all cores)")
    p.add_argument("--seed", type=int, default=0, help="the sampler's seed (default 0)")
    add_ray(p)
    p.set_defaults(func=cmd_tune)

    ros2 = sub.add_parser(
        "ros2",
        help="ROS 2: the executor node, the simulated robot node, bag recording",
        description="ROS 2 nodes (extra 'ros2'). Options after --ros-args go to ROS "
        "(remapping, parameters).",
        epilog="example: tadmp ros2 run model.npz --ros-args -p command_mode:=twist",
    )
    rsub = ros2.add_subparsers(dest="ros2_command", metavar="ROS2_COMMAND", parser_class=Parser)
    p = rsub.add_parser(
        "run",
        parents=[common],
        help="run a model as an rclpy node beside a Cartesian controller",
        description="Subscribe current_pose, current_twist, ft_sensor_wrench; publish "
        "target_frame (pose mode) or target_twist (twist mode), stage and status (JSON); "
        "services start, stop and tare. Every node parameter is listed below; set one with "
        "--ros-args -p NAME:=VALUE.",
        epilog=node_parameters_help()
        + "\n\nexample: tadmp ros2 run model.npz --autostart --ros-args -r __ns:=/robot",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("model", type=Path, help="model file from 'tadmp train'")
    add_settings(p, NODE, ROS2_RUN_NODE, with_defaults=False)
    add_settings(p, EXECUTOR, ROS2_RUN_EXECUTOR, with_defaults=False)
    add_realtime(p)
    p.set_defaults(func=cmd_ros2_run)

    p = rsub.add_parser(
        "sim",
        parents=[common],
        help="the MuJoCo peg-in-hole as a ROS 2 robot (1 kHz pose, twist, wrench)",
        description="Publish current_pose, current_twist, ft_sensor_wrench at 1 kHz and follow "
        "target_frame or target_twist; ground truth on sim_state (JSON). Ends on Ctrl-C.",
        epilog="example: tadmp ros2 sim --model model.npz --offset-mm 3",
    )
    p.add_argument("--model", type=Path, help="take the start pose and goal from this model")
    add_scene_options(p, with_defaults=False)
    p.add_argument("--start-mm", type=mm_vector, dest="start", help="start X,Y,Z in mm")
    p.add_argument(
        "--rate-hz", type=float, help=f"publish and physics rate (default {SIM.rate_hz:g})"
    )
    p.add_argument("--fault", metavar="KIND[@T[:D]]",
                   help="inject a sensor fault: dropout, stale, nan, inf, spike, bias (e.g. nan@5:0.1)")  # fmt: skip
    add_realtime(p)
    p.set_defaults(func=cmd_ros2_sim)

    p = rsub.add_parser(
        "check",
        parents=[common, sensor],
        help="listen to the robot's streams and check them, item by item, before a run",
        description="Listen to current_pose, current_twist and ft_sensor_wrench (the robot "
        "standing still in free space) and judge: each topic's rate and stamp jitter, frame_ids, "
        "stamps in the future or far past, the wrench bias, gravity (with --tool-mass) and, with "
        "--sign-check, the force's sign while you press the tool. With --tare the bias is judged as "
        "the node's tare at its start removes it. Exit code 0 only if all pass.",
        epilog="example: tadmp ros2 check --model model.npz --wrench-frame tool --tool-mass 1.2",
    )
    p.add_argument("--model", type=Path, help="judge the bias against this model's free space")
    p.add_argument("--duration", type=float, default=3.0, help="seconds to listen (default 3)")
    p.add_argument("--sign-check", type=float, metavar="SECONDS",
                   help="then ask you to press the tool down for SECONDS: Fz must rise")  # fmt: skip
    p.add_argument("--min-rate-hz", type=float,
                   help="least rate of each stream (default: tadmp.ros2.check.CheckConfig's, "
                   "500 Hz)")  # fmt: skip
    p.add_argument("--sensor-timeout", type=float, default=EXECUTOR.sensor_timeout_s,
                   help="longest interval between messages, s (default: the node's "
                   f"sensor_timeout_s, {EXECUTOR.sensor_timeout_s})")  # fmt: skip
    p.set_defaults(func=cmd_ros2_check)

    p = rsub.add_parser(
        "record",
        parents=[common, bag],
        help="record pose, twist, wrench (and stage) topics into a bag",
        description="Record the robot's topics into a ROS 2 bag with rosbags (the PyPI wheels "
        "have no 'ros2 bag'). .mcap/.db3 write one file, other names a bag folder. Ends after "
        "--duration or on Ctrl-C; the bag appears only when the recording ends.",
        epilog="example: tadmp ros2 record --out demo.mcap --duration 40",
    )
    p.add_argument("--out", type=Path, required=True, help="bag to write")
    p.add_argument("--duration", type=float, help="seconds to record (default: until Ctrl-C)")
    p.add_argument("--stiffness", type=vector3,
                   help="the Cartesian controller's stiffness KX,KY,KZ (N/m), stored for training")  # fmt: skip
    p.set_defaults(func=cmd_ros2_record)
    return parser
