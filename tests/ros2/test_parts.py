"""The node's parts without DDS: stream health, velocity, twist commands, the start gate."""

import numpy as np
import pytest

from tadmp.data.wrench import SensorModel
from tadmp.ros2.parts import GAP_FACTOR, StartGate, StreamMonitor, TwistCommander, VelocityEstimator
from tadmp.ros2.window import StreamWindow

# ---------------------------------------------------------------- StreamMonitor


def _stream(monitor, stamps, counting=True):
    """Feed wrench stamps; the first message of an execution is not a gap (the node counts
    once the execution has ticked)."""
    return [monitor.wrench_tick(t, counting and i > 0) for i, t in enumerate(stamps)]


def test_stale_and_out_of_order_messages_are_counted_and_refused():
    m = StreamMonitor(1000.0, 0.02)
    assert m.fresh("wrench", 5.009) and not m.fresh("wrench", 5.003) and not m.fresh("wrench", 5.009)
    assert m.fresh("pose", 4.0) and not m.fresh("pose", 3.0)
    assert m.ignored == {"pose": 1, "twist": 0, "wrench": 2}
    assert m.last_stamp["wrench"] == 5.009


def test_a_stream_twice_as_fast_as_the_rate_ticks_on_every_second_message():
    m = StreamMonitor(500.0, 0.02)
    _stream(m, 1.0 + 1e-3 * np.arange(128))  # the monitor learns the stream's rate
    ticks = _stream(m, 2.0 + 1e-3 * np.arange(100))
    assert sum(ticks) == 50 and m.period_s == pytest.approx(1e-3)


def test_a_jittery_stream_at_the_rate_ticks_on_every_message_with_no_gap():
    m = StreamMonitor(1000.0, 0.02)
    rng = np.random.default_rng(1)
    t = 1.0 + np.cumsum(rng.uniform(0.0002, 0.0018, 500))  # late wake-ups and catching-up bursts
    assert all(_stream(m, t)) and m.gaps == 0


def test_gaps_are_intervals_over_three_median_periods_counted_while_an_execution_ticks():
    m = StreamMonitor(1000.0, 0.02)
    t = list(1.0 + 1e-3 * np.arange(100))
    t += list(t[-1] + 0.021 + 1e-3 * np.arange(100))  # a 21 ms interval: a gap
    t += list(t[-1] + 0.002 + 1e-3 * np.arange(100))  # 2 ms: jitter, not a gap
    t += list(t[-1] + 0.011 + 1e-3 * np.arange(100))  # 11 ms: a second gap, not the longest
    _stream(m, t)
    assert m.gaps == 2 and m.longest_gap_s == pytest.approx(0.021)
    m.wrench_tick(t[-1] + 0.5, True)  # a message after a silence, once ticking, is a gap
    assert m.gaps == 3 and m.longest_gap_s == pytest.approx(0.5)
    # at the bound: GAP_FACTOR periods is no gap, a little more is
    m2 = StreamMonitor(1000.0, 0.02)
    _stream(m2, [1.0, 1.0 + GAP_FACTOR * 1e-3, 1.0 + 2 * GAP_FACTOR * 1e-3 + 1e-4])
    assert m2.gaps == 1
    m.restart()  # a new execution counts its own
    assert (m.gaps, m.longest_gap_s) == (0, 0.0)
    _stream(m, [t[-1] + 0.5], counting=False)  # before an execution ticks: not counted
    assert m.gaps == 0


def test_the_watchdog_names_the_late_streams_and_waits_a_round_after_its_own_stall():
    m = StreamMonitor(1000.0, 0.02, now=0.0)
    m.arrived("pose", 0.01)
    m.arrived("wrench", 0.01)
    assert m.watchdog(0.015) is None  # fresh
    assert m.watchdog(0.06) is None  # the watchdog itself ran 45 ms late: it waits a round
    gap, what = m.watchdog(0.065)
    assert gap == pytest.approx(0.055) and what == "wrench and pose messages"
    m.arrived("pose", 0.066)
    assert m.watchdog(0.07)[1] == "wrench messages"
    m.watchdog_ran(0.2)  # a round without judging still counts as a round
    assert m.watchdog(0.21) is not None


# ---------------------------------------------------------------- VelocityEstimator


def test_the_velocity_is_estimated_from_the_poses_without_a_twist_stream():
    est = VelocityEstimator(0.02)
    t_prev, p_prev = -np.inf, None
    for i in range(200):
        t = 1.0 + 0.001 * i
        p = np.array([0.01 * t, 0.0, 0.3])
        est.on_pose(t_prev, p_prev, t, p, wall=t)
        t_prev, p_prev = t, p
    np.testing.assert_allclose(est.velocity, [0.01, 0.0, 0.0], atol=1e-6)
    assert est.angular is None


def test_a_twist_stream_gives_the_velocity_until_it_falls_silent():
    est = VelocityEstimator(0.02)
    est.on_twist(np.array([0.0, 0.02, 0.0]), np.array([0.0, 0.0, 0.1]), wall=1.0)
    est.on_pose(0.999, np.zeros(3), 1.0, np.array([1.0, 0.0, 0.0]), wall=1.01)  # twist fresh
    np.testing.assert_array_equal(est.velocity, [0.0, 0.02, 0.0])
    est.on_pose(1.0, np.zeros(3), 1.001, np.array([1e-5, 0.0, 0.0]), wall=1.03)  # twist silent
    assert est.velocity[0] > 0.0 and est.angular[2] == 0.1


# ---------------------------------------------------------------- TwistCommander


