"""The executor's orientation plan (tadmp.core.orientation_plan): the orientation DMP's rollout
from any start by superposition, the bounded turn, and the compiled command against the
reference."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation as R

from core.test_orientation import angle_deg, demo
from tadmp import CartesianDMP, DataError
from tadmp.core import kernels
from tadmp.core.orientation_plan import PARAMS, OrientationPlan, bounded_turn


@pytest.fixture(scope="module", params=[False, True], ids=["paper", "scaled"])
def fitted(request):
    t, p, q = demo()
    return CartesianDMP(scaled_forcing=request.param).fit(t, p, q)


def test_the_plan_equals_the_rollout_from_any_start(fitted):
    q0 = R.from_rotvec([0.2, -0.1, 0.4]).as_quat()  # 27 deg from the demonstrated start
    goal = R.from_rotvec([0.1, 0.0, 1.2]).as_quat()
    ro = fitted.rollout(start_orientation=q0, goal_orientation=goal, tau=1.5, dt=1e-3,
                        extra_time=1.0)  # fmt: skip
    plan = OrientationPlan(fitted, tau=1.5, dt=1e-3, extra_time=1.0)
    plan.start(q0, goal)
    Q, W = zip(*(plan.target(t) for t in ro.t), strict=True)
    assert angle_deg(np.array(Q), ro.orientation).max() < 1e-8
    np.testing.assert_allclose(np.array(W), ro.angular_velocity, atol=1e-9)
    # past the table: its last row (the spring has converged)
    np.testing.assert_allclose(plan.target(100.0)[0], Q[-1])


def test_the_default_goal_is_the_demonstrated_one(fitted):
    q0 = R.from_rotvec([0.0, 0.3, 0.0]).as_quat()
    plan = OrientationPlan(fitted, tau=1.0, dt=1e-3, extra_time=0.5)
    plan.start(q0)
    np.testing.assert_allclose(plan.target(0.0)[0] * np.sign(plan.target(0.0)[0] @ q0), q0,
                               atol=1e-12)  # fmt: skip
    assert angle_deg(plan.target(3.5)[0], fitted.goal_orientation_) < 0.5


def test_a_start_opposite_the_goal_is_refused(fitted):
    plan = OrientationPlan(fitted, tau=1.0, dt=1e-3, extra_time=0.0)
    goal = fitted.goal_orientation_
    opposite = (R.from_rotvec([np.pi, 0, 0]) * R.from_quat(goal)).as_quat()
    with pytest.raises(DataError, match="180 deg"):
        plan.start(opposite)


@settings(max_examples=80, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    max_angle=st.floats(1e-4, 0.5),
    gap=st.floats(0.0, 1.0),
)
def test_a_bounded_turn_never_exceeds_its_bound_and_ends_on_the_target(seed, max_angle, gap):
    rng = np.random.default_rng(seed)
    q_prev = R.random(random_state=seed)
    axis = rng.normal(size=3)
    q_target = (R.from_rotvec(gap * axis / np.linalg.norm(axis)) * q_prev).as_quat()
    q_prev = q_prev.as_quat()
    if seed % 2:  # either sign of the target: one rotation
        q_target = -q_target
    omega = rng.normal(size=3)
    q, w = bounded_turn(q_prev, q_target, omega, max_angle, 1e-3)
    step = angle_deg(q, q_prev)
    assert step <= np.degrees(max_angle) * (1 + 1e-9)
    assert float(q @ q_prev) >= 0.0  # on the last command's side of the double cover
    gap = angle_deg(q_target, q_prev)
    if abs(gap - np.degrees(max_angle)) < 1e-6:  # on the bound: either branch, within rounding
        assert angle_deg(q, q_target) < 1e-6
    elif gap < np.degrees(max_angle):
        assert angle_deg(q, q_target) < 1e-9 and np.array_equal(w, omega)
    else:  # a full step, towards the target, at the bound's rate
        assert step == pytest.approx(np.degrees(max_angle), rel=1e-6)
        assert angle_deg(q, q_target) == pytest.approx(gap - step, abs=1e-6)
        assert np.linalg.norm(w) == pytest.approx(max_angle / 1e-3, rel=1e-9)


def test_the_compiled_command_equals_the_reference(fitted):
    plan = OrientationPlan(fitted, tau=1.2, dt=1e-3, extra_time=1.0)
    plan.start(R.from_rotvec([0.1, 0.2, -0.3]).as_quat())
    plan.set_yaw(0.3, (0.05, -0.08))
    rng = np.random.default_rng(0)
    bounded = 0
    for k in range(300):
        time = rng.uniform(0.0, 6.0)
        if k % 2:
            q_prev = R.random(random_state=k).as_quat()
        else:  # near the plan: the bound does not act
            q_prev = (R.from_rotvec(rng.normal(0, 1e-4, 3)) * R.from_quat(plan.target(time)[0])).as_quat()
        max_angle = float(rng.choice([1e-3, 10.0]))
        moving, yaw_rate = bool(k % 3), float(rng.normal())
        tilt_rate = (float(rng.normal()), float(rng.normal()))
        q, w = plan.command(time, q_prev, yaw_rate=yaw_rate, max_angle=max_angle, dt=2e-3,
                            moving=moving, tilt_rate=tilt_rate)  # fmt: skip
        state = np.zeros(7)
        state[:4] = q_prev
        par = plan.params.copy()
        par[[PARAMS.index(k) for k in ("yaw_rate", "max_angle", "min_dt", "moving")]] = (
            yaw_rate, max_angle, 1e-3, float(moving))
        par[PARAMS.index("tilt_rate_x")], par[PARAMS.index("tilt_rate_y")] = tilt_rate
        row = np.zeros(12)
        kernels.orientation_command(plan.table, par, time, 2e-3, state, row, 3 + k % 2)
        np.testing.assert_array_equal(row[3 + k % 2 : 10 + k % 2], state)  # the log row's columns
        np.testing.assert_allclose(state[:4], q, atol=1e-12)
        np.testing.assert_allclose(state[4:], w, atol=1e-9)
        bounded += angle_deg(q, q_prev) > 0.99 * np.degrees(max_angle)
    assert 50 < bounded < 250  # both branches were checked


def test_the_yaw_turns_the_plan_and_its_angular_velocity(fitted):
    plan = OrientationPlan(fitted, tau=1.0, dt=1e-3, extra_time=0.0)
    plan.start(fitted.start_orientation_)
    q_plan, w_plan = plan.target(1.0)
    plan.set_yaw(0.5)
    q, w = plan.command(1.0, q_plan, yaw_rate=0.2, max_angle=10.0, dt=1e-3, moving=True)
    turn = R.from_rotvec([0, 0, 0.5])
    assert angle_deg(q, (turn * R.from_quat(q_plan)).as_quat()) < 1e-9
    np.testing.assert_allclose(w, turn.apply(w_plan) + np.array([0.0, 0.0, 0.2]), atol=1e-12)
    _, still = plan.command(1.0, q, yaw_rate=0.0, max_angle=10.0, dt=1e-3, moving=False)
    np.testing.assert_array_equal(still, 0.0)


def test_a_tilt_turns_the_plan_about_x_and_y_after_the_yaw(fitted):
    plan = OrientationPlan(fitted, tau=1.0, dt=1e-3, extra_time=0.0)
    plan.start(fitted.start_orientation_)
    q_plan, w_plan = plan.target(1.0)
    plan.set_yaw(0.5, (0.03, -0.07))
    q, w = plan.command(1.0, q_plan, yaw_rate=0.2, max_angle=10.0, dt=1e-3, moving=False,
                        tilt_rate=(0.1, -0.3))  # fmt: skip
    turn = R.from_rotvec([0.03, -0.07, 0.0]) * R.from_rotvec([0, 0, 0.5])
    assert angle_deg(q, (turn * R.from_quat(q_plan)).as_quat()) < 1e-9
    np.testing.assert_allclose(w, [0.1, -0.3, 0.2], atol=1e-12)
    plan.set_yaw(0.5)  # the tilt off again: the yaw alone
    q, _ = plan.command(1.0, q_plan, yaw_rate=0.0, max_angle=10.0, dt=1e-3, moving=False)
    assert angle_deg(q, (R.from_rotvec([0, 0, 0.5]) * R.from_quat(q_plan)).as_quat()) < 1e-9


def test_the_plan_at_another_step_and_a_start_with_a_zero_component(fitted):
    # the table's own step, not the demonstration's; a start turned about z only from the goal
    # (two components of r0 are 0: the scaled forcing's amplitude falls back to 1 there)
    goal = fitted.goal_orientation_
    q0 = (R.from_rotvec([0.0, 0.0, 0.6]) * R.from_quat(goal)).as_quat()
    ro = fitted.rollout(start_orientation=q0, tau=0.8, dt=2.5e-3)
    plan = OrientationPlan(fitted, tau=0.8, dt=2.5e-3, extra_time=0.0)
    plan.start(q0, 2.0 * goal)  # a goal given unnormalised is normalised
    Q = np.array([plan.target(t)[0] for t in ro.t])
    assert angle_deg(Q, ro.orientation).max() < 1e-8
    np.testing.assert_allclose(np.linalg.norm(Q, axis=1), 1.0, atol=1e-12)  # unit commands
    # before any yaw, the command is the plan itself
    q, w = plan.command(1.0, plan.target(1.0)[0], yaw_rate=0.0, max_angle=10.0, dt=2.5e-3,
                        moving=True)  # fmt: skip
    np.testing.assert_allclose(q, plan.target(1.0)[0], atol=1e-15)
    np.testing.assert_allclose(w, plan.target(1.0)[1], atol=1e-15)


def test_a_start_150_deg_from_the_goal_is_followed(fitted):
    goal = fitted.goal_orientation_
    q0 = (R.from_rotvec([np.radians(150.0), 0.0, 0.0]) * R.from_quat(goal)).as_quat()
    plan = OrientationPlan(fitted, tau=1.0, dt=1e-3, extra_time=1.0)
    plan.start(q0)
    assert angle_deg(plan.target(0.0)[0], q0) < 1e-9
    assert angle_deg(plan.target(4.0)[0], goal) < 0.5
