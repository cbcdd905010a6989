"""Two processes over loopback: ``tadmp ros2 sim`` (the robot) and ``tadmp ros2 run`` (the
executor), with the test process listening to the status and ground-truth topics.

Each scenario runs in a ROS domain of its own, with discovery on this host only (conftest).
The sensor timeout is 50 ms here instead of the default 20 ms, and the streams may resume within
1 s instead of 0.5 s: three Python processes share this machine's two cores with the rest of the
test suite, and CI runs saw stalls of 52 and 200 ms (they hold, then resume).
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("mujoco")

from rclpy.context import Context  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.signals import SignalHandlerOptions  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

TADMP = [sys.executable, "-m", "tadmp.cli"]
ROS_TIMEOUT = ["-p", "sensor_timeout_s:=0.05", "-p", "resume_timeout_s:=1.0"]

# the stand-in for a real arm's sensor: the tool points down (180 deg about x), the sensor
# is turned 30 deg about the tool axis, its reading carries a bias and a 1.2 kg tool
_Q30 = f"[0.0,0.0,{math.sin(math.radians(15)):.9f},{math.cos(math.radians(15)):.9f}]"
SENSOR = ["-p", "wrench_frame:=tool", "-p", f"sensor_rotation:={_Q30}", "-p", "tool_mass_kg:=1.2",
          "-p", "tool_com_m:=[0.0,0.0,0.05]"]  # fmt: skip
RAW_ROBOT = ["--ros-args", *SENSOR, "-p", "tcp_orientation:=[1.0,0.0,0.0,0.0]",
             "-p", "wrench_bias:=[3.0,-2.0,5.0,0.1,-0.1,0.0]", "-p", "frame_id:=base_link"]  # fmt: skip


BASE_DOMAIN = int(os.environ["ROS_DOMAIN_ID"])  # this test process's (conftest)


def domain(offset: int) -> str:
    return str((BASE_DOMAIN + 60 * offset) % 230 + 1)


class Listener:
    """Subscribes status and sim_state in this process, on its own rclpy context."""

    def __init__(self, domain_id: str) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(domain_id),
                   signal_handler_options=SignalHandlerOptions.NO)  # fmt: skip
        self.node = Node("tadmp_test_listener", context=self.context)
        self.status: list[dict] = []
        self.state: list[dict] = []
        self.stages: list[str] = []
        self.node.create_subscription(
            String, "status", lambda m: self.status.append(json.loads(m.data)), 100
        )
        self.node.create_subscription(String, "stage", lambda m: self.stages.append(m.data), 100)
        self.node.create_subscription(
            String, "sim_state", lambda m: self.state.append(json.loads(m.data)), 100
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, service: str) -> Trigger.Response:
        client = self.node.create_client(Trigger, service)
        assert client.wait_for_service(timeout_sec=20), f"no {service} service"
        future = client.call_async(Trigger.Request())
        t0 = time.monotonic()
        while not future.done() and time.monotonic() - t0 < 10:
            time.sleep(0.01)
        return future.result()

    def wait_for(self, predicate, timeout: float, what: str) -> dict:
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            for s in list(self.status):
                if predicate(s):
                    return s
            time.sleep(0.05)
        last = self.status[-1] if self.status else None
        raise AssertionError(f"timed out waiting for {what}; last status: {last}")

    def modes(self) -> list[str]:
        out: list[str] = []
        for s in self.status:
            if not out or out[-1] != s["mode"]:
                out.append(s["mode"])
        return out

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        self.node.destroy_node()
        self.context.try_shutdown()


def start(args: list[str], domain_id: str, log: Path) -> subprocess.Popen:
    env = {**os.environ, "ROS_DOMAIN_ID": domain_id, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    return subprocess.Popen([*TADMP, *args], env=env, stdout=subprocess.PIPE,
                            stderr=log.open("w"), text=True)  # fmt: skip


def end(proc: subprocess.Popen, timeout: float = 20) -> str:
    """Ctrl-C the process we started (by its PID) and return its stdout."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        raise AssertionError("the process did not end on Ctrl-C") from None
    return out


@pytest.fixture
def loop(tmp_path, sim_model):
    """Start sim + listener for a scenario; yields a function that starts the executor node."""
    procs: list[subprocess.Popen] = []
    listeners: list[Listener] = []

    def run(offset: int, sim_args: list[str], run_args: list[str], params: list[str] = ()):
        dom = domain(offset)
        listener = Listener(dom)
        listeners.append(listener)
        sim = start(["ros2", "sim", "--model", str(sim_model[1]), "--json", *sim_args], dom,
                    tmp_path / f"sim{offset}.err")  # fmt: skip
        procs.append(sim)
        ex = start(["ros2", "run", str(sim_model[1]), "--json", *run_args, "--ros-args", *ROS_TIMEOUT,
                    *params], dom, tmp_path / f"run{offset}.err")  # fmt: skip
        procs.append(ex)
        return listener, sim, ex

    yield run
    for p in procs:
        if p.poll() is None:
            end(p)
    for lst in listeners:
        lst.close()


