"""The MuJoCo peg-in-hole as a ROS 2 "robot" node, so the whole loop runs over ROS 2.

Publishes ``current_pose``, ``current_twist`` and ``ft_sensor_wrench`` at ``rate_hz`` (1 kHz) from a
publish thread of its own with absolute deadlines (an rclpy timer does not hold 1 kHz in Python),
stamped with the ROS clock at publication. Follows ``target_frame`` (PoseStamped: the impedance
controller's setpoint) or ``target_twist`` (TwistStamped: each twist integrated into the setpoint
from its stamp to the next one's, for at most ``twist_timeout_s`` of :data:`tadmp.config.NODE`),
whichever arrives. Publishes the simulator's ground truth on ``sim_state`` (String, JSON, 20 Hz):
time, stage, contact, tip depth, whether the peg is inserted, the peak force.

Parameters: ``offset_mm``, ``direction_deg``, ``yaw_deg`` (grasp offset and yaw, the failure
causes), ``goal`` (m; the
fixture follows it), ``start`` (m), ``friction``, ``noise_n``, ``seed``, ``rate_hz``, ``fault``
(``KIND[@START[:DURATION]]`` of :mod:`tadmp.sim.faults`, seconds of simulated time from the first
command received: ``dropout`` stops
publishing, ``stale`` repeats the last messages with their old stamps, ``nan``, ``inf``,
``spike``, ``bias`` corrupt the wrench), ``frame_id`` (of everything it publishes),
``stamp_offset_s`` (added to every stamp: a driver whose clock is off).

A raw sensor, as a real arm's (:mod:`tadmp.data.wrench`): ``wrench_frame`` (``world``, or
``tool``: the wrench in a sensor frame fixed to the TCP), ``tcp_orientation`` (x, y, z, w: the
TCP's orientation at rest; the published one is the wrist's rotation applied to it, and a
``target_frame`` orientation turns the wrist), ``sensor_rotation`` (the sensor in the TCP frame),
``tool_mass_kg``, ``tool_com_m`` and ``wrench_bias`` (force and torque, 6 numbers). The reading is
then ``f_s = R_ws^T (f_env + m g) + b``; its torque is the simulated one about the TCP (plus the
tool's weight and the bias).
"""

from __future__ import annotations

import json
import math
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.config import NODE, SIM
from tadmp.core.rotation import conjugate, from_rotation_vector_one, multiply_one
from tadmp.data.wrench import SensorModel
from tadmp.errors import ConfigError
from tadmp.ros2.messages import (
    node_class,
    pose_msg,
    position_of,
    sensor_qos,
    stamp_s,
    twist_applied_s,
    twist_msg,
    vector_of,
    wrench_msg,
)
from tadmp.types import Observation

__all__ = ["SimNode"]

FloatArray = NDArray[np.float64]

_LATE_RESET_S = 0.1
"""A publish thread this far behind its deadline (a stalled process) restarts its schedule
instead of bursting to catch up."""


TWIST_TIMEOUT_S = NODE.twist_timeout_s
"""A twist is integrated for at most this long after its stamp (s): then the setpoint stops."""


