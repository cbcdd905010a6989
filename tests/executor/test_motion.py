"""Motion: the done test's rule, the bounded setpoint, the retraction, the moving frame."""

import numpy as np
import pytest

from tadmp.executor.motion import Motion


def _motion(model, goal=None, **kw):
    args = dict(tau=1.0, goal_ramp_s=0.0, dt_nominal=1e-3, max_speed=0.1, goal_tolerance_m=1e-3,
                lateral_tolerance_m=3e-3, done_speed=5e-3, settle_s=5.0, retract_speed=0.01,
                workspace=None)  # fmt: skip
    args.update(kw)
    return Motion(model, model.goal.copy() if goal is None else goal, **args)


def test_the_done_test_needs_depth_lateral_position_and_rest_each_within_its_bound(model):
    m = _motion(model)
    m.begin(model.dmp.start_)
    g = m.feature_goal.copy()
    still = np.zeros(3)
    assert m.end_test(g + np.array([0.0, 0.0, 0.9e-3]), still)[0] == "done"
    assert m.end_test(g + np.array([2.9e-3, 0.0, 0.0]), still)[0] == "done"
    assert m.end_test(g, np.array([0.0, 0.0, 4.9e-3]))[0] == "done"
    # each bound, just past it: not done (and the phase has not run out: no verdict)
    assert m.end_test(g + np.array([0.0, 0.0, 1.1e-3]), still) is None
    assert m.end_test(g + np.array([2.2e-3, 2.2e-3, 0.0]), still) is None  # 3.1 mm off the axis
    assert m.end_test(g, np.array([0.0, 0.0, 5.1e-3])) is None
    _, miss = m.end_test(g + np.array([0.0, 0.0, 0.5e-3]), still)
    assert miss == pytest.approx(0.5e-3)


def test_a_tool_past_the_goal_the_way_the_demonstration_went_is_in(model):
    # the demonstration goes down to its goal: 1.5 mm below it is in (an arm that settles
    # below its setpoint), 1.5 mm above it is short
    assert model.dmp.goal_[2] < model.dmp.start_[2]
    m = _motion(model)
    m.begin(model.dmp.start_)
    g = m.feature_goal.copy()
    still = np.zeros(3)
    assert m.end_test(g + np.array([0.0, 0.0, -1.5e-3]), still)[0] == "done"
    assert m.end_test(g + np.array([0.0, 0.0, -10e-3]), still)[0] == "done"
    assert m.end_test(g + np.array([0.0, 0.0, 1.5e-3]), still) is None
    # past the goal, still not done off the axis or moving
    assert m.end_test(g + np.array([3.1e-3, 0.0, -1.5e-3]), still) is None
    assert m.end_test(g + np.array([0.0, 0.0, -1.5e-3]), np.array([0.0, 0.0, 5.1e-3])) is None


def test_a_demonstration_without_travel_in_z_is_judged_both_ways_in_depth(model):
    import copy

    flat = copy.copy(model)
    flat.dmp = copy.copy(model.dmp)
    flat.dmp.start_ = model.dmp.start_.copy()
    flat.dmp.start_[2] = model.dmp.goal_[2]
    m = _motion(flat)
    m.begin(flat.dmp.start_)
    g = m.feature_goal.copy()
    still = np.zeros(3)
    assert m.end_test(g + np.array([0.0, 0.0, -0.9e-3]), still)[0] == "done"
    assert m.end_test(g + np.array([0.0, 0.0, -1.1e-3]), still) is None
    assert m.end_test(g + np.array([0.0, 0.0, 1.1e-3]), still) is None


def test_goal_not_reached_comes_settle_s_after_the_phase(model):
    m = _motion(model, settle_s=2.0)
    m.begin(model.dmp.start_)
    far = m.feature_goal + np.array([0.0, 0.0, 0.01])
    T = model.dmp.duration_
    m.dmp.set_online_state(time=T + 1.99, x=m.dmp.position, v=m.dmp.velocity)
    assert m.end_test(far, np.zeros(3)) is None
    m.dmp.set_online_state(time=T + 2.01, x=m.dmp.position, v=m.dmp.velocity)
    reason, miss = m.end_test(far, np.zeros(3))
    assert reason == "goal_not_reached" and miss == pytest.approx(0.01)


