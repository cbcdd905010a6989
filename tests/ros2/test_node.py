"""The executor node in-process: parameters, services, stale messages, watchdog, twist mode."""

from __future__ import annotations

import copy
import dataclasses
import json
import re
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import TwistStamped  # noqa: E402
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from tadmp.config import EXECUTOR, NODE  # noqa: E402
from tadmp.errors import ConfigError, ModelFileError  # noqa: E402
from tadmp.ros2 import parameters  # noqa: E402
from tadmp.ros2.messages import pose_msg, twist_msg, wrench_msg  # noqa: E402
from tadmp.ros2.node import ExecutorNode  # noqa: E402


@pytest.fixture
def context():
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    ctx.try_shutdown()


@pytest.fixture
def make_node(context, sim_model):
    nodes = []

    def make(prefill=1.0, **params):
        """The node; its stream window already holds 0.25 s of the robot standing still at the
        start before t = ``prefill`` s (what the start check and tare read; ``None``: empty), so
        that a start goes ahead on the first message a test feeds from then."""
        node = ExecutorNode(sim_model[0], context=context,
                            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])  # fmt: skip
        if prefill is not None:
            for t in np.arange(prefill - 0.25, prefill, 0.001):
                node._window.add(t, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), sim_model[0].dmp.start_,
                                 (0.0, 0.0, 0.0, 1.0))  # fmt: skip
        sent = []
        # what the node commands, in order (copies: the node fills one message in place)
        node._cmd_pub.publish = lambda m: sent.append(copy.deepcopy(m))
        node.sent = sent
        nodes.append(node)
        return node

    yield make
    for n in nodes:
        n.destroy_node()


def feed(node, start, t0, n, dt=0.001, force=(0.0, 0.0, 0.0)):
    """n ticks at rest at ``start``: pose, twist, wrench per tick, stamps t0 + i dt."""
    for i in range(n):
        t = t0 + i * dt
        node._on_pose(pose_msg(t, start))
        node._on_twist(twist_msg(t, np.zeros(3)))
        node._on_wrench(wrench_msg(t, np.array(force)))


def trigger(handler):
    return handler(Trigger.Request(), Trigger.Response())


def test_bad_parameters_give_clear_errors(context, sim_model, tmp_path):
    model, _ = sim_model
    with pytest.raises(ConfigError, match="command_mode must be one of"):
        ExecutorNode(
            model, context=context, parameter_overrides=[Parameter("command_mode", value="joint")]
        )
    four = dataclasses.replace(model, dmp=copy.copy(model.dmp))
    four.dmp.n_dims_ = 4  # a model with a fourth position axis cannot go through geometry_msgs
    with pytest.raises(ConfigError, match="4 position and 3 force axes"):
        ExecutorNode(four, context=context)
    with pytest.raises(ConfigError, match="no model"):
        ExecutorNode(context=context)
    with pytest.raises(ModelFileError):
        ExecutorNode(
            context=context,
            parameter_overrides=[Parameter("model_path", value=str(tmp_path / "none.npz"))],
        )
    for name, value in (("sensor_timeout_s", 0.0), ("rate_hz", -1.0), ("tare_s", float("nan")),
                        ("twist_timeout_s", 0.0)):  # fmt: skip
        with pytest.raises(ConfigError, match=f"must be positive: {name} = {value}$"):
            ExecutorNode(model, context=context, parameter_overrides=[Parameter(name, value=value)])


def test_start_stop_services_and_a_fresh_execution(make_node, sim_model):
    model, _ = sim_model
    node = make_node()
    assert node.status()["mode"] == "idle"
    feed(node, model.dmp.start_, 1.0, 5)
    assert node.ticks == 0 and not node.sent  # nothing commanded before start
    assert trigger(node._srv_stop).success is False
    r = trigger(node._srv_start)
    assert r.success and r.message == "started"
    assert trigger(node._srv_start).success is False  # one execution at a time
    feed(node, model.dmp.start_, 2.0, 250)
    assert node.ticks == 250 and len(node.sent) == 250
    assert node.status()["mode"] == "replay"
    r = trigger(node._srv_stop)
    assert r.success
    st = node.status()
    assert st["mode"] == "aborted" and st["abort_reason"] == "stopped"
    assert "stop service" in st["message"]
    # the hold command repeats the last setpoint
    np.testing.assert_allclose(
        [
            node.sent[-1].pose.position.x,
            node.sent[-1].pose.position.y,
            node.sent[-1].pose.position.z,
        ],
        [
            node.sent[-2].pose.position.x,
            node.sent[-2].pose.position.y,
            node.sent[-2].pose.position.z,
        ],
    )
    assert trigger(node._srv_start).success  # a new execution after the stop
    assert node.status()["mode"] == "replay" and node.ticks == 0