def finish(listener, sim, ex, timeout: float):
    try:
        out, _ = ex.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        raise AssertionError(f"no end in {timeout} s; last status {listener.status[-1:]}") from None
    assert ex.returncode == 0, out
    final = json.loads(out)
    state = json.loads(end(sim))
    return final, state


def test_services_and_a_silent_robot(loop):
    listener, sim, ex = loop(3, [], [])
    listener.wait_for(lambda s: s["mode"] == "idle", 30, "the idle node")
    r = listener.call("start")
    assert r.success, r.message
    listener.wait_for(lambda s: s["mode"] == "replay" and s["ticks"] > 200, 30, "ticks")
    assert listener.call("start").success is False
    r = listener.call("stop")
    assert r.success
    listener.wait_for(lambda s: s.get("abort_reason") == "stopped", 10, "the stop")
    assert listener.call("start").success  # a new execution
    listener.wait_for(lambda s: s["mode"] == "replay" and s["ticks"] > 200, 30, "ticks again")
    end(sim)  # the robot falls silent
    st = listener.wait_for(lambda s: s.get("abort_reason") == "sensor_timeout", 10, "the timeout")
    assert st["message"].startswith("no ") and "holding position" in st["message"], st["message"]
    assert "wrench" in st["message"] or "pose" in st["message"]
    out = json.loads(end(ex))
    assert out["abort_reason"] == "sensor_timeout"


def test_record_a_bag_from_the_robot_and_train_on_it(tmp_path, sim_model):
    from tadmp import load_demonstration

    dom = domain(4)
    sim = start(["ros2", "sim", "--model", str(sim_model[1])], dom, tmp_path / "sim.err")
    try:
        bag = tmp_path / "rec.mcap"
        rec = subprocess.run([*TADMP, "ros2", "record", "--out", str(bag), "--duration", "3", "--json",
                              "--stiffness", "3000,3000,2000"],
                             env={**os.environ, "ROS_DOMAIN_ID": dom}, capture_output=True, text=True,
                             timeout=60)  # fmt: skip
        assert rec.returncode == 0, rec.stderr
        counts = json.loads(rec.stdout)["messages"]
        assert counts["/current_pose"] > 1000 and counts["/ft_sensor_wrench"] > 1000
        assert counts["/stage"] == 0  # optional: nobody published it
        demo = load_demonstration(bag)
        assert demo.n_samples > 1000
        assert abs(demo.t[-1] - demo.t[0] - demo.n_samples * 1e-3) < 0.5  # 1 kHz stamps
        assert abs(demo.position - sim_model[0].dmp.start_).max() < 1e-3  # the robot at rest
        assert demo.labels is None
        np.testing.assert_array_equal(demo.stiffness, [3000.0, 3000.0, 2000.0])  # kept for learn
    finally:
        end(sim)
    # nobody publishes in this domain: nothing is written, one line says why
    empty = tmp_path / "empty.mcap"
    rec = subprocess.run([*TADMP, "ros2", "record", "--out", str(empty), "--duration", "1"],
                         env={**os.environ, "ROS_DOMAIN_ID": domain(5)}, capture_output=True,
                         text=True, timeout=60)  # fmt: skip
    assert rec.returncode == 2
    assert "no messages on ['/current_pose', '/ft_sensor_wrench']" in rec.stderr
    assert len(rec.stderr.strip().splitlines()) == 1
    assert (
        not empty.exists()
        and sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    )


@pytest.mark.parametrize(
    ("offset", "fault", "reason"),
    [(6, "nan@3:1.0", "sensor_fault"), (7, "stale@3:2.0", "sensor_timeout"),
     (8, "spike@3:1.0", "force_limit")],
)  # fmt: skip
def test_robot_faults_over_ros2(loop, offset, fault, reason):
    # Each fault lasts 1 s of the robot's time. A 10 ms spike is 10 wrench messages and the sensor
    # QoS keeps the last 10: an executor process held off the loaded CI machine's cores for some
    # 20 ms can miss them all (a CI run saw the execution finish without noticing the spike).
    listener, sim, ex = loop(offset, ["--fault", fault], ["--autostart", "--exit-on-finish"])
    final, _ = finish(listener, sim, ex, timeout=60)
    assert final["mode"] == "aborted" and final["abort_reason"] == reason, final["message"]
    assert any(s.get("abort_reason") == reason for s in listener.status)  # said on the topic


