import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tadmp import DMP
from tadmp.errors import ConfigError, DataError, NotFittedError


@pytest.fixture(scope="module")
def fitted(demo):
    return DMP(n_basis=200).fit(demo.t, demo.position)


def _on_demo_times(roll, t):
    return np.column_stack([np.interp(t, roll.t, roll.position[:, j]) for j in range(3)])


@pytest.mark.parametrize("n_basis", [100, 200])
def test_reproduction_rmse_under_half_a_millimetre(demo, n_basis):
    dmp = DMP(n_basis=n_basis).fit(demo.t, demo.position)
    roll = dmp.rollout()
    rmse = np.sqrt(np.mean((_on_demo_times(roll, demo.t) - demo.position) ** 2, axis=0))
    assert np.all(rmse <= 0.5e-3), rmse


@pytest.mark.parametrize("n_basis", [50, 200])
def test_forcing_window_equals_the_full_sum(demo, n_basis):
    """The forcing term sums BASIS_WINDOW basis functions each side of the phase: the same as all
    of them, to rounding."""
    dmp = DMP(n_basis=n_basis).fit(demo.t, demo.position)
    s = np.exp(-dmp.alpha_s * np.linspace(0.0, 1.0, 3001))
    psi = np.exp(-dmp.widths_[None, :] * (s[:, None] - dmp.centers_[None, :]) ** 2)
    full = (psi @ dmp.weights_.T) * (s / psi.sum(axis=1))[:, None]
    scale = np.abs(dmp.weights_).max()
    np.testing.assert_allclose(dmp.forcing(s), full, rtol=0, atol=1e-10 * scale)


def test_too_few_basis_functions_do_not_reproduce(demo):
    # the check above can fail: 5 basis functions cannot follow a 38 s contact-rich motion
    roll = DMP(n_basis=5).fit(demo.t, demo.position).rollout()
    rmse = np.sqrt(np.mean((_on_demo_times(roll, demo.t) - demo.position) ** 2, axis=0))
    assert np.max(rmse) > 0.5e-3


@settings(max_examples=15, deadline=None)
@given(
    start=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    goal=st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
    tau=st.floats(0.5, 3.0),
)
def test_converges_to_any_goal_from_any_start(fitted, start, goal, tau):
    roll = fitted.rollout(start=np.array(start), goal=np.array(goal), tau=tau, dt=0.01,
                          extra_time=10.0 * tau)  # fmt: skip
    assert np.all(np.isfinite(roll.position))
    np.testing.assert_allclose(roll.position[-1], goal, atol=1e-3)


def test_goal_shift_keeps_shape_with_small_overshoot(fitted, demo):
    shift = np.array([0.0, -0.100, 0.0])
    base = fitted.rollout(dt=0.002)
    moved = fitted.rollout(goal=fitted.goal_ + shift, dt=0.002)
    delta = moved.position - base.position  # (n, 3): the smooth shift
    # the shift goes monotonically from 0 to -100 mm in y; x and z are untouched
    np.testing.assert_allclose(delta[:, [0, 2]], 0.0, atol=1e-12)
    overshoot = max(0.0, -(delta[:, 1].min() - shift[1]))
    assert overshoot < 0.1 * 0.100
    # every axis of the shifted rollout stays within 10 % of the shift of the demo's range
    for j in range(3):
        lo = min(base.position[:, j].min(), base.position[:, j].min() + shift[j])
        hi = max(base.position[:, j].max(), base.position[:, j].max() + shift[j])
        assert moved.position[:, j].min() >= lo - 0.01
        assert moved.position[:, j].max() <= hi + 0.01
    # and it has settled long before contact (17 s)
    i17 = np.searchsorted(moved.t, 17.0)
    assert abs(delta[i17, 1] - shift[1]) < 1e-4


def test_scaled_variant_blows_up_a_barely_moving_axis(demo):
    # y moves little in this demo: with the (g - x0) factor a 3 mm goal shift is amplified
    t, Y = demo.t, demo.position.copy()
    Y[:, 1] = Y[0, 1] + 1e-4 * np.sin(np.pi * t / t[-1]) ** 2 + 1e-5 * t / t[-1]
    paper = DMP(n_basis=100).fit(t, Y)
    scaled = DMP(n_basis=100, scaled_forcing=True).fit(t, Y)
    goal = Y[-1] + np.array([0.0, 0.003, 0.0])
    dev_paper = np.ptp(paper.rollout(goal=goal, dt=0.01).position[:, 1])
    dev_scaled = np.ptp(scaled.rollout(goal=goal, dt=0.01).position[:, 1])
    assert dev_paper < 0.005
    assert dev_scaled > 10 * dev_paper


def test_tau_two_doubles_duration_and_keeps_path(fitted):
    a = fitted.rollout(dt=0.002)
    b = fitted.rollout(tau=2.0, dt=0.002)
    assert b.t[-1] == pytest.approx(2 * a.t[-1], rel=1e-3)
    np.testing.assert_allclose(b.position[::2][: a.position.shape[0]], a.position, atol=2e-4)