class SimNode(node_class()):  # type: ignore[misc]
    """rclpy node that steps a :class:`tadmp.sim.env.PegInHoleEnv` in real time."""

    def __init__(
        self,
        *,
        node_name: str = "tadmp_sim",
        parameter_overrides: list[Any] | None = None,
        context: Any = None,
    ) -> None:
        super().__init__(node_name, parameter_overrides=parameter_overrides or [], context=context)
        from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
        from std_msgs.msg import String

        from tadmp.sim.env import PegInHoleEnv, SensorParams
        from tadmp.sim.scene import PAPER_GOAL, SceneParams

        par = self.declare_parameter
        offset = float(par("offset_mm", 0.0).value) * 1e-3
        direction = math.radians(float(par("direction_deg", 0.0).value))
        yaw = math.radians(float(par("yaw_deg", 0.0).value))
        goal = np.array(par("goal", list(PAPER_GOAL)).value, dtype=np.float64)
        start = np.array(
            par("start", list(goal + np.array([0.08, 0.0, 0.12]))).value, dtype=np.float64
        )
        friction = float(par("friction", SIM.friction).value)
        noise = float(par("noise_n", SIM.noise_n).value)
        seed = int(par("seed", SIM.seed).value)
        self.rate_hz = float(par("rate_hz", SIM.rate_hz).value)
        fault_text = str(par("fault", "").value)
        self.frame_id = str(par("frame_id", "world").value)
        self.stamp_offset_s = float(par("stamp_offset_s", 0.0).value)
        q = np.array(par("tcp_orientation", [0.0, 0.0, 0.0, 1.0]).value, dtype=np.float64)
        self.sensor = SensorModel(
            frame=str(par("wrench_frame", "world").value),
            rotation=np.array(par("sensor_rotation", [0.0, 0.0, 0.0, 1.0]).value),
            tool_mass_kg=float(par("tool_mass_kg", 0.0).value),
            tool_com_m=np.array(par("tool_com_m", [0.0, 0.0, 0.0]).value),
            bias=np.array(par("wrench_bias", [0.0] * 6).value),
        )
        if q.shape != (4,) or not abs(float(np.linalg.norm(q)) - 1.0) < 1e-3:
            raise ConfigError(
                f"tcp_orientation must be a unit quaternion x, y, z, w, got {q.tolist()}"
            )
        from geometry_msgs.msg import Quaternion

        self._q = q
        self._tcp_q = q  # the TCP's orientation as last published
        self._wrench_frame = "ft_sensor" if self.sensor.frame == "tool" else self.frame_id
        if goal.shape != (3,) or start.shape != (3,):
            raise ConfigError(
                f"goal and start need 3 numbers (m), got {goal.tolist()}, {start.tolist()}"
            )
        if not self.rate_hz > 0:
            raise ConfigError(f"rate_hz must be positive, got {self.rate_hz}")
        scene = SceneParams(goal=(goal[0], goal[1], goal[2]), friction=friction, grasp_yaw=yaw,
                            grasp_offset=(offset * math.cos(direction), offset * math.sin(direction)))  # fmt: skip
        self.env = PegInHoleEnv(scene, SensorParams(noise_n=noise), seed=seed,
                                control_dt=1.0 / self.rate_hz)  # fmt: skip
        self._obs = self.env.reset(start)
        self._fault = None
        if fault_text:
            from tadmp.sim.faults import parse_fault

            fault = parse_fault(fault_text)
            if fault.kind == "workspace":
                raise ConfigError("the workspace fault belongs to the executor (its workspace "
                                  "parameter), not to the robot")  # fmt: skip
            self._fault = fault.injector()
        self._setpoint = start.copy()
        self._q_set: FloatArray | None = None  # the wrist's orientation setpoint (x, y, z, w)
        self._q_tcp_inv = conjugate(q)
        self._Quaternion = Quaternion
        self._twist = np.zeros(3)
        self._spin = np.zeros(3)
        self._twist_stamp = -math.inf  # the latest twist's stamp (s, ROS time)
        self._t_first_command: float | None = None
        self._lock = threading.Lock()
        self._String = String
        qos = sensor_qos("reliable")
        self._pub_pose = self.create_publisher(PoseStamped, "current_pose", qos)
        self._pub_twist = self.create_publisher(TwistStamped, "current_twist", qos)
        self._pub_wrench = self.create_publisher(WrenchStamped, "ft_sensor_wrench", qos)
        self._pub_state = self.create_publisher(String, "sim_state", 10)
        self.create_subscription(PoseStamped, "target_frame", self._on_frame, 10)
        # a deep queue: twists that arrive while this process waits for a core are integrated
        self.create_subscription(TwistStamped, "target_twist", self._on_twist, 200)
        self.steps = 0
        self.late_restarts = 0
        self._running = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="tadmp-sim-publish", daemon=True)

    def start_publishing(self) -> None:
        """Start the publish thread (call before spinning)."""
        self._running.set()
        self._thread.start()

    def stop_publishing(self) -> None:
        self._running.clear()
        if self._thread.is_alive():
            self._thread.join(timeout=1.0)

    def _first_command(self) -> None:
        if self._t_first_command is None:
            self._t_first_command = self.env.t

    def _on_frame(self, msg: Any) -> None:
        self._first_command()
        p = position_of(msg)
        o = msg.pose.orientation
        q = np.array([o.x, o.y, o.z, o.w])
        n = float(np.linalg.norm(q))
        if np.all(np.isfinite(p)):
            with self._lock:
                self._setpoint = p
                self._twist = np.zeros(3)
                self._spin = np.zeros(3)
                if math.isfinite(n) and abs(n - 1.0) < 1e-2:  # else: hold the orientation
                    self._q_set = multiply_one(q / n, self._q_tcp_inv)

    def _on_twist(self, msg: Any) -> None:
        self._first_command()
        v = vector_of(msg.twist.linear)
        w = vector_of(msg.twist.angular)
        t = stamp_s(msg)
        if np.all(np.isfinite(v)) and np.all(np.isfinite(w)) and math.isfinite(t):
            with self._lock:
                if t <= self._twist_stamp:
                    return  # not newer than the one it follows
                self._setpoint, self._q_set = self._integrated(t)
                self._twist, self._spin, self._twist_stamp = v, w, t

    def _integrated(self, t: float) -> tuple[FloatArray, FloatArray | None]:
        """The setpoint and the orientation setpoint at ROS time ``t`` (s): the latest twist
        integrated from its stamp to ``t``, for at most :data:`TWIST_TIMEOUT_S` (call under the
        lock).

        This is a real-time velocity controller whose clock is the stamps' (one machine): each
        twist applies from its stamp until the next one's. The physics here runs in a process
        that shares the cores; integrating over its steps instead would lose the commands of
        every step it falls behind, which a real controller does not.
        """
        if not (self._twist.any() or self._spin.any()):
            return self._setpoint, self._q_set
        dt = twist_applied_s(t, self._twist_stamp, TWIST_TIMEOUT_S)
        x = self._setpoint + self._twist * dt
        q = self._q_set
        if self._spin.any():
            q0 = q if q is not None else np.array([0.0, 0, 0, 1])
            q = multiply_one(from_rotation_vector_one(self._spin * dt), q0)
        return x, q

    def _follow(self, t: float) -> tuple[FloatArray, FloatArray | None]:
        """The setpoint and orientation setpoint of the physics step at ROS time ``t`` (s): the
        last target_frame, or the target_twists integrated to ``t`` (:meth:`_integrated`)."""
        with self._lock:
            return self._integrated(t)

    def _loop(self) -> None:
        dt = 1.0 / self.rate_hz
        env = self.env
        next_t = time.perf_counter()
        while self._running.is_set():
            next_t += dt
            wait = next_t - time.perf_counter()
            if wait > 0:
                time.sleep(wait)
            elif wait < -_LATE_RESET_S:
                next_t = time.perf_counter()
                self.late_restarts += 1
            t_ros = float(self.get_clock().now().nanoseconds) * 1e-9
            obs = env.step(*self._follow(t_ros))
            now = t_ros + self.stamp_offset_s
            seen: Observation | None = obs._replace(t=now)
            if self._fault is not None and self._t_first_command is not None:
                # a fault's time counts from the first command (the execution's start); the
                # stamps are ROS time, a stale observation keeps its old stamp
                rel = obs._replace(t=obs.t - self._t_first_command)
                faulty = self._fault(rel)
                seen = None if faulty is None else faulty._replace(t=now - (rel.t - faulty.t))
            if seen is not None:
                frame = self.frame_id
                wrist = (
                    seen.orientation if seen.orientation is not None else np.array([0, 0, 0, 1.0])
                )
                q = multiply_one(wrist, self._q)  # the wrist's rotation of the TCP
                self._tcp_q = q
                o = self._Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
                self._pub_pose.publish(pose_msg(seen.t, seen.position, o, frame))
                self._pub_twist.publish(twist_msg(seen.t, seen.velocity, frame))
                self._pub_wrench.publish(self._wrench(seen))
            self.steps += 1
            if self.steps % max(1, int(self.rate_hz / 20)) == 0:
                self._pub_state.publish(self._String(data=json.dumps(self.state())))

    def _wrench(self, obs: Observation) -> Any:
        """The wrench message of ``obs``: as the raw sensor reads the environment's force."""
        if self.sensor.identity:
            return wrench_msg(obs.t, obs.force, self.frame_id, obs.torque)
        f_s, tau_s = self.sensor.reading(obs.force, self._tcp_q, obs.torque)
        return wrench_msg(obs.t, f_s, self._wrench_frame, tau_s)

    def state(self) -> dict[str, Any]:
        """Ground truth now: sim time (s), stage, contact, tip depth (mm), inserted, peak |F| (N),
        the wrist's yaw (deg)."""
        from tadmp.sim.env import STAGES

        g = self.env.ground_truth()
        depth_target = self.env.scene.insertion_depth
        return {
            "t": self.env.t,
            "stage": STAGES[g.stage],
            "contact": g.contact,
            "depth_mm": 1e3 * g.depth,
            "inserted": bool(g.depth >= 0.95 * depth_target),
            "max_force_n": self.env.max_force,
            "wrist_yaw_deg": math.degrees(self.env.wrist_yaw()),
            "steps": self.steps,
            "late_restarts": self.late_restarts,
        }