def test_parameter_defaults_are_the_configs(make_node):
    node = make_node()
    declared = set(node.get_parameters_by_prefix("")) - {"use_sim_time",
                                                         "start_type_description_service"}  # rclpy's own
    assert declared == set(parameters.names())  # exactly the declared ones, no more
    for p in parameters.PARAMETERS:
        want = parameters.default(p)
        if want == []:  # an empty array is declared with its type and no value
            assert node.get_parameter_or(p.name).value is None, p.name
            continue
        value = node.get_parameter(p.name).value
        if p.name == "tare_on_start":
            want = NODE.wrench_frame == "tool"
        assert (list(value) if p.type.startswith("tuple") else value) == want, p.name
    assert node.node_config == dataclasses.replace(NODE, tare_on_start=False)
    feed(node, np.zeros(3), 1.0, 5)
    assert trigger(node._srv_start).success
    ex = node.execution  # every executor default the node does not set is the config's too
    for name, value in EXECUTOR.kwargs().items():
        assert getattr(ex.config, name) == value, name
    assert not node.use_torque and ex.strategy.name == "spiral"


def test_an_optional_executor_parameter_takes_zero_for_none(make_node, context, sim_model):
    node = make_node(contact_wait_s=0.0, contact_tolerance_m=0.004)
    cfg = node.executor_config
    assert cfg.contact_wait_s is None and cfg.contact_tolerance_m == 0.004
    assert cfg.contact_force_n is None  # declared 0.0: none, half the demonstrated force
    assert node.get_parameter("contact_force_n").value == 0.0
    with pytest.raises(ConfigError, match="must be positive: jam_depth_m = -0.001$"):
        ExecutorNode(sim_model[0], context=context,
                     parameter_overrides=[Parameter("jam_depth_m", value=-0.001)])  # fmt: skip


def test_stale_and_out_of_order_messages_are_ignored(make_node, sim_model):
    model, _ = sim_model
    node = make_node(autostart=True, prefill=5.0)
    feed(node, model.dmp.start_, 5.0, 10)
    node._on_wrench(wrench_msg(5.003, np.zeros(3)))  # older than the last (5.009)
    node._on_wrench(wrench_msg(5.009, np.zeros(3)))  # repeated stamp
    node._on_pose(pose_msg(4.0, model.dmp.start_ + 1.0))  # an old pose far away
    assert node.ticks == 10
    assert node.status()["ignored_stale"] == {"pose": 1, "twist": 0, "wrench": 2}
    np.testing.assert_allclose(node._pos, model.dmp.start_)


def test_gaps_in_the_wrench_stream_are_counted(make_node, sim_model):
    node = make_node(autostart=True)
    start = sim_model[0].dmp.start_
    feed(node, start, 1.0, 100)
    feed(node, start, 1.0 + 0.001 * 120, 100)  # 20 messages missing: a 21 ms interval
    feed(node, start, 1.0 + 0.001 * 221, 100)  # 1 missing: 2 ms, jitter rather than a gap
    gaps = node.status()["wrench_gaps"]
    assert gaps["count"] == 1 and gaps["longest_ms"] == pytest.approx(21.0)
    feed(node, start, 1.0 + 0.001 * 330, 100)  # 10 missing: 11 ms, a second gap, not the longest
    gaps = node.status()["wrench_gaps"]
    assert gaps["count"] == 2 and gaps["longest_ms"] == pytest.approx(21.0)
    trigger(node._srv_stop)
    trigger(node._srv_start)  # a new execution counts its own
    assert node.status()["wrench_gaps"] == {"count": 0, "longest_ms": 0.0}