def test_the_twist_is_bounded_by_max_speed_towards_the_command():
    # a command 10 mm from the setpoint asks for 1 m/s of correction: the twist is max_speed
    tw = TwistCommander(max_speed=0.05, twist_timeout_s=0.05)
    p0 = np.array([-0.4, 0.0, 0.3])
    tw.twist(p0, np.zeros(3), 1.0)
    step = np.array([0.006, 0.0, -0.008])
    v = tw.twist(p0 + step, np.zeros(3), 1.001)
    assert np.linalg.norm(v) == pytest.approx(0.05)
    np.testing.assert_allclose(v / np.linalg.norm(v), step / np.linalg.norm(step), atol=1e-12)
    assert np.linalg.norm(tw.twist(p0 + step, np.zeros(3), 1.002)) <= 0.05 + 1e-12
    assert tw.sent_at == 1.002


def test_the_twist_tracks_the_commanded_position_under_jitter():
    tw = TwistCommander(max_speed=0.1, twist_timeout_s=0.05)
    rng = np.random.default_rng(0)
    t, t_prev, x_robot, v_prev = 0.0, 0.0, None, np.zeros(3)
    for _ in range(3000):  # 3 s of a 20 mm/s ramp, ticks 0.5..1.5 ms apart
        t += rng.uniform(0.0005, 0.0015)
        p = np.array([0.02 * t, 0.0, 0.3])
        # the executor's velocity is its step over at least the nominal 1 ms period: under
        # jitter it falls short of the path, and only the correction closes the gap
        v_exec = (p - np.array([0.02 * t_prev, 0.0, 0.3])) / max(t - t_prev, 1e-3)
        v = tw.twist(p, v_exec, t)
        assert np.linalg.norm(v) <= 0.1 + 1e-12
        x_robot = p.copy() if x_robot is None else x_robot + v_prev * (t - t_prev)
        v_prev, t_prev = v, t
    assert abs(x_robot[0] - 0.02 * t) < 2e-4  # without the correction it drifts 7.7 mm


def test_the_dead_reckoning_stops_where_the_controllers_command_timeout_stops_it():
    timeout = 0.05
    tw = TwistCommander(max_speed=0.1, twist_timeout_s=timeout)
    t, t_prev, x_robot, v_prev = 0.0, 0.0, None, np.zeros(3)
    for i in range(2000):  # a 20 mm/s ramp at 1 kHz, the node silent for 200 ms at 1 s
        t += 0.2 if i == 1000 else 1e-3
        p = np.array([0.02 * t, 0.0, 0.3])
        v = tw.twist(p, np.array([0.02, 0.0, 0.0]), t)
        x_robot = p.copy() if x_robot is None else x_robot + v_prev * min(t - t_prev, timeout)
        v_prev, t_prev = v, t
    assert abs(x_robot[0] - 0.02 * t) < 1e-4  # caught up (without the timeout: 3 mm behind)


def test_a_hold_stops_the_setpoint_and_a_reset_starts_again_at_the_command():
    tw = TwistCommander(max_speed=0.1, twist_timeout_s=0.05)
    tw.twist(np.zeros(3), np.array([0.01, 0.0, 0.0]), 1.0)
    tw.twist(np.array([1e-5, 0.0, 0.0]), np.array([0.01, 0.0, 0.0]), 1.001)
    tw.hold(1.002)
    x = tw.setpoint.copy()
    tw.dead_reckon(1.1)  # nothing is sent after the hold: the setpoint stays
    np.testing.assert_array_equal(tw.setpoint, x)
    tw.reset()
    tw.twist(np.array([0.5, 0.0, 0.0]), np.zeros(3), 2.0)
    np.testing.assert_array_equal(tw.setpoint, [0.5, 0.0, 0.0])


# ---------------------------------------------------------------- StartGate


START = np.array([-0.4, 0.0, 0.3])


def _window(force, motion=0.0, seconds=0.3, start=START):
    w = StreamWindow(1000)
    for i in range(int(seconds * 1000)):
        t = 1.0 + 1e-3 * i
        w.add(t, tuple(force), (0.0, 0.0, 0.0), start + np.array([motion * i / 300, 0.0, 0.0]),
              (0.0, 0.0, 0.0, 1.0))  # fmt: skip
    return w.last(0.2)


def test_the_gate_waits_for_enough_data_and_refuses_a_moving_robot(model):
    gate = StartGate(model, tare_s=0.2, still_m=5e-4, tare_on_start=True)
    assert not gate.long_enough(_window([0.0, 0.0, 0.0], seconds=0.1))
    sensor = SensorModel()
    same, why = gate.tare(sensor, _window([0.0, 0.0, 0.0], seconds=0.1))
    assert same is sensor and why.startswith("the tare needs 0.2 s")
    same, why = gate.tare(sensor, _window([0.0, 0.0, 0.0], motion=0.003))
    assert same is sensor and "the robot moved" in why and "limit 0.5 mm" in why


def test_a_biased_wrench_refuses_the_start_and_the_tare_on_start_takes_the_bias_off(model):
    biased = _window([0.0, 0.0, 15.0])
    untared = StartGate(model, tare_s=0.2, still_m=5e-4, tare_on_start=False)
    sensor, why = untared.check(SensorModel(), biased, has_angular=False)
    assert "the wrench reads 15.0 N with the robot in free space" in why
    assert np.all(sensor.bias == 0.0)
    tared = StartGate(model, tare_s=0.2, still_m=5e-4, tare_on_start=True)
    sensor, why = tared.check(SensorModel(), biased, has_angular=False)
    assert why is None
    np.testing.assert_allclose(sensor.bias[:3], [0.0, 0.0, 15.0], atol=1e-9)
