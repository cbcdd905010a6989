"""The executor as an rclpy node beside a Cartesian controller.

Subscribes ``current_pose`` (PoseStamped), ``current_twist`` (TwistStamped, optional: without it
the velocity is estimated from the poses) and ``ft_sensor_wrench`` (WrenchStamped, the tared force
in the world frame). Publishes ``target_frame`` (PoseStamped, ``command_mode:=pose``) or
``target_twist`` (TwistStamped, ``command_mode:=twist``, the paper's velocity mode), ``stage``
(String) and ``status`` (String, JSON). Services ``start`` and ``stop`` (std_srvs/Trigger). All
names are relative, so ``--ros-args -r`` remaps them and ``-r __ns:=/robot`` moves them.

Parameters: ``model_path``, ``goal`` (x, y, z in m; default the model's), ``workspace`` (xmin,
ymin, zmin, xmax, ymax, zmax in m: setpoints are clipped to it, a goal outside aborts),
``command_mode``,
``rate_hz`` (most control ticks a second), ``sensor_timeout_s``, ``resume_timeout_s``,
``autostart``, ``recovery``, ``max_speed``, ``force_limit_n``, ``exit_on_finish``, ``sensor_qos``
(``reliable`` or ``best_effort``, to match the driver's publishers), ``stats_window`` (ticks
behind the status's ``rate_hz`` and ``latency_us``: wrench stamp to command publication),
``frame_id`` (of the published commands; default: the incoming ``current_pose``'s).

The sensor (:mod:`tadmp.data.wrench`): ``wrench_frame`` (``world``: the wrench is in the pose's
frame already; ``tool``: in a sensor frame fixed to the TCP of ``current_pose``, rotated into the
pose's frame with the pose's orientation), ``sensor_rotation`` (x, y, z, w of the sensor in the TCP
frame), ``sensor_offset_m``, ``tool_mass_kg``, ``tool_com_m`` (sensor frame), ``tare_on_start``
(default true with ``tool``), ``tare_s`` and ``still_m``; ``use_torque`` (default false) passes
the wrench's torque about the TCP (``world``: as received; ``tool``: moved to the TCP with
``sensor_offset_m``) to the executor, whose ``strategy`` (default ``auto``) then runs the
rotational search on a failure (:class:`~tadmp.core.recovery.RotationalSearch`): it centres the
part from the torque and turns the yaw, and the commands carry the turned orientation
(``target_frame``'s orientation, ``target_twist``'s angular velocity). Without it, the model's
strategy (the spiral) runs and the orientation stays the first one seen.

Before an execution starts, the node takes the last ``tare_s`` of the streams: with
``tare_on_start`` the robot must stand still (within ``still_m``) and the wrench's bias is
estimated from them (the ``tare`` service does the same on request, refused while an execution
runs); then the start is refused, with the reason, if the compensated wrench is far
from what the demonstration read in free space (:meth:`TaskModel.free_space_check
<tadmp.model.TaskModel.free_space_check>`). The start service answers at once; when the node has
not yet seen ``tare_s`` of data, the start waits for it.

The wrench stream is the clock: each wrench message (at most ``rate_hz`` of them a second) is one
executor tick with the latest pose and twist, so a command leaves as soon as the force that caused
it arrives. Messages whose stamp is not newer than the last one of their stream are ignored and
counted. Intervals between wrench stamps of more than :data:`~tadmp.ros2.parts.GAP_FACTOR` times the stream's median
interval are counted as gaps (messages the robot sent late, or that this node lost when its
process was held off the cores); the status gives their number and the longest. A watchdog
holds position when the wrench or pose stream is silent longer than ``sensor_timeout_s``
(:meth:`Executor.silent <tadmp.executor.Executor.silent>`): the execution resumes if the streams
come back within ``resume_timeout_s`` and ends ``sensor_timeout`` otherwise; the status says why.
A watchdog that itself ran late (the node's process was not scheduled for longer than the
timeout) first lets the queued messages in.
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_vector3
from tadmp.config import EXECUTOR, ExecutorConfig, NodeConfig, check, settings
from tadmp.core.modes import Mode
from tadmp.data.wrench import SensorModel
from tadmp.errors import ConfigError
from tadmp.executor import Executor
from tadmp.model import TaskModel
from tadmp.ros2 import parameters
from tadmp.ros2.messages import (
    node_class,
    pose_msg,
    position_of,
    sensor_qos,
    stamp_s,
    twist_msg,
    vector_of,
)
from tadmp.ros2.parts import StartGate, StreamMonitor, TwistCommander, VelocityEstimator
from tadmp.ros2.window import StreamWindow
from tadmp.types import Command, Observation

__all__ = ["COMMAND_MODES", "ExecutorNode"]

FloatArray = NDArray[np.float64]

COMMAND_MODES = next(s.choices for s in settings(NodeConfig) if s.name == "command_mode")
NODE_FIELDS = frozenset(f.name for f in dataclasses.fields(NodeConfig))


def _scheduling() -> str:
    """This thread's scheduling, in words: ``"SCHED_FIFO 50"`` (``--realtime-priority 50``),
    ``"SCHED_RR 10"``, or ``"normal"``."""
    if not hasattr(os, "sched_getscheduler"):
        return "normal"
    policy = os.sched_getscheduler(0)
    for name in ("SCHED_FIFO", "SCHED_RR"):
        if policy == getattr(os, name, None):
            return f"{name} {os.sched_getparam(0).sched_priority}"
    return "normal"


def _rounded(values: FloatArray) -> list[float]:
    """``values`` to 3 decimals for a message, with no negative zero ("-0.0")."""
    return (np.round(values, 3) + 0.0).tolist()


class ExecutorNode(node_class()):  # type: ignore[misc]
    """rclpy node running a :class:`tadmp.Executor` on the robot's streams.

    Parameters
    ----------
    model : TaskModel, optional
        The model; otherwise loaded from the ``model_path`` parameter.
    node_name : str
    parameter_overrides : list of rclpy.parameter.Parameter, optional
        Parameter values given in code (``--ros-args -p`` does the same from the command line).
    """

    def __init__(
        self,
        model: TaskModel | None = None,
        *,
        node_name: str = "tadmp_executor",
        parameter_overrides: list[Any] | None = None,
        context: Any = None,
    ) -> None:
        super().__init__(node_name, parameter_overrides=parameter_overrides or [], context=context)
        self._clock = self.get_clock()
        self.scheduling = _scheduling()
        from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        self._String = String
        node, executor = self._declare_parameters()
        self.node_config = node
        """The node's settings, as its parameters gave them (:class:`~tadmp.config.NodeConfig`)."""
        self.executor_config = executor
        """The executor's, the defaults but for :data:`~tadmp.ros2.parameters.EXECUTOR_PARAMETERS`."""
        model_path, goal, workspace = node.model_path, node.goal, node.workspace
        self.command_mode, self.rate_hz = node.command_mode, node.rate_hz
        self.sensor_timeout_s = executor.sensor_timeout_s
        self.resume_timeout_s = executor.resume_timeout_s
        self.twist_timeout_s = node.twist_timeout_s
        self.autostart, self.exit_on_finish = node.autostart, node.exit_on_finish
        self.recovery, self.strategy = executor.recovery, executor.strategy
        self.max_speed, self.force_limit_n = executor.max_speed, executor.force_limit_n
        self.frame_id = node.frame_id
        self.sensor = SensorModel(
            frame=node.wrench_frame, rotation=np.array(node.sensor_rotation),
            offset_m=np.array(node.sensor_offset_m), tool_mass_kg=node.tool_mass_kg,
            tool_com_m=np.array(node.tool_com_m),
        )  # fmt: skip
        self.tare_on_start = bool(node.tare_on_start)
        self.tare_s, self.still_m = node.tare_s, node.still_m
        self.use_torque = node.use_torque
        qos = sensor_qos(node.sensor_qos)
        self.stats_window = node.stats_window  # ticks behind the rate and latency statistics
        if self.resume_timeout_s < self.sensor_timeout_s:
            raise ConfigError(f"resume_timeout_s ({self.resume_timeout_s} s) must be at least "
                              f"sensor_timeout_s ({self.sensor_timeout_s} s)")  # fmt: skip
        if model is None:
            if not model_path:
                raise ConfigError(
                    "no model: give the model file (tadmp ros2 run MODEL, or -p model_path:=FILE)"
                )
            model = TaskModel.load(model_path)
        if (model.position_dim, model.force_dim) != (3, 3):
            raise ConfigError(
                "the node sends and reads x, y, z (geometry_msgs); this model has "
                f"{model.position_dim} position and {model.force_dim} force axes"
            )
        self.model = model
        # the stage features or the failure detector need it
        self.use_torque = self.use_torque or "torque" in model.features or model.detector.wrench
        self.goal = model.goal.copy() if not goal else as_vector3(np.array(goal), "goal")
        self.workspace = None
        if workspace:
            box = np.array(workspace, dtype=np.float64)
            if box.shape != (6,) or not np.all(box[:3] < box[3:]):
                raise ConfigError("workspace needs 6 numbers [xmin, ymin, zmin, xmax, ymax, zmax] (m) "
                                  f"with min < max, got {list(workspace)}")  # fmt: skip
            self.workspace = box.reshape(2, 3)
        self.execution: Executor | None = None
        self.running = False
        # an executor built once here loads the compiled tick (about 0.4 s): a start inside a
        # wrench callback then takes well under a millisecond instead of holding the streams off
        Executor(model, goal=self.goal, config=self.executor_config, log=False)

        self._pos: FloatArray | None = None
        self._orientation: Any = None
        self._q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
        self._pose_frame = ""
        self._window = StreamWindow(int(2 * self.tare_s * self.rate_hz) + 64)
        self._pending_start = False
        self._idle = True  # the status shows the node's message (waiting, refused), no execution
        self._held = False
        self.refusals = 0
        self.errors = 0
        """Exceptions raised in this node's callbacks (each logged, and each stops a running
        execution)."""
        self.streams = StreamMonitor(self.rate_hz, self.sensor_timeout_s, time.monotonic())
        """The input streams' health (:class:`~tadmp.ros2.parts.StreamMonitor`)."""
        self.velocity = VelocityEstimator(self.sensor_timeout_s)
        self.twists = TwistCommander(self.max_speed, self.twist_timeout_s)
        self.gate = StartGate(model, self.tare_s, self.still_m, self.tare_on_start)
        self._hold_orientation: Any = None
        self._last_cmd: Command | None = None
        self._last_said: tuple[str, str, str] = ("", "", "")
        self.ticks = 0
        self._lat = np.zeros(max(2, self.stats_window))
        self._lat_rx = np.zeros(max(2, self.stats_window))
        self._tick_t = np.zeros(max(2, self.stats_window))
        self.finished_at: float | None = None

        guard = self._guarded
        self.create_subscription(PoseStamped, "current_pose", guard(self._on_pose), qos)
        self.create_subscription(TwistStamped, "current_twist", guard(self._on_twist), qos)
        self.create_subscription(WrenchStamped, "ft_sensor_wrench", guard(self._on_wrench), qos)
        if self.command_mode == "pose":
            self._cmd_pub = self.create_publisher(PoseStamped, "target_frame", 10)
            self._cmd_msg: Any = PoseStamped()
        else:
            self._cmd_pub = self.create_publisher(TwistStamped, "target_twist", 10)
            self._cmd_msg = TwistStamped()
        self._stage_pub = self.create_publisher(String, "stage", 10)
        self._status_pub = self.create_publisher(String, "status", 10)
        self.create_service(Trigger, "start", guard(self._srv_start))
        self.create_service(Trigger, "stop", guard(self._srv_stop))
        self.create_service(Trigger, "tare", guard(self._srv_tare))
        self.create_timer(0.1, guard(self.publish_status))
        self.create_timer(min(0.005, self.sensor_timeout_s / 2), guard(self._watchdog))
        self.message = "waiting for the start service" if not self.autostart else "starting"
        if self.autostart:
            self.start()

    def _declare_parameters(self) -> tuple[NodeConfig, ExecutorConfig]:
        """Declare every parameter of :data:`tadmp.ros2.parameters.PARAMETERS` (its help as the
        description) and read them into the node's and the executor's settings, checked against
        their declared bounds."""
        from rcl_interfaces.msg import ParameterDescriptor
        from rclpy.parameter import Parameter

        values: dict[str, Any] = {}
        for p in parameters.PARAMETERS:
            value = parameters.default(p)
            if p.name == "tare_on_start":  # default: with a sensor frame on the tool
                value = values["wrench_frame"] == "tool"
            descriptor = ParameterDescriptor(description=p.describe())
            if value == []:  # an empty array has no type of its own
                value = getattr(Parameter.Type, parameters.ros_type(p))
            got = self.declare_parameter(p.name, value, descriptor).value
            if parameters.ros_type(p) == "DOUBLE_ARRAY":  # rclpy gives an array.array, or None
                got = tuple(float(v) for v in (got if got is not None else ()))
            values[p.name] = parameters.from_ros(p, got)
        node = NodeConfig(**{k: v for k, v in values.items() if k in NODE_FIELDS})
        executor = dataclasses.replace(
            EXECUTOR, **{k: values[k] for k in parameters.EXECUTOR_PARAMETERS}
        )
        check(node, what="parameters")
        check(executor, what="parameters")
        return node, executor

    def _guarded(self, callback: Any) -> Any:
        """``callback`` such that an exception in it is logged with its traceback and stops the
        running execution (hold position, status ``stopped`` with the error) instead of ending the
        process: rclpy's EventsExecutor turns a callback's exception into an unrelated
        ``RuntimeError`` that kills the node (rclpy #1641). A service callback still answers."""
        import traceback

        def guarded(*args: Any) -> Any:
            try:
                return callback(*args)
            except Exception as exc:  # any: the node must survive and say why
                self.errors += 1
                what = f"{type(exc).__name__} in {callback.__name__}: {exc}"
                self.get_logger().error(f"{what}\n{traceback.format_exc()}")
                if self._busy():
                    self.execution.halt(self._now(), "stopped",  # type: ignore[union-attr]
                                        f"internal error ({what}): holding position")  # fmt: skip
                    self._publish_hold()
                if len(args) == 2 and hasattr(args[1], "success"):  # a service: answer it
                    args[1].success, args[1].message = False, f"internal error: {what}"
                    return args[1]
                return None

        return guarded

    # ------------------------------------------------------------ control
    def _busy(self) -> bool:
        return self.running and self.execution is not None and not self.execution.finished

    def start(self) -> tuple[bool, str]:
        """Begin a new execution (a fresh Executor) after the tare and the start check of the
        last ``tare_s`` of the streams; refused while one runs, or with the check's reason.
        Without data yet, the start waits for ``tare_s`` of it (``(True, "starting ...")``)."""
        if self._busy():
            return False, "an execution is already running"
        window = self._window.last(self.tare_s)
        if not self.gate.long_enough(window):
            self._pending_start = True
            self._idle = True
            self.message = (f"starting once {self.tare_s:.1f} s of current_pose and "
                            "ft_sensor_wrench has arrived")  # fmt: skip
            return True, self.message
        self._pending_start = False
        sensor, refusal = self.gate.check(self.sensor, window, self.velocity.angular is not None)
        self._take(sensor)
        if refusal is not None:
            self.refusals += 1
            self._idle = True
            self.message = "refused to start: " + refusal
            self.get_logger().error(self.message)
            self.publish_status()
            return False, self.message
        self.execution = Executor(self.model, goal=self.goal, config=self.executor_config,
                                  workspace=self.workspace, log=False)  # fmt: skip
        self.running = True
        self.ticks = 0
        self.streams.restart()
        self.finished_at = None
        self.twists.reset()
        self._held = False
        self._idle = False
        self.message = "started: waiting for current_pose and ft_sensor_wrench"
        self.publish_status()
        return True, "started"

    def _take(self, sensor: SensorModel) -> None:
        """The sensor after a tare (a new one: say so) or as it was."""
        if sensor is not self.sensor:
            self.get_logger().info(f"tared: bias {_rounded(sensor.bias)} (N, N m)")
        self.sensor = sensor

    def tare(self) -> tuple[bool, str]:
        """Estimate the wrench's bias now from the last ``tare_s`` (the ``tare`` service)."""
        if self._busy():
            return False, "an execution is running: the tare needs the robot still in free space"
        sensor, refusal = self.gate.tare(self.sensor, self._window.last(self.tare_s))
        self._take(sensor)
        if refusal is not None:
            return False, refusal
        b = self.sensor.bias
        return True, f"tared: force bias {_rounded(b[:3])} N, torque bias {_rounded(b[3:])} N m"

    def stop(
        self,
        reason: str = "stopped",
        message: str = "stopped by the stop service: holding position",
    ) -> None:
        """Halt the running execution and hold position."""
        if self.execution is None or not self.running:
            return
        self.execution.halt(self._now(), reason, message)
        self._publish_hold()
        self.publish_status()

    def _srv_start(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.start()
        return response

    def _srv_tare(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.tare()
        return response

    def _srv_stop(self, request: Any, response: Any) -> Any:
        if self.execution is None or not self.running or self.execution.finished:
            response.success, response.message = False, "no execution is running"
        else:
            self.stop()
            response.success, response.message = True, "stopped: holding position"
        return response

    def _now_ns(self) -> int:
        """The node's clock (ns): the system clock, read directly (cheaper than rclpy's
        ``now()``), unless ``use_sim_time`` made ROS time active."""
        clock = self._clock
        return clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()

    def _now(self) -> float:
        return self._now_ns() * 1e-9

    # ---------------------------------------------------------- callbacks
    def _on_pose(self, msg: Any) -> None:
        t = stamp_s(msg)
        t_prev, p_prev = self.streams.last_stamp["pose"], self._pos
        if not self.streams.fresh("pose", t):
            return
        wall = time.monotonic()
        self.streams.arrived("pose", wall)
        self._pos = position_of(msg)
        o = self._orientation = msg.pose.orientation
        self._q = (o.x, o.y, o.z, o.w)
        self._pose_frame = msg.header.frame_id
        self.velocity.on_pose(t_prev, p_prev, t, self._pos, wall)

    def _on_twist(self, msg: Any) -> None:
        if self.streams.fresh("twist", stamp_s(msg)):
            self.velocity.on_twist(vector_of(msg.twist.linear), vector_of(msg.twist.angular),
                                   time.monotonic())  # fmt: skip

    def _on_wrench(self, msg: Any) -> None:
        received = self._now()
        t = stamp_s(msg)
        streams = self.streams
        if not streams.fresh("wrench", t):
            return
        streams.arrived("wrench", time.monotonic())
        tick = streams.wrench_tick(t, self.running and self.ticks > 0)
        if self._pos is None:
            return
        w = msg.wrench
        raw = (w.force.x, w.force.y, w.force.z)
        self._window.add(t, raw, (w.torque.x, w.torque.y, w.torque.z), self._pos, self._q)
        if self._pending_start:
            self.start()
        ex = self.execution
        if not tick or not self.running or ex is None:
            return
        if self._hold_orientation is None:
            self._hold_orientation = self._orientation
        self._held = False
        q = self._q
        f = self.sensor.force_one(raw, q)
        tq = None
        if self.use_torque:
            tq = self.sensor.torque_one((w.torque.x, w.torque.y, w.torque.z), q, f)
        vel = self.velocity
        cmd = ex.step(Observation(t, self._pos, vel.velocity, f, np.array(q), tq, vel.angular))
        self._publish_command(cmd)
        i = self.ticks % self._lat.size
        self._lat[i] = self._now() - t
        self._lat_rx[i] = received - t
        self._tick_t[i] = time.monotonic()
        self.ticks += 1
        said = (ex.status.mode, ex.status.stage, ex.status.message)
        if said != self._last_said:  # every change of mode, stage or message, at once
            if said[1] != self._last_said[1]:
                self._stage_pub.publish(self._String(data=said[1]))
            self._last_said = said
            self.publish_status()
        if ex.finished and self.finished_at is None:
            self.finished_at = time.monotonic()

    def _watchdog(self, now: float | None = None) -> None:
        """A round of the stream watchdog at ``now`` (monotonic s; the clock's time by default)."""
        ex = self.execution
        now = time.monotonic() if now is None else now
        if not self.running or ex is None or ex.finished or self.ticks == 0:
            self.streams.watchdog_ran(now)
            return
        late = self.streams.watchdog(now)
        if late is not None:
            ex.silent(*late)
            if (ex.holding or ex.finished) and not self._held:
                self._held = True
                self._publish_hold()
                self.publish_status()

    # ---------------------------------------------------------- publishing
    def _publish_command(self, cmd: Command) -> None:
        """Publish ``cmd`` in the one command message of this node, filled in place (no message
        is built per tick; ``publish`` serialises it at once)."""
        self._last_cmd = cmd
        m = self._cmd_msg
        ns = self._now_ns()
        m.header.stamp.sec, m.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        m.header.frame_id = self.frame_id or self._pose_frame or "world"
        if self.command_mode == "pose":
            x = cmd.position
            pos = m.pose.position
            pos.x, pos.y, pos.z = float(x[0]), float(x[1]), float(x[2])
            q = cmd.orientation
            if q is not None:  # the learnt or the first orientation, turned by a search's yaw
                o = m.pose.orientation
                o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
            elif self._hold_orientation is not None:
                m.pose.orientation = self._hold_orientation
        else:
            v = self.twists.twist(cmd.position, cmd.velocity, 1e-9 * ns)
            lin = m.twist.linear
            lin.x, lin.y, lin.z = float(v[0]), float(v[1]), float(v[2])
            w = cmd.angular_velocity
            if w is not None:
                ang = m.twist.angular
                ang.x, ang.y, ang.z = float(w[0]), float(w[1]), float(w[2])
        self._cmd_pub.publish(m)

    def _publish_hold(self) -> None:
        if self._last_cmd is None:
            return
        now = self._now()
        frame = self.frame_id or self._pose_frame or "world"
        if self.command_mode == "pose":
            msg = pose_msg(now, self._last_cmd.position, self._hold_orientation, frame)
            q = self._last_cmd.orientation
            if q is not None:
                o = msg.pose.orientation
                o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
            self._cmd_pub.publish(msg)
        else:
            self.twists.hold(now)
            self._cmd_pub.publish(twist_msg(now, np.zeros(3), frame))

    def status(self) -> dict[str, Any]:
        """The status JSON's content: the executor's status, counters, rate and latency."""
        out: dict[str, Any] = {"running": self.running, "command_mode": self.command_mode,
                               "ticks": self.ticks, "ignored_stale": dict(self.streams.ignored),
                               "sensor": {"wrench_frame": self.sensor.frame,
                                          "tool_mass_kg": self.sensor.tool_mass_kg,
                                          "bias": np.round(self.sensor.bias, 4).tolist()},
                               "refusals": self.refusals, "errors": self.errors,
                               "scheduling": self.scheduling,
                               "wrench_gaps": {"count": self.streams.gaps,
                                               "longest_ms": 1e3 * self.streams.longest_gap_s}}  # fmt: skip
        ex = self.execution
        if ex is None or self._idle:
            out.update(mode="idle", stage="", abort_reason=None, message=self.message)
        else:
            st = ex.status.as_dict()
            if ex.status.mode == Mode.REPLAY.label and self.ticks == 0:
                st["message"] = self.message
            out.update(st)
        n = min(self.ticks, self._lat.size)
        if n >= 2:
            lat = 1e6 * self._lat[:n]
            stamps = self._tick_t[:n]  # a ring: the span is its largest minus its smallest
            span = float(stamps.max() - stamps.min())
            out["rate_hz"] = (n - 1) / span if span > 0 else None
            rx = 1e6 * self._lat_rx[:n]  # of which before the callback: transport and queueing
            for key, v in (("latency_us", lat), ("receive_latency_us", rx)):
                out[key] = {"median": float(np.median(v)), "p99": float(np.percentile(v, 99))}
        return out

    def publish_status(self) -> None:
        """Publish the status JSON (10 Hz, and at once on every change)."""
        self._status_pub.publish(self._String(data=json.dumps(self.status())))