def test_the_setpoint_step_is_bounded_finite_and_inside_the_workspace(model):
    m = _motion(model, max_speed=0.1)
    m.begin(np.zeros(3))
    m.advance(np.array([1.0, 0.0, 0.0]), 1e-3, retracting=False)
    np.testing.assert_allclose(m.cmd, [1e-4, 0.0, 0.0])  # max_speed * dt_nominal
    np.testing.assert_allclose(m.vel, [0.1, 0.0, 0.0])
    before = m.cmd.copy()
    m.advance(np.array([np.nan, 0.0, 0.0]), 1e-3, retracting=False)
    np.testing.assert_array_equal(m.cmd, before)  # a non-finite target holds
    # a tick shorter than the nominal period: the velocity is over the nominal period
    m.advance(before + np.array([1e-5, 0.0, 0.0]), 1e-4, retracting=False)
    np.testing.assert_allclose(m.vel, [1e-2, 0.0, 0.0])
    box = np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 0.0]])
    w = _motion(model, workspace=box)
    w.begin(np.zeros(3))
    w.advance(np.array([0.0, 0.0, 1.0]), 1e-3, retracting=False)
    assert w.cmd[2] == 0.0  # clipped to the upper bound


def test_an_abort_that_retracts_backs_off_along_z_at_the_retract_speed(model):
    m = _motion(model, retract_speed=0.01)
    m.begin(np.zeros(3))
    m.retract(0.02)
    np.testing.assert_allclose(m.retract_target, [0.0, 0.0, 0.02])
    m.advance(np.array([1.0, 0.0, 0.0]), 1e-3, retracting=True)  # the target is ignored
    np.testing.assert_allclose(m.cmd, [0.0, 0.0, 1e-5])
    m.advance(np.array([1.0, 0.0, 0.0]), 1e-3, retracting=False)  # not aborted: the target
    assert m.cmd[0] > 0.0


