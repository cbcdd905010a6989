"""The Cartesian DMP (tadmp.core.orientation): orientation in the goal's tangent space, one phase
with the position; against movement_primitives' CartesianDMP and finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

from tadmp import CartesianDMP, DataError
from tadmp.core.orientation import from_tangent, left_jacobian, tangent

N, DUR = 3001, 3.0


def demo(rotation=True):
    """A 3 s 6-DoF demonstration from rest to rest: a 47 deg turn with a sideways swing."""
    t = np.linspace(0, DUR, N)
    u = t / DUR
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    p = np.column_stack([0.1 + 0.2 * s, 0.05 * np.sin(np.pi * s), 0.3 - 0.1 * s])
    rv = np.column_stack([0.3 * s, 0.2 * np.sin(np.pi * s), 0.7 * s]) * float(rotation)
    return t, p, R.from_rotvec(rv).as_quat()


def angle_deg(q1, q2):
    return np.degrees((R.from_quat(q1) * R.from_quat(q2).inv()).magnitude())


@pytest.fixture(scope="module")
def fitted():
    t, p, q = demo()
    return CartesianDMP().fit(t, p, q), (t, p, q)


def test_a_6dof_demonstration_is_reproduced(fitted):
    d, (t, p, q) = fitted
    ro = d.rollout(dt=t[1] - t[0])
    assert ro.orientation.shape == (N, 4) and ro.angular_velocity.shape == (N, 3)
    err = angle_deg(ro.orientation, q)
    assert np.sqrt(np.mean(err**2)) <= 0.2 and err.max() < 0.5  # measured: 0.003 deg RMSE
    assert np.sqrt(np.mean((ro.position - p) ** 2, axis=0)).max() < 1e-4  # 0.1 mm


def test_a_goal_30_deg_away_is_reached_without_overshoot():
    t, p, q = demo(rotation=False)  # the demonstration keeps its orientation
    d = CartesianDMP().fit(t, p, q)
    goal = R.from_euler("z", 30, degrees=True).as_quat()
    ro = d.rollout(goal_orientation=goal)
    assert angle_deg(ro.orientation[-1], goal) <= 0.5  # at the end of the phase
    turned = angle_deg(ro.orientation, q[0])
    assert turned.max() <= 33.0  # no overshoot beyond 10 % of the 30 deg
    np.testing.assert_allclose(ro.position[-1], p[-1], atol=1e-4)


def test_tau_2_doubles_both_parts_together(fitted):
    d, (t, p, q) = fitted
    h = t[1] - t[0]
    one = d.rollout(dt=h)
    two = d.rollout(tau=2.0, dt=2 * h)
    assert two.t[-1] == pytest.approx(2 * one.t[-1])
    # the same discrete system on a clock twice as slow: position and orientation, sample by sample
    np.testing.assert_allclose(two.position, one.position, atol=1e-12)
    np.testing.assert_allclose(angle_deg(two.orientation, one.orientation), 0.0, atol=1e-6)
    np.testing.assert_allclose(two.angular_velocity, one.angular_velocity / 2, atol=1e-9)
    # at half the phase, half the way through both parts: one clock, no desynchronisation
    mid = (N - 1) // 2
    assert angle_deg(two.orientation[mid], q[mid]) < 0.05
    assert np.abs(two.position[mid] - p[mid]).max() < 1e-4


def test_agrees_with_movement_primitives():
    mp_dmp = pytest.importorskip("movement_primitives.dmp")
    t, p, q = demo()
    ours = CartesianDMP().fit(t, p, q).rollout(dt=t[1] - t[0])
    ref = mp_dmp.CartesianDMP(execution_time=DUR, dt=t[1] - t[0], n_weights_per_dim=50)
    ref.imitate(t, np.hstack([p, q[:, [3, 0, 1, 2]]]))  # movement_primitives: w, x, y, z
    _, Y = ref.open_loop()
    m = min(len(Y), N)
    # both reproduce the demonstration (measured: 0.003 and 0.023 deg RMSE); they differ by at most
    # 0.031 deg and 0.12 mm here (their forcing term and integration differ)
    assert angle_deg(Y[:m, [4, 5, 6, 3]], ours.orientation[:m]).max() < 0.1
    assert np.abs(Y[:m, :3] - ours.position[:m]).max() < 5e-4


def test_sign_flips_give_the_same_dmp(fitted):
    d, (t, p, q) = fitted
    flipped = q.copy()
    flipped[500:900] *= -1
    flipped[1700] *= -1
    other = CartesianDMP().fit(t, p, -flipped)  # and the other sign overall
    np.testing.assert_allclose(other.dmp.weights_, d.dmp.weights_, atol=1e-9)


def test_the_left_jacobian_gives_the_angular_velocity():
    # q(t) = exp(r(t)) q_g: its angular velocity, by central differences, is J(r) dr/dt
    qg = R.from_euler("xyz", [10, -20, 30], degrees=True).as_quat()
    h = 1e-6
    for r, rd in ((np.array([0.3, -0.5, 1.2]), np.array([0.7, 0.1, -0.4])),
                  (np.array([1e-9, 0.0, 0.0]), np.array([0.2, 0.3, 0.4]))):  # fmt: skip
        q_minus, q_plus = from_tangent(r - h * rd, qg), from_tangent(r + h * rd, qg)
        fd = (R.from_quat(q_plus) * R.from_quat(q_minus).inv()).as_rotvec() / (2 * h)
        np.testing.assert_allclose(left_jacobian(r) @ rd, fd, atol=1e-7)
    np.testing.assert_allclose(tangent(from_tangent(np.array([0.1, 0.2, 0.3]), qg), qg),
                               [0.1, 0.2, 0.3], atol=1e-12)  # fmt: skip


def test_online_steps_follow_the_rollout_and_pause_holds(fitted):
    d, (t, p, q) = fitted
    h = t[1] - t[0]
    ro = d.rollout(dt=h)
    d.reset()
    for _ in range(1500):
        x, v, qk, w = d.step(h)
    assert angle_deg(qk, ro.orientation[1500]) < 1e-6
    np.testing.assert_allclose(x, ro.position[1500], atol=1e-9)
    np.testing.assert_allclose(w, ro.angular_velocity[1500], atol=1e-6)
    d.pause()
    held = d.step(h)
    assert angle_deg(held[2], qk) < 1e-9 and np.allclose(held[3], 0.0)
    turned = R.from_euler("z", 5, degrees=True).as_quat()
    d.resume(x, orientation=(R.from_quat(turned) * R.from_quat(qk)).as_quat())
    assert angle_deg(d.orientation, (R.from_quat(turned) * R.from_quat(qk)).as_quat()) < 1e-9
    assert not d.paused


def test_bad_orientations_are_refused():
    t, p, q = demo()
    with pytest.raises(DataError, match="row 3 is not a unit quaternion"):
        bad = q.copy()
        bad[3] = [0.0, 0.0, 0.0, 0.0]
        CartesianDMP().fit(t, p, bad)
    half_turn = R.from_rotvec(np.column_stack([np.linspace(0, 3.2, N), 0 * t, 0 * t])).as_quat()
    with pytest.raises(DataError, match="180 deg"):
        CartesianDMP().fit(t, p, half_turn)