@pytest.mark.parametrize("mode", ["pose", "twist"])
def test_silent_wrench_stream_holds_and_says_why(make_node, sim_model, mode):
    node = make_node(autostart=True, command_mode=mode, sensor_timeout_s=0.02)
    feed(node, sim_model[0].dmp.start_, 1.0, 20)
    # the rounds at given times after the last message arrived (whatever this machine's load)
    t0 = max(node.streams.last_wall.values())
    node._watchdog(t0 + 0.001)
    assert node.status()["mode"] == "replay"  # fresh data: nothing happens
    node.streams.last_wall["wrench"] = t0 - 0.05
    node.streams.watchdog_ran(t0 - 0.05)  # the watchdog itself ran late: it waits a round
    node._watchdog(t0 + 0.002)
    assert node.status()["mode"] == "replay"
    n_sent = len(node.sent)
    node._watchdog(t0 + 0.003)
    st = node.status()
    assert st["mode"] == "replay"  # over sensor_timeout_s, within resume_timeout_s: a hold
    assert st["message"].startswith("no wrench messages for") and "holding position" in st["message"]
    assert len(node.sent) == n_sent + 1  # the hold command, once
    hold = node.sent[-1]
    if mode == "twist":
        assert isinstance(hold, TwistStamped)
        assert (hold.twist.linear.x, hold.twist.linear.y, hold.twist.linear.z) == (0.0, 0.0, 0.0)
    node._watchdog(t0 + 0.004)
    assert len(node.sent) == n_sent + 1
    node.streams.last_wall["wrench"] = t0 - 0.6  # past resume_timeout_s (0.5 s)
    node._watchdog(t0 + 0.005)
    st = node.status()
    assert st["mode"] == "aborted" and st["abort_reason"] == "sensor_timeout"
    assert st["message"].startswith("no wrench messages for 6") and "to resume" in st["message"]
    published = json.loads(json.dumps(st))  # the status is JSON as published
    assert published["abort_reason"] == "sensor_timeout"


@pytest.mark.parametrize("mode", ["pose", "twist"])
def test_streams_that_come_back_resume_the_execution(make_node, sim_model, mode):
    node = make_node(autostart=True, sensor_timeout_s=0.02, command_mode=mode)
    start = sim_model[0].dmp.start_
    feed(node, start, 1.0, 20)
    t0 = max(node.streams.last_wall.values())  # the last message's arrival
    node.streams.watchdog_ran(t0)  # the watchdog's last round, then one 1 ms later
    node.streams.last_wall["wrench"] = t0 - 0.15
    node._watchdog(t0 + 0.001)
    assert node.execution.holding
    n_sent = len(node.sent)  # with the hold command
    feed(node, start, 1.169, 5)  # 150 ms after the last stamp
    st = node.status()
    assert st["mode"] == "replay" and st["stalls"] == 1 and not node.execution.holding, st["message"]
    assert node.ticks == 25 and len(node.sent) == n_sent + 5  # a command on every tick again
    if mode == "twist":  # the dead reckoning goes on from the hold
        v = node.sent[-1].twist.linear
        assert np.isfinite([v.x, v.y, v.z]).all()
        assert node.twists.sent_at == pytest.approx(node.sent[-1].header.stamp.sec
                                             + 1e-9 * node.sent[-1].header.stamp.nanosec)  # fmt: skip


def test_status_reports_rate_and_latency(make_node, sim_model):
    now = time.time()  # the ROS clock's time base
    node = make_node(autostart=True, prefill=now - 0.2)
    feed(node, sim_model[0].dmp.start_, now - 0.2, 200)  # stamped over the last 200 ms
    st = node.status()
    assert st["ticks"] == 200
    assert st["rate_hz"] > 0  # ticks per second of wall time: as fast as the test feeds them
    lat = st["latency_us"]
    assert 0.0 < lat["median"] < 1e6 and lat["p99"] < 1e6  # stamp to publication: under a second


