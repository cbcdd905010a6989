"""`tadmp ros2 check`'s verdicts (tadmp.ros2.check.judge): each rule fails on its own fault."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

pytest.importorskip("rclpy")

from tadmp.data.wrench import SensorModel
from tadmp.ros2.check import TOPICS, CheckConfig, Heard, judge, render

DOWN = tuple(Rotation.from_euler("x", 180, degrees=True).as_quat())


def heard(n=3000, rate=1000.0, force=(0.0, 0.0, 0.0), q=(0.0, 0.0, 0.0, 1.0), age=0.001,
          frames=("world", "world"), twist=True, gap_at=None):  # fmt: skip
    h = Heard()
    t = 100.0 + np.arange(n) / rate
    if gap_at is not None:
        t[gap_at:] += 0.05
    for topic in TOPICS:
        if topic == "current_twist" and not twist:
            continue
        h.stamps[topic] = list(t)
        h.received[topic] = list(t + age)
    h.frames["current_pose"] = {frames[0]}
    h.frames["current_twist"] = {frames[0]}
    h.frames["ft_sensor_wrench"] = {frames[1]}
    h.force = [tuple(force)] * n
    h.orientation = [tuple(q)] * n
    return h


def verdicts(items):
    return {it.name: it.ok for it in items}


def failed(items):
    return [it.name for it in items if not it.ok]


def test_a_good_robot_passes_every_item(teleop_model):
    items = judge(heard(), model=teleop_model)
    assert failed(items) == [], render(items)
    assert [it.name for it in items] == ["rate current_pose", "rate current_twist",
                                         "rate ft_sensor_wrench", "frame_id", "stamps", "bias"]  # fmt: skip
    assert render(items)[0].startswith("PASS rate current_pose: 1000 Hz")


def test_slow_and_gappy_streams_fail_their_rate():
    assert failed(judge(heard(rate=200.0))) == [f"rate {t}" for t in TOPICS]
    items = judge(heard(gap_at=1500))
    assert failed(items) == [f"rate {t}" for t in TOPICS]
    assert "a gap over the sensor timeout (20 ms)" in items[0].detail
    assert not failed(judge(heard(gap_at=1500), config=CheckConfig(max_interval_s=0.1)))
    items = judge(heard(twist=False))
    assert verdicts(items)["rate current_twist"] and "absent" in items[1].detail
    assert [it.name for it in items[:3]] == [f"rate {t}" for t in TOPICS]  # the wrench still judged
    slow_wrench = heard(twist=False)
    for key in ("stamps", "received"):  # 100 Hz
        getattr(slow_wrench, key)["ft_sensor_wrench"] = getattr(slow_wrench, key)["ft_sensor_wrench"][::10]
    assert failed(judge(slow_wrench)) == ["rate ft_sensor_wrench"]
    h = heard()
    h.stamps["ft_sensor_wrench"] = []
    assert "rate ft_sensor_wrench" in failed(judge(h))


def test_frame_ids():
    items = judge(heard(frames=("base_link", "ft_sensor")))
    assert failed(items) == ["frame_id"] and "set wrench_frame:=tool" in items[3].detail
    tool = SensorModel(frame="tool")
    assert failed(judge(heard(frames=("base_link", "ft_sensor"), q=DOWN), sensor=tool)) == []
    assert failed(judge(heard(frames=("", "")))) == ["frame_id"]
    for changing in ("current_pose", "ft_sensor_wrench"):  # a stream that changes its frame
        h = heard()
        h.frames[changing] = {"world", "base_link"}
        items = judge(h)
        assert failed(items) == ["frame_id"] and "changes its frame" in items[3].detail
    assert judge(heard())[3].detail == "pose ['world'], wrench ['world']"


@pytest.mark.parametrize(("age", "said"), [(-0.05, "in the future"), (2.0, "far in the past")])
def test_stamps_off_the_clock_fail(age, said):
    items = judge(heard(age=age))
    assert failed(items) == ["stamps"] and said in items[4].detail


def test_a_bias_fails_with_or_without_a_model(teleop_model):
    items = judge(heard(force=(8.0, -5.0, 12.0)), model=teleop_model)
    assert failed(items) == ["bias"] and "the wrench reads 15.3 N" in items[-1].detail
    assert failed(judge(heard(force=(0.0, 0.0, 4.0)))) == ["bias"]  # over 3 N without a model
    assert failed(judge(heard(force=(0.0, 0.0, 2.0)))) == []
    items = judge(heard(force=(8.0, -5.0, 12.0)), tare=True)  # the node will tare it away
    assert failed(items) == [] and "removes [8.0, -5.0, 12.0] N" in items[-1].detail


def test_gravity_needs_the_right_mass_and_frame():
    sensor = SensorModel(frame="tool", rotation=Rotation.from_euler("z", 30, degrees=True).as_quat(),
                         tool_mass_kg=1.2)  # fmt: skip
    f_s, _ = sensor.reading(np.zeros(3), np.array(DOWN))
    items = judge(heard(force=f_s, q=DOWN, frames=("world", "ft_sensor")), sensor=sensor)
    assert failed(items) == [], render(items)
    assert "the tool's weight -11.8 N" in items[-1].detail
    wrong = SensorModel(frame="tool", rotation=sensor.rotation, tool_mass_kg=0.6)
    items = judge(heard(force=f_s, q=DOWN, frames=("world", "ft_sensor")), sensor=wrong)
    assert "gravity" in failed(items) and "check tool_mass_kg" in items[-1].detail
    # the world frame assumed for a sensor that hangs upside down: the weight points up
    world = SensorModel(tool_mass_kg=1.2)
    assert "gravity" in failed(judge(heard(force=f_s), sensor=world))


def test_the_sign_check_wants_fz_to_rise(teleop_model):
    h = heard()
    h.sign_force = [(0.0, 0.0, 9.0)] * 100
    h.sign_orientation = [(0.0, 0.0, 0.0, 1.0)] * 100
    items = judge(h, sign_check=True)
    assert failed(items) == [] and "Fz rose by +9.0 N" in items[-1].detail
    h.sign_force = [(0.0, 0.0, -9.0)] * 100  # a sensor whose z points the other way
    items = judge(h, sign_check=True)
    assert failed(items) == ["sign"] and "sign or frame is wrong" in items[-1].detail
    h.sign_force = []
    assert failed(judge(h, sign_check=True)) == ["sign"]


def test_the_bias_needs_wrenches_with_poses_and_a_tare_judges_what_it_removes():
    h = heard()
    h.force, h.orientation = [], []
    items = judge(h)
    assert items[-1].name == "bias" and not items[-1].ok and "no wrench" in items[-1].detail
    h = heard()
    h.orientation = h.orientation[:-1]  # a wrench without its pose
    assert failed(judge(h)) == ["bias"]
    # a tool-frame sensor upside down with a bias: the tare's bias is the sensor's own, and
    # gravity is not judged (one orientation: weight and bias are one constant)
    sensor = SensorModel(frame="tool", tool_mass_kg=1.2)
    true_bias = np.array([3.0, -2.0, 5.0, 0.0, 0.0, 0.0])
    f_s, _ = sensor.with_bias(true_bias).reading(np.zeros(3), np.array(DOWN))
    items = judge(heard(force=f_s, q=DOWN, frames=("world", "ft_sensor")), sensor=sensor, tare=True)
    by = {it.name: it for it in items}
    assert by["bias"].ok and "removes [3.0, -2.0, 5.0] N" in by["bias"].detail
    assert by["gravity"].ok and by["gravity"].detail.startswith("not judged")