def test_a_start_that_is_a_pure_translation_of_the_demonstration_needs_no_ramp(model):
    shift = np.array([0.01, -0.02, 0.0])
    moved = Motion(model, model.goal + shift, tau=1.0, goal_ramp_s=5.0, dt_nominal=1e-3,
                   max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3, done_speed=5e-3,
                   settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    moved.begin(model.dmp.start_ + shift)
    assert moved.moving_frame and not moved.ramp
    np.testing.assert_allclose(moved.feature_goal, model.goal + shift, atol=1e-12)
    ramped = Motion(model, model.goal + shift, tau=1.0, goal_ramp_s=5.0, dt_nominal=1e-3,
                    max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3,
                    done_speed=5e-3, settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    ramped.begin(model.dmp.start_)  # the start where demonstrated, the goal shifted: a ramp
    assert ramped.ramp
    ramped.target(1e-3)
    assert np.all(np.abs(ramped.frame) < np.abs(shift) + 1e-12)


def test_positions_go_into_the_dmp_frame_by_the_frame_offset(model):
    shift = np.array([0.01, -0.02, 0.0])
    m = _motion(model, goal=model.goal + shift, goal_ramp_s=5.0)
    m.begin(model.dmp.start_ + shift)  # the DMP frame starts at the start's offset
    np.testing.assert_allclose(m.frame, shift, atol=1e-12)
    np.testing.assert_allclose(m.dmp.position, m.cmd - shift, atol=1e-12)  # in its own frame
    p = np.array([-0.3, 0.1, 0.25])
    np.testing.assert_allclose(m.in_dmp_frame(p), p - shift, atol=1e-12)
    m.resume_after_stall()  # the DMP restarts at the held setpoint, in its own frame
    np.testing.assert_allclose(m.dmp.position, m.cmd - shift, atol=1e-12)
    np.testing.assert_array_equal(m.dmp.velocity, 0.0)


@pytest.mark.parametrize(("tau", "start_offset"), [(1.0, (0.0, 0.0, 0.0)), (2.0, (0.0, 0.0, 0.0)),
                                                  (1.0, (-0.004, 0.006, 0.002))])  # fmt: skip
def test_the_frame_moves_to_the_goal_shift_by_a_minimum_jerk_in_tau_times_the_ramp(model, tau,
                                                                                  start_offset):  # fmt: skip
    shift = np.array([0.01, -0.02, 0.005])
    m = Motion(model, model.goal + shift, tau=tau, goal_ramp_s=2.0, dt_nominal=1e-3,
               max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3, done_speed=5e-3,
               settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    # the frame starts at the start's offset from the demonstrated start, and moves to the shift
    m.begin(model.dmp.start_ + np.array(start_offset))
    frame0 = np.array(start_offset)
    np.testing.assert_allclose(m.frame, frame0, atol=1e-12)
    span = shift - frame0
    assert m.ramp
    frames, rates, times, goals = [], [], [], []
    while m.ramp and len(times) < 10000:
        m.target(1e-3)
        frames.append(m.frame.copy())
        rates.append(m.frame_rate.copy())
        times.append(m.dmp.time)
        goals.append(m.feature_goal.copy())
    T = tau * 2.0
    assert abs(times[-1] - T) <= 2e-3  # the ramp lasts tau times goal_ramp_s of the DMP's time
    np.testing.assert_allclose(frames[-1], shift, rtol=0, atol=1e-15)  # exactly there, not past
    assert m.ramp is False
    frames, rates, times = np.array(frames), np.array(rates), np.array(times)
    np.testing.assert_array_equal(rates[-1], 0.0)  # the ramp's last tick: no more motion
    # the reported rate is the frame's derivative, by finite differences
    fd = np.gradient(frames, times, axis=0)
    np.testing.assert_allclose(rates[2:-2], fd[2:-2], atol=1e-6)
    # a minimum jerk: s(u) = 10u^3 - 15u^4 + 6u^5, its peak rate 1.875 |span| / T at u = 1/2
    for u, s in ((0.25, 0.103515625), (0.5, 0.5), (0.75, 0.896484375)):
        i = int(np.argmin(np.abs(times - u * T)))
        np.testing.assert_allclose(frames[i], frame0 + s * span, atol=2e-3 / T * np.abs(span).max() + 1e-9)
    np.testing.assert_allclose(np.abs(rates).max(axis=0), 1.875 * np.abs(span) / T, rtol=1e-4)
    # the features' goal moves with the frame
    offset = np.array(goals) - frames
    np.testing.assert_allclose(offset, np.tile(offset[0], (len(offset), 1)), atol=1e-12)
    m.target(1e-3)  # past the ramp the frame stays and moves no more
    np.testing.assert_allclose(m.frame, shift, atol=1e-12)
    np.testing.assert_array_equal(m.frame_rate, 0.0)


def test_a_resume_restarts_the_dmp_where_the_plan_says_and_holds_its_lateral_setpoint(model):
    from tadmp.core.recovery.resume import ResumePlan

    m = _motion(model)
    m.begin(model.dmp.start_)
    goal0 = m.dmp.goal.copy()
    p = model.goal + np.array([0.001, -0.002, 0.02])
    shift = np.array([0.001, -0.002, 0.0])
    plan = ResumePlan(stage=2, time=float(model.stage_starts[2]), goal_shift=shift,
                      hold_xy=p[:2].copy(), grace_s=1.0)  # fmt: skip
    m.resume(p, plan)
    np.testing.assert_allclose(m.dmp.position, p, atol=1e-12)
    np.testing.assert_allclose(m.dmp.goal, goal0 + shift, atol=1e-12)
    assert m.dmp.time == pytest.approx(m.tau * float(model.stage_starts[2]))
    np.testing.assert_allclose(m.feature_goal - m.dmp.goal, model.goal - goal0, atol=1e-12)
    np.testing.assert_array_equal(m.hold_xy, p[:2])
    assert m.target(1e-3)[:2].tolist() == p[:2].tolist()  # the lateral setpoint held
    # a plan without a hold keeps the one there is; without a time, the phase goes on from here
    t = m.dmp.time
    m.resume(p, ResumePlan(stage=2, time=None, goal_shift=np.zeros(3), hold_xy=None, grace_s=1.0))
    np.testing.assert_array_equal(m.hold_xy, p[:2])
    assert m.dmp.time == pytest.approx(t)


def test_a_replay_takes_the_demonstrated_velocity_and_any_other_resume_rest(model):
    import dataclasses

    from tadmp.core.recovery.resume import ResumePlan

    tau = 1.5
    m = _motion(model, tau=tau)
    m.begin(model.dmp.start_)
    t = float(model.stage_starts[1]) + 1.0
    plan = ResumePlan(stage=1, time=t, goal_shift=np.zeros(3), hold_xy=None, grace_s=0.0,
                      replays=True)  # fmt: skip
    m.resume(model.dmp.start_, plan)
    want = model.dmp.demonstrated_velocity(t) / tau
    assert np.linalg.norm(want) > 0.0
    np.testing.assert_allclose(m.dmp.velocity, want, atol=1e-15)
    # at a time without a replay (a part seated at the end): from rest
    m.resume(model.dmp.start_, dataclasses.replace(plan, replays=False))
    np.testing.assert_array_equal(m.dmp.velocity, np.zeros(3))
    m.resume(model.dmp.start_, ResumePlan(stage=1, time=None, goal_shift=np.zeros(3),
                                          hold_xy=None, grace_s=0.0))  # fmt: skip
    np.testing.assert_array_equal(m.dmp.velocity, np.zeros(3))


def test_each_bound_of_the_done_test_is_strict_and_the_lateral_one_counts_both_axes(model):
    m = _motion(model, settle_s=2.0)
    m.begin(model.dmp.start_)
    g = m.feature_goal.copy()
    still = np.zeros(3)
    # a miss exactly at a bound is not within it
    p = g + np.array([0.0, 0.0, 1e-3])
    m.goal_tolerance_m = abs(float((p - g)[2]))
    assert m.end_test(p, still) is None
    p = g + np.array([2e-3, 0.0, 0.0])
    m.lateral_tolerance_m = abs(float((p - g)[0]))
    assert m.end_test(p, still) is None
    assert m.end_test(g, np.array([0.0, 0.0, m.done_speed])) is None
    # the lateral bound is on x and y together, x alone included
    m.lateral_tolerance_m = 3e-3
    assert m.end_test(g + np.array([3.1e-3, 0.0, 0.0]), still) is None
    assert m.end_test(g + np.array([0.0, 3.1e-3, 0.0]), still) is None
    # goal_not_reached only past settle_s after the phase's end, not at it
    T = m.tau * model.dmp.duration_ + m.settle_s
    m.dmp.set_online_state(time=T, x=m.dmp.position, v=m.dmp.velocity)
    assert m.end_test(g + np.array([0.0, 0.0, 0.01]), still) is None


def test_without_a_ramp_the_dmp_heads_for_the_shifted_goal_at_once_and_with_one_keeps_its_own(model):
    shift = np.array([0.004, -0.003, 0.002])
    at_once = Motion(model, model.goal + shift, tau=1.0, goal_ramp_s=0.0, dt_nominal=1e-3,
                     max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3,
                     done_speed=5e-3, settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    at_once.begin(model.dmp.start_)
    assert not at_once.moving_frame and not at_once.ramp
    np.testing.assert_allclose(at_once.dmp.goal, model.dmp.goal_ + shift, atol=1e-15)
    np.testing.assert_allclose(at_once.dmp.position, model.dmp.start_, atol=1e-15)
    np.testing.assert_array_equal(at_once.frame, 0.0)
    # the features' goal is the measured one: the DMP's (an equilibrium's) less its offset
    np.testing.assert_allclose(at_once.feature_goal, model.goal + shift, atol=1e-15)
    # a ramp of any positive length: a moving frame, the DMP keeps the demonstrated goal
    ramped = Motion(model, model.goal + shift, tau=1.0, goal_ramp_s=0.5, dt_nominal=1e-3,
                    max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3,
                    done_speed=5e-3, settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    ramped.begin(model.dmp.start_)
    assert ramped.moving_frame and ramped.ramp
    np.testing.assert_allclose(ramped.dmp.goal, model.dmp.goal_, atol=1e-15)
    np.testing.assert_allclose(ramped.feature_goal, model.goal, atol=1e-15)  # not moved yet
    # a start off the demonstrated one by more than a micrometre from the shift: still a ramp
    near = Motion(model, model.goal + shift, tau=1.0, goal_ramp_s=0.5, dt_nominal=1e-3,
                  max_speed=0.1, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3,
                  done_speed=5e-3, settle_s=5.0, retract_speed=0.01, workspace=None)  # fmt: skip
    near.begin(model.dmp.start_ + shift + np.array([0.0, 2e-6, 0.0]))
    assert near.ramp
    near.begin(model.dmp.start_ + shift + np.array([0.0, 0.5e-6, 0.0]))
    assert not near.ramp


def test_the_start_is_the_setpoint_at_rest_as_floats(model):
    m = _motion(model)
    m.begin([0, 0, 1])  # integers from a caller: the setpoint is in floats
    assert m.cmd.dtype == np.float64
    np.testing.assert_array_equal(m.cmd, [0.0, 0.0, 1.0])
    np.testing.assert_array_equal(m.vel, 0.0)
    np.testing.assert_array_equal(m.dmp.velocity, 0.0)
    assert m.hold_xy is None and m.retract_target is None
    assert m.dmp.time == 0.0 and m.phase_s == 0.0
    assert m.following
    m.pause()
    assert not m.following


def test_the_step_points_at_the_target_and_reaches_one_within_it(model):
    m = _motion(model, max_speed=0.1)  # 0.1 mm a tick
    m.begin(np.zeros(3))
    m.advance(np.array([1.0, -1.0, 0.0]), 1e-3, retracting=False)
    np.testing.assert_allclose(m.cmd, [1e-4 / np.sqrt(2), -1e-4 / np.sqrt(2), 0.0], rtol=1e-12)
    close = m.cmd + np.array([0.0, 0.0, 0.9e-4])
    m.advance(close, 1e-3, retracting=False)
    np.testing.assert_array_equal(m.cmd, close)  # within a step: there exactly
    exact = m.cmd + np.array([1e-4, 0.0, 0.0])
    m.advance(exact, 1e-3, retracting=False)
    np.testing.assert_allclose(m.cmd, exact, rtol=0, atol=1e-18)  # a step of the bound: there
    before = m.cmd.copy()
    m.advance(np.array([np.inf, 0.0, 0.0]), 1e-3, retracting=False)
    np.testing.assert_array_equal(m.cmd, before)
    np.testing.assert_array_equal(m.vel, 0.0)
    # the lower bound of the workspace clips too, axis by axis
    box = np.array([[-1e-5, -1.0, -1.0], [1.0, 1.0, 1.0]])
    w = _motion(model, workspace=box)
    w.begin(np.zeros(3))
    w.advance(np.array([-1.0, 0.0, -1.0]), 1e-3, retracting=False)
    np.testing.assert_allclose(w.cmd, [-1e-5, 0.0, -1e-4 / np.sqrt(2)], rtol=1e-9)


def test_the_fused_slots_are_the_motion_s_own_values_under_the_layout_s_names(model):
    from tadmp.core import tick
    from tadmp.core.recovery.resume import ResumePlan

    S, C = tick.LAYOUT.vectors["S"], tick.LAYOUT.vectors["C"]
    shift = np.array([0.01, -0.02, 0.005])
    box = np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0]])
    m = Motion(model, model.goal + shift, tau=1.5, goal_ramp_s=2.0, dt_nominal=1e-3,
               max_speed=0.2, goal_tolerance_m=1e-3, lateral_tolerance_m=3e-3, done_speed=5e-3,
               settle_s=5.0, retract_speed=0.01, workspace=box)  # fmt: skip
    offset = np.array([-0.004, 0.006, 0.002])
    m.begin(model.dmp.start_ + offset)
    for _ in range(30):
        m.advance(m.target(1e-3), 1e-3, retracting=False)
    c = m.compiled_constants()
    assert set(c) <= set(C.names())
    assert c["max_step"] == pytest.approx(2e-4) and c["dt_nominal"] == 1e-3
    assert c["has_workspace"] == 1.0
    np.testing.assert_array_equal(c["ws"], box)
    bare = _motion(model).compiled_constants()
    assert bare["has_workspace"] == 0.0
    np.testing.assert_array_equal(bare["ws"], np.zeros((2, 3)))
    s = m.packed_state()
    assert set(s) <= set(S.names("state")) | set(S.names("input"))
    assert s["time"] == pytest.approx(0.03) and s["ramp"] == 1.0 and s["hold_flag"] == 0.0
    np.testing.assert_array_equal(s["x"], m.dmp.position)
    np.testing.assert_array_equal(s["v"], m.dmp.velocity)
    np.testing.assert_array_equal(s["goal_f"], m.feature_goal)
    np.testing.assert_array_equal(s["frame"], m.frame)
    np.testing.assert_array_equal(s["rate"], m.frame_rate)
    np.testing.assert_array_equal(s["cmd"], m.cmd)
    assert s["t_dmp"] == pytest.approx(1.5 * model.dmp.duration_)
    assert s["t_ramp"] == pytest.approx(3.0)
    np.testing.assert_allclose(s["frame0"], offset, atol=1e-15)
    np.testing.assert_allclose(s["span"], shift - offset, atol=1e-15)
    np.testing.assert_allclose(s["eq"], model.dmp.goal_ - model.goal, atol=1e-15)
    np.testing.assert_array_equal(s["goal"], m.dmp.goal)
    np.testing.assert_array_equal(s["hold"], np.zeros(2))
    assert np.abs(s["amp"]).max() > 0.0
    m.resume(m.in_dmp_frame(m.cmd), ResumePlan(stage=1, time=None, goal_shift=np.zeros(3),
                                               hold_xy=np.array([0.1, 0.2]), grace_s=1.0))  # fmt: skip
    s = m.packed_state()
    assert s["hold_flag"] == 1.0
    np.testing.assert_array_equal(s["hold"], [0.1, 0.2])


@pytest.mark.parametrize("ramp", [True, False])
def test_the_state_the_fused_tick_reached_is_the_motion_s_after_unpacking(model, ramp):
    m = _motion(model, goal=model.goal + np.array([0.01, 0.0, 0.0]), goal_ramp_s=2.0)
    m.begin(model.dmp.start_)
    for _ in range(20):
        m.advance(m.target(1e-3), 1e-3, retracting=False)
    state = {**m.packed_state(), "vel": m.vel.copy(), "ramp": 1.0 if ramp else 0.0}
    other = _motion(model, goal_ramp_s=2.0)
    other.begin(model.dmp.start_ + np.array([0.0, 0.0, 0.01]))
    other.unpack_state(state)
    assert other.ramp is ramp
    assert other.dmp.time == m.dmp.time
    np.testing.assert_array_equal(other.dmp.position, m.dmp.position)
    np.testing.assert_array_equal(other.dmp.velocity, m.dmp.velocity)
    np.testing.assert_array_equal(other.feature_goal, m.feature_goal)
    np.testing.assert_array_equal(other.frame, m.frame)
    np.testing.assert_array_equal(other.frame_rate, m.frame_rate)
    np.testing.assert_array_equal(other.cmd, m.cmd)
    np.testing.assert_array_equal(other.vel, m.vel)


def test_the_setpoint_is_the_dmp_s_in_the_world_frame(model):
    shift = np.array([0.01, -0.02, 0.005])
    m = _motion(model, goal=model.goal + 2 * shift, goal_ramp_s=2.0)
    m.begin(model.dmp.start_ + shift)  # the frame starts at the start's shift
    x = m.target(1e-3)
    assert np.abs(m.frame).min() > 0.0
    np.testing.assert_allclose(x, m.dmp.position + m.frame, atol=1e-15)


def test_a_start_away_from_the_demonstrated_one_is_the_dmp_s_start_without_a_frame(model):
    start = model.dmp.start_ + np.array([0.02, -0.01, 0.005])
    m = _motion(model, goal=model.goal + np.array([0.003, 0.0, 0.0]))  # no ramp: no frame
    m.begin(start)
    np.testing.assert_allclose(m.dmp.position, start, atol=1e-15)
    s = m.packed_state()
    np.testing.assert_array_equal(s["frame0"], 0.0)
    np.testing.assert_array_equal(s["rate"], 0.0)
    np.testing.assert_allclose(s["span"], [0.003, 0.0, 0.0], atol=1e-15)
    assert s["ramp"] == 0.0 and s["t_ramp"] == 0.0