def test_topics_are_remappable_and_namespaced(sim_model):
    ctx = Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO,
               args=["--ros-args", "-r", "__ns:=/robot", "-r", "ft_sensor_wrench:=/ati/wrench",
                     "-p", "command_mode:=twist"])  # fmt: skip
    try:
        node = ExecutorNode(sim_model[0], context=ctx)
        subs = {s.topic_name for s in node.subscriptions}
        pubs = {p.topic_name for p in node.publishers}
        assert subs == {"/robot/current_pose", "/robot/current_twist", "/ati/wrench"}
        assert "/robot/target_twist" in pubs and "/robot/status" in pubs and "/robot/stage" in pubs
        services = {name for name, _ in node.get_service_names_and_types_by_node(node.get_name(), "/robot")}
        assert services >= {"/robot/start", "/robot/stop"}
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def test_goal_outside_the_workspace_aborts_and_holds(make_node, sim_model):
    model = sim_model[0]
    lo, hi = model.dmp.start_ - 0.2, model.dmp.start_ + 0.2
    lo[2] = model.goal[2] + 0.01  # the table top is above the goal
    node = make_node(autostart=True, workspace=[*lo, *hi])
    feed(node, model.dmp.start_, 1.0, 5)
    st = node.status()
    assert st["mode"] == "aborted" and st["abort_reason"] == "workspace"
    assert "outside the workspace" in st["message"]
    with pytest.raises(ConfigError, match="6 numbers"):
        make_node(workspace=[0.0, 0.0, 0.0])


def test_nan_and_force_spikes_from_the_driver_end_in_their_transitions(make_node, sim_model):
    start = sim_model[0].dmp.start_
    node = make_node(autostart=True, sensor_timeout_s=0.02)
    feed(node, start, 1.0, 20)
    feed(node, start, 1.02, 30, force=(float("nan"), 0.0, 0.0))  # 30 ms of NaN force
    st = node.status()
    assert st["mode"] == "aborted" and st["abort_reason"] == "sensor_fault", st["message"]
    assert all(np.isfinite([m.pose.position.x, m.pose.position.y, m.pose.position.z]).all() for m in node.sent)
    node = make_node(autostart=True)
    feed(node, start, 1.0, 20)
    feed(node, start, 1.02, 2, force=(0.0, 0.0, 100.0))  # a 100 N spike
    st = node.status()
    assert st["abort_reason"] == "force_limit" and "retracting" in st["message"]


def test_commands_carry_the_poses_frame_id_or_the_parameter(make_node, sim_model):
    start = sim_model[0].dmp.start_
    node = make_node(autostart=True)
    for i in range(5):
        t = 1.0 + i * 1e-3
        node._on_pose(pose_msg(t, start, frame="base_link"))
        node._on_wrench(wrench_msg(t, np.zeros(3)))
    assert node.sent and all(m.header.frame_id == "base_link" for m in node.sent)
    node = make_node(autostart=True, frame_id="table")
    feed(node, start, 1.0, 5)
    assert node.sent and all(m.header.frame_id == "table" for m in node.sent)


def test_a_biased_wrench_refuses_the_start_and_a_tare_fixes_it(make_node, sim_model):
    start = sim_model[0].dmp.start_
    node = make_node(prefill=None)
    feed(node, start, 1.0, 300, force=(8.0, -5.0, 12.0))
    r = trigger(node._srv_start)
    assert not r.success
    assert r.message.startswith("refused to start: the wrench reads 15.3 N with the robot in free")
    assert node.status()["mode"] == "idle" and node.status()["message"] == r.message
    r = trigger(node._srv_tare)
    assert r.success and r.message.startswith("tared: force bias [8.0, -5.0, 12.0] N")
    assert trigger(node._srv_start).success
    feed(node, start, 1.3, 10, force=(8.0, -5.0, 12.0))
    assert not node.execution.status.failure_detected and node.ticks == 10
    assert not trigger(node._srv_tare).success  # not while an execution runs


def test_the_tare_needs_a_still_robot_and_enough_data(make_node, sim_model):
    start = sim_model[0].dmp.start_
    node = make_node(prefill=None, wrench_frame="tool", tool_mass_kg=1.0)
    assert node.tare_on_start  # the default with a sensor frame
    r = trigger(node._srv_start)
    assert r.success and r.message.startswith("starting once 0.2 s")  # waits for the data
    assert node.execution is None
    for i in range(300):  # moving 10 mm/s: no tare, no start
        t = 1.0 + i * 1e-3
        node._on_pose(pose_msg(t, start + np.array([0.01 * (t - 1.0), 0.0, 0.0])))
        node._on_wrench(wrench_msg(t, np.array([0.0, 0.0, -9.81])))
    assert node.execution is None
    assert re.search(r"the robot moved 1\.\d mm during the 0\.2 s tare \(limit 0\.5 mm\)", node.message)
    with pytest.raises(ConfigError, match="wrench_frame must be one of"):
        make_node(wrench_frame="flange")