@pytest.mark.parametrize(("offset", "sim_args", "node_args"),
                         [(9, [], ["--command-mode", "twist"]),
                          (10, ["--offset-mm", "3", "--fault", "dropout@10:0.15"], [])])  # fmt: skip
def test_a_raw_sensor_in_a_rotated_frame_with_bias_and_tool_weight(loop, offset, sim_args,
                                                                   node_args):
    # the node tares at the start and turns the reading into the world frame: the nominal run
    # (commanding twists) flags nothing, the jam is flagged and recovered by the spiral, as with a
    # world-frame, tared wrench; the second run's streams also stall for 150 ms in the approach,
    # and it resumes where it held (the stalled robot's run below is a world-frame one)
    listener, sim, ex = loop(offset, [*sim_args, *RAW_ROBOT],
                             ["--autostart", "--exit-on-finish", *node_args], SENSOR)  # fmt: skip
    final, state = finish(listener, sim, ex, timeout=150)
    assert final["mode"] == "done", final["message"]
    assert state["inserted"] and state["depth_mm"] > 0.95 * 30
    bias = final["sensor"]["bias"]
    np.testing.assert_allclose(bias[:3], [3.0, -2.0, 5.0], atol=0.2)  # the tare found it
    assert final["ignored_stale"] == {"pose": 0, "twist": 0, "wrench": 0}
    assert final["rate_hz"] > 500  # the benchmark measures it; this only catches a broken loop
    stages = [s["stage"] for s in listener.status]
    assert {"approach", "alignment", "insertion"} <= set(stages)
    if sim_args:
        assert final["failure_detected"] and final["recovery_succeeded"]
        assert listener.modes()[-4:] == ["replay", "recovery", "replay", "done"]
        said = [s["message"] for s in listener.status]
        assert any("spiral" in m for m in said), said[-5:]
        assert final["stalls"] >= 1
        # the 150 ms of the robot's time without messages, measured on the node's clock: a
        # simulated robot that ran late catches up by publishing faster, so the gap the node sees
        # can be shorter (a CI run saw 90 ms); it must be past the 20 ms sensor timeout
        gaps = [int(m.split()[3]) for m in said if m.startswith("resumed after a ")]
        assert gaps and max(gaps) > 20, said[-5:]
    else:
        assert final["command_mode"] == "twist"
        assert listener.modes()[-2:] == ["replay", "done"]
        # the sensed stage goes through the stages in order, once each (the stage sequencer; the
        # first, said at the first tick, may come before the listener is matched)
        order = ["approach", "alignment", "insertion"]
        assert listener.stages in (order, order[1:]), listener.stages
        # a nominal run flags nothing, also when this machine's load makes the robot's steps late
        # (the robot integrates each twist from its stamp, as a real-time controller would)
        assert not final["failure_detected"], final["message"]


def test_a_yawed_grasp_is_recovered_over_ros2_from_the_raw_sensors_torque(loop):
    # the raw sensor above, the peg turned 6 deg and 2 mm off in the gripper: the node moves the
    # torque into the world, the rotational search centres the peg from it and turns the wrist
    # through target_frame's orientation
    robot = ["--yaw-deg", "6", "--offset-mm", "2", "--direction-deg", "90", *RAW_ROBOT]
    listener, sim, ex = loop(19, robot, ["--autostart", "--exit-on-finish"],
                             [*SENSOR, "-p", "use_torque:=true"])  # fmt: skip
    final, state = finish(listener, sim, ex, timeout=150)
    assert final["mode"] == "done", final["message"]
    assert final["recovery_strategy"] == "rotational" and final["recovery_succeeded"]
    # the peg went in turned within what the clearance allows (about 3.5 deg for 33 mm in 35 mm,
    # 3.7 with the rounding of the wrist's measured yaw): the wrist's own yaw, measured
    assert state["inserted"] and abs(6.0 + state["wrist_yaw_deg"]) < 3.7
    # the yaw the search commanded when the peg dropped: towards the grasp's, within the
    # clearance of it on either side. Over ROS 2 the moment of the drop varies with the messages'
    # timing: once in eight runs the command was 3.74 deg short of the grasp's 6 deg, and once
    # (a CI run) 0.56 deg past it; the peg went in both times
    assert final["recovery_yaw_deg"] < 0.0 and abs(6.0 + final["recovery_yaw_deg"]) < 4.2
    said = [s["message"] for s in listener.status]
    assert any("rotational search found the hole at yaw" in m for m in said), said[-5:]