def test_online_steps_equal_rollout_and_pause_freezes(fitted):
    roll = fitted.rollout(dt=0.001)
    fitted.reset()
    for _ in range(5000):
        fitted.step(0.001)
    np.testing.assert_allclose(fitted.position, roll.position[5000], atol=1e-12)
    fitted.pause()
    held = fitted.position.copy()
    phase = fitted.phase
    for _ in range(100):
        fitted.step(0.001)
    np.testing.assert_array_equal(fitted.position, held)
    assert fitted.phase == phase
    fitted.resume(held + 0.001, goal_shift=np.array([0.001, 0.0, 0.0]))
    assert not fitted.paused
    fitted.step(0.001)
    assert fitted.position[0] > held[0]


def test_resume_with_goal_shift_translates_the_rest(fitted, demo):
    roll = fitted.rollout(dt=0.001)
    fitted.reset()
    for _ in range(20000):
        fitted.step(0.001)
    fitted.pause()
    offset = np.array([0.002, -0.001, 0.0])
    fitted.resume(roll.position[20000] + offset, roll.velocity[20000], goal_shift=offset)
    for _ in range(10000):
        fitted.step(0.001)
    np.testing.assert_allclose(fitted.position, roll.position[30000] + offset, atol=1e-9)


def test_the_demonstrated_velocity_is_the_rollout_s_and_leaves_the_online_state(fitted):
    roll = fitted.rollout()
    fitted.reset()
    for _ in range(3000):
        fitted.step(0.001)
    x, v, time = fitted.position.copy(), fitted.velocity.copy(), fitted.time
    t = 0.6 * fitted.duration_
    i = int(np.searchsorted(roll.t, t))
    np.testing.assert_allclose(fitted.demonstrated_velocity(t), roll.velocity[i], atol=1e-12)
    np.testing.assert_array_equal(fitted.position, x)
    np.testing.assert_array_equal(fitted.velocity, v)
    assert fitted.time == time
    last = fitted.demonstrated_velocity(10.0 * fitted.duration_)  # past the end: the last sample
    np.testing.assert_allclose(last, roll.velocity[-1], atol=1e-12)


def test_a_resume_at_a_phase_time_continues_the_translated_path_with_its_velocity(fitted):
    """From the demonstrated state moved by an offset, with the goal moved alike, the rest is the
    demonstration translated; from rest it is not (the slow gains of eq. 1 keep the lag)."""
    roll = fitted.rollout(dt=0.001)
    i = 20000
    t = float(roll.t[i])
    assert np.linalg.norm(roll.velocity[i]) > 1e-4  # the demonstration moves there
    offset = np.array([0.002, -0.001, 0.003])
    gaps = []
    for v in (fitted.demonstrated_velocity(t), None):
        fitted.reset()
        fitted.resume(roll.position[i] + offset, v, goal_shift=offset, time=t)
        for _ in range(3000):
            fitted.step(0.001)
        gaps.append(float(np.max(np.abs(fitted.position - roll.position[i + 3000] - offset))))
    assert gaps[0] < 1e-5 and gaps[1] > 20 * gaps[0]


def test_agrees_with_movement_primitives(demo):
    mp = pytest.importorskip("movement_primitives.dmp")
    t = demo.t[::10]  # 100 Hz keeps the reference quick; both see the same samples
    Y = demo.position[::10]
    ours = DMP(n_basis=200, smoothing_s=0.0).fit(t, Y).rollout(dt=0.001)
    ref = mp.DMP(n_dims=3, execution_time=t[-1], dt=0.01, n_weights_per_dim=200,
                 int_dt=0.001, alpha_y=48.0, beta_y=12.0)  # fmt: skip
    ref.imitate(t, Y)
    ref.configure(start_y=Y[0], goal_y=Y[-1])
    T_ref, Y_ref = ref.open_loop()
    mine = np.column_stack([np.interp(T_ref, ours.t, ours.position[:, j]) for j in range(3)])
    # same formulation (no (g - x0) factor, T = execution time, s ends at 0.01); the basis
    # functions differ (their overlap 0.8, ours 0.5 at the neighbour), so agreement is to 1 mm
    assert np.max(np.abs(mine - Y_ref)) < 1e-3


def test_errors_name_the_problem():
    with pytest.raises(NotFittedError):
        DMP().rollout()
    with pytest.raises(ConfigError, match="n_basis"):
        DMP(n_basis=1).fit(np.arange(10.0), np.zeros((10, 3)))
    with pytest.raises(DataError, match="increasing"):
        DMP().fit(np.array([0, 1, 1, 2, 3.0]), np.zeros((5, 3)))
    with pytest.raises(DataError, match="non-finite"):
        DMP().fit(np.arange(5.0), np.full((5, 3), np.nan))


@pytest.mark.parametrize("kernel", [False, True])
def test_scaled_forcing_online_step_equals_rollout_for_a_new_goal(demo, kernel):
    """The scaled variant multiplies the forcing term by (g - x0) / (g_demo - x0_demo): the online
    step (numpy and compiled) must apply that amplitude as the rollout does."""
    dmp = DMP(n_basis=200, scaled_forcing=True).fit(demo.t, demo.position)
    goal = dmp.goal_ + np.array([0.02, 0.0, -0.01])
    roll = dmp.rollout(goal=goal, dt=0.001)
    assert np.ptp(dmp._amplitude(dmp.start_, goal)) > 0.01  # the amplitude is not 1
    dmp.reset(goal=goal)
    if kernel:
        from dmp_kernel import kernel_steps

        position, _ = kernel_steps(dmp, 20000)
    else:
        for _ in range(20000):
            dmp.step(0.001)
        position = dmp.position
    np.testing.assert_allclose(position, roll.position[20000], atol=1e-9)