def test_the_tare_and_the_start_check_read_the_tool_at_its_pose_orientation(make_node, sim_model):
    # a 1.2 kg tool pointing down (180 deg about x), its centre of mass 50 mm out along the
    # tool axis, a sensor turned 30 deg about that axis, and a bias: the tare must take the
    # weight where the pose says it hangs (it reads +11.8 N along the sensor's z), the start
    # check must find free space, and the tare service says what it found
    from geometry_msgs.msg import Quaternion
    from scipy.spatial.transform import Rotation

    start = sim_model[0].dmp.start_
    r_wt = Rotation.from_euler("x", np.pi)
    r_ts = Rotation.from_euler("z", 30.0, degrees=True)
    com = np.array([0.0, 0.0, 0.05])
    g_s = (r_wt * r_ts).inv().apply(1.2 * np.array([0.0, 0.0, -9.81]))
    bias_f, bias_t = np.array([3.0, -2.0, 5.0]), np.array([0.1, 0.0, -0.05])
    node = make_node(prefill=None, wrench_frame="tool", tool_mass_kg=1.2, tool_com_m=com.tolist(),
                     sensor_rotation=r_ts.as_quat().tolist())  # fmt: skip
    x, y, z, w = r_wt.as_quat()
    for i in range(300):
        t = 1.0 + i * 1e-3
        node._on_pose(pose_msg(t, start, Quaternion(x=x, y=y, z=z, w=w)))
        node._on_twist(twist_msg(t, np.zeros(3)))
        node._on_wrench(wrench_msg(t, g_s + bias_f, torque=np.cross(com, g_s) + bias_t))
    r = trigger(node._srv_tare)
    assert r.success, r.message
    np.testing.assert_allclose(node.sensor.bias, np.r_[bias_f, bias_t], atol=1e-9)
    assert r.message == "tared: force bias [3.0, -2.0, 5.0] N, torque bias [0.1, 0.0, -0.05] N m"
    r = trigger(node._srv_start)
    assert r.success, r.message  # the start tares again (tare_on_start) and finds free space
    np.testing.assert_allclose(node.sensor.bias, np.r_[bias_f, bias_t], atol=1e-9)


def test_the_tare_service_refuses_a_moving_robot(make_node, sim_model):
    start = sim_model[0].dmp.start_
    node = make_node(prefill=None)
    for i in range(300):
        t = 1.0 + i * 1e-3
        node._on_pose(pose_msg(t, start + np.array([0.01 * (t - 1.0), 0.0, 0.0])))
        node._on_wrench(wrench_msg(t, np.array([1.0, 0.0, 0.0])))
    r = trigger(node._srv_tare)
    assert not r.success and r.message.startswith("the robot moved 2.0 mm during the 0.2 s tare")
    np.testing.assert_array_equal(node.sensor.bias, np.zeros(6))  # nothing changed


def test_a_finished_execution_sends_nothing_when_the_streams_fall_silent(make_node, sim_model):
    node = make_node(autostart=True, sensor_timeout_s=0.02)
    feed(node, sim_model[0].dmp.start_, 1.0, 20)
    trigger(node._srv_stop)
    assert node.execution.finished
    n_sent = len(node.sent)
    node.streams.last_wall["wrench"] = time.monotonic() - 0.15
    node._watchdog()
    node._watchdog()
    assert len(node.sent) == n_sent and node.status()["abort_reason"] == "stopped"