def test_a_robot_that_stalls_beyond_the_resume_timeout_ends_the_execution(loop):
    # (a 150 ms stall, within it, resumes: the raw-sensor jam above)
    listener, sim, ex = loop(12, ["--fault", "dropout@10:1.5"], ["--autostart", "--exit-on-finish"])
    final, _ = finish(listener, sim, ex, timeout=120)
    assert final["mode"] == "aborted", final["message"]
    assert final["abort_reason"] == "sensor_timeout"
    assert "to resume" in final["message"]


def test_a_biased_sensor_is_refused_at_the_start_until_tared(loop):
    bias = ["--ros-args", "-p", "wrench_bias:=[8.0,-5.0,12.0,0.0,0.0,0.0]"]
    listener, sim, ex = loop(13, bias, ["--autostart"])
    st = listener.wait_for(lambda s: s["message"].startswith("refused to start"), 30, "the refusal")
    # |(8, -5, 12)| = 15.26 N, with the simulated sensor's noise
    assert re.search(r"the wrench reads 15\.[23] N with the robot in free space", st["message"])
    assert "tare the sensor or set wrench_frame" in st["message"]
    assert st["mode"] == "idle" and st["ticks"] == 0
    r = listener.call("start")
    if r.success:  # the streams stalled (a loaded machine): the start waits for 0.2 s of data
        assert r.message.startswith("starting once"), r.message
        listener.wait_for(lambda s: s.get("refusals") == 2, 30, "the second refusal")
    else:
        assert re.search(r"reads 15\.[23] N", r.message), r.message
    r = listener.call("tare")
    m = re.match(r"tared: force bias \[(\S+), (\S+), (\S+)\] N", r.message)
    assert r.success and m, r.message
    np.testing.assert_allclose([float(v) for v in m.groups()], [8.0, -5.0, 12.0], atol=0.05)
    r = listener.call("start")
    assert r.success, r.message
    listener.wait_for(lambda s: s["mode"] == "replay" and s["ticks"] > 200, 30, "ticks")
    assert not listener.call("tare").success  # refused while an execution runs
    out = json.loads(end(ex))
    assert out["refusals"] == 2 and not out["failure_detected"]


def test_the_search_bound_holds_under_a_force_bias_over_ros2(loop):
    # 15 N appear on the sensor during the spiral search (36 s: the jam is flagged near 32 s)
    listener, sim, ex = loop(14, ["--offset-mm", "3", "--fault", "bias@36"],
                             ["--autostart", "--exit-on-finish"])  # fmt: skip
    final, state = finish(listener, sim, ex, timeout=150)
    assert final["abort_reason"] == "search_bound", final["message"]
    assert "travel bound" in final["message"] and "bounds +10/-50 mm" in final["message"]
    assert final["failure_detected"] and not final["recovery_succeeded"]


@pytest.mark.parametrize(
    ("offset", "robot", "check", "failing"),
    [
        (15, [], ["--model"], []),
        (16, ["--ros-args", "-p", "wrench_bias:=[8.0,-5.0,12.0,0.0,0.0,0.0]"], ["--model"], ["bias"]),
        (17, ["--ros-args", "-p", "stamp_offset_s:=-2.0"], [], ["stamps"]),
        (18, RAW_ROBOT, ["--wrench-frame", "tool", "--sensor-rotation", _Q30.strip("[]"),
                         "--tool-mass", "1.2", "--tool-com", "0,0,0.05", "--tare", "0.2"], []),
    ],
)  # fmt: skip
def test_ros2_check_passes_a_good_robot_and_names_what_is_wrong(tmp_path, sim_model, offset, robot,
                                                                check, failing):  # fmt: skip
    dom = domain(offset)
    sim = start(["ros2", "sim", "--model", str(sim_model[1]), *robot], dom, tmp_path / "sim.err")
    try:
        if check[:1] == ["--model"]:
            check = ["--model", str(sim_model[1]), *check[1:]]
        # a generous interval limit: the loaded CI machine's publish thread runs late at times
        out = subprocess.run([*TADMP, "ros2", "check", "--duration", "2", "--sensor-timeout", "0.5",
                              "--json", *check], env={**os.environ, "ROS_DOMAIN_ID": dom},
                             capture_output=True, text=True, timeout=60)  # fmt: skip
    finally:
        end(sim)
    result = json.loads(out.stdout)
    bad = [it["name"] for it in result["items"] if not it["ok"]]
    assert bad == failing, result["items"]
    assert out.returncode == (1 if failing else 0) and result["passed"] == (not failing)
    assert result["messages"]["ft_sensor_wrench"] > 500  # 2 s at 1 kHz; fewer on a loaded machine