def test_an_exception_in_a_callback_stops_the_execution_and_the_node_survives(make_node, sim_model):
    model, _ = sim_model
    node = make_node(autostart=True, prefill=5.0)
    feed(node, model.dmp.start_, 5.0, 10)
    assert node._busy()

    def broken(obs):
        raise ValueError("a bug")

    node.execution.step = broken
    on_wrench = node._guarded(node._on_wrench)
    assert on_wrench(wrench_msg(5.02, np.zeros(3))) is None  # no exception leaves the callback
    st = node.status()
    assert node.errors == 1 and st["errors"] == 1
    assert st["mode"] == "aborted" and st["abort_reason"] == "stopped"
    assert "internal error (ValueError in _on_wrench: a bug)" in st["message"]
    # a service whose callback raises still answers, with the error
    node.tare = lambda: 1 / 0
    r = node._guarded(node._srv_tare)(Trigger.Request(), Trigger.Response())
    assert r.success is False and "ZeroDivisionError" in r.message and node.errors == 2


def test_the_node_commands_the_learnt_orientation_and_passes_the_angular_velocity(context, demo):
    """A 6-DoF model with the angular velocity among its features: target_frame carries the
    orientation DMP from the pose's orientation, and the twist's angular part reaches the
    executor (a model that needs it refuses to start without)."""
    import sys
    from pathlib import Path

    from geometry_msgs.msg import Quaternion
    from scipy.spatial.transform import Rotation

    sys.path.insert(0, str(Path(__file__).parents[1]))
    from fake_robot import K
    from synthetic import with_orientation
    from tadmp import TaskModel

    d6 = with_orientation(demo)
    model = TaskModel.learn(d6, stiffness=K, features="paper+angular_velocity")
    bare = ExecutorNode(model, context=context)
    try:  # without a twist stream the start is refused, in words
        for i in range(300):
            bare._on_pose(pose_msg(1.0 + i * 1e-3, model.dmp.start_))
            bare._on_wrench(wrench_msg(1.0 + i * 1e-3, np.zeros(3)))
        ok, why = bare.start()
        assert not ok and "no current_twist has arrived" in why
    finally:
        bare.destroy_node()
    node = ExecutorNode(model, context=context, parameter_overrides=[Parameter("autostart", value=True)])
    sent = []
    node._cmd_pub.publish = lambda m: sent.append(copy.deepcopy(m))
    try:
        q0 = d6.orientation[0]
        start = model.dmp.start_
        for i in range(300):
            t = 1.0 + i * 1e-3
            node._on_pose(pose_msg(t, start, Quaternion(x=q0[0], y=q0[1], z=q0[2], w=q0[3])))
            tw = twist_msg(t, np.zeros(3))
            tw.twist.angular.z = 0.01
            node._on_twist(tw)
            node._on_wrench(wrench_msg(t, np.zeros(3)))
        assert node.status()["mode"] == "replay" and len(sent) > 50  # after the start check
        ex = node.execution
        assert ex._obs.angular_velocity[2] == 0.01  # the twist's angular part, as observed
        Q = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                       m.pose.orientation.w] for m in sent])  # fmt: skip
        ro = model.orientation_dmp.rollout(start_orientation=q0, dt=ex.dt_nominal)
        k = len(Q)
        err = (Rotation.from_quat(Q) * Rotation.from_quat(ro.orientation[:k]).inv()).magnitude()
        assert np.degrees(err).max() < 1e-7  # the learnt orientation, one tick per message
        turned = (Rotation.from_quat(Q[-1]) * Rotation.from_quat(q0).inv()).magnitude()
        assert np.degrees(turned) > 1e-5  # it has begun to turn (minimum jerk: slowly at first)
    finally:
        node.destroy_node()


def test_the_node_clock_is_the_system_clock_unless_ros_time_is_active(make_node):
    import time

    node = make_node()
    assert abs(node._now_ns() - time.time_ns()) < 50_000_000  # the direct read: system time
    assert node.status()["scheduling"] == "normal"  # the test process: no realtime priority
    sim = make_node(prefill=None, use_sim_time=True)
    assert sim._clock.ros_time_is_active and sim._now_ns() == 0  # no /clock message yet: 0
    assert trigger(node._srv_start).success
    feed(node, node.model.dmp.start_, 2.0, 3)
    stamp = node.sent[-1].header.stamp
    sent_ns = stamp.sec * 1_000_000_000 + stamp.nanosec
    assert abs(sent_ns - time.time_ns()) < 1_000_000_000  # commands carry the node's clock
