"""The payload watch (tadmp.executor.payload): a steady upward force in free space is a part that
left the gripper; a growing one, a sideways one or one under the force is not."""

import math

import numpy as np
import pytest

from tadmp.executor.payload import STEADY, UPWARD, PayloadWatch

DT = 1e-3


def _feed(watch, forces, t0=0.0, dt=DT):
    """Judge each force (n, 3) on consecutive ticks; the first tick's time that returned a
    message, or None."""
    for i, f in enumerate(np.asarray(forces, dtype=float)):
        if watch.judge(t0 + i * dt, dt, f) is not None:
            return t0 + i * dt
    return None


def _up(n, fz, noise=0.0, seed=0):
    f = np.zeros((n, 3))
    f[:, 2] = fz
    return f + np.random.default_rng(seed).normal(0.0, noise, (n, 3))


def test_a_steady_upward_force_held_long_enough_is_a_drop():
    w = PayloadWatch(1.0, 0.5)
    when = _feed(w, _up(2000, 1.8, noise=0.1))
    assert when == pytest.approx(0.5, abs=1.5 * DT)
    w.reset()
    assert _feed(w, _up(499, 1.8)) is None  # 0.498 s: not yet


def test_the_message_names_the_cause_and_the_mass():
    w = PayloadWatch(1.0, 0.2)
    msg = None
    for i in range(400):
        msg = msg or w.judge(i * DT, DT, np.array([0.0, 0.0, 1.77]))
    assert msg is not None and "left the gripper" in msg and "about 180 g" in msg


@pytest.mark.parametrize("force", [(0.0, 0.0, 0.9), (1.5, 0.0, 0.5), (0.0, 0.0, -1.8)])
def test_a_small_a_sideways_or_a_downward_force_is_no_drop(force):
    w = PayloadWatch(1.0, 0.1)
    assert _feed(w, np.tile(force, (1000, 1))) is None


def test_the_upward_rule_is_the_fraction_of_the_norm():
    w = PayloadWatch(1.0, 0.1)
    side = math.sqrt(1.0 / UPWARD**2 - 1.0)  # F_z just at UPWARD |F|
    assert _feed(w, np.tile((0.98 * side * 2.0, 0.0, 2.0), (300, 1))) is not None
    w.reset()
    assert _feed(w, np.tile((1.02 * side * 2.0, 0.0, 2.0), (300, 1))) is None
    w.reset()
    assert _feed(w, np.tile((0.0, -1.02 * side * 2.0, 2.0), (300, 1))) is None  # along y


def test_a_growing_force_is_a_contact_not_a_drop():
    """A setpoint pressing on a surface: the force grows 1 N/s; the span keeps restarting."""
    w = PayloadWatch(1.0, 0.5)
    ramp = _up(1500, 0.0)
    ramp[:, 2] = 1.0 + np.arange(1500) * DT  # 1 to 2.5 N in 1.5 s
    assert _feed(w, ramp) is None
    # the steadiness bound: halves whose means differ by just under STEADY still count
    w = PayloadWatch(1.0, 0.2)
    step = _up(400, 1.5)
    step[100:, 2] = 1.5 * STEADY * 0.99
    assert _feed(w, step) is not None
    w = PayloadWatch(1.0, 0.2)
    step[100:, 2] = 1.5 * STEADY * 1.02
    assert _feed(w, step[:200]) is None


def test_a_tick_under_the_force_breaks_the_span():
    w = PayloadWatch(1.0, 0.5)
    f = _up(1000, 1.8)
    f[400, 2] = 0.2  # one tick under: the compiled tick would not hand it back
    assert _feed(w, f) == pytest.approx(0.4 + DT + 0.5, abs=1.5 * DT)


@pytest.mark.parametrize("before", [10, 300])  # a span before, and past, half the hold
def test_a_sideways_tick_ends_the_span_however_close_the_stamps(before):
    """Over ROS 2 the stamps jitter: a sideways tick 0.2 ms after a lighter one, then a lighter
    tick 1 ms later, within 1.5 periods of the last lighter tick. The span ended at the sideways
    tick; the next starts afresh (no division by an empty half, no drop judged on the old
    span's ticks)."""
    w = PayloadWatch(1.0, 0.5)
    up, side = np.array([0.0, 0.0, 1.8]), np.array([3.0, 0.0, 1.8])
    t = 0.0
    for _ in range(before):
        assert w.judge(t, DT, up) is None
        t += DT
    t_side = t - DT + 0.2e-3
    assert w.judge(t_side, 0.2e-3, side) is None
    t = t_side + DT
    restart, when = t, None
    for _ in range(1000):
        when = when or (t if w.judge(t, DT, up) is not None else None)
        t += DT
    assert when == pytest.approx(restart + 0.5, abs=1.5 * DT)


def test_off_judges_nothing_and_hands_nothing_back():
    w = PayloadWatch(None, 0.5)
    assert not w.enabled and w.hand_back_n == math.inf
    assert _feed(w, _up(2000, 5.0)) is None
    assert PayloadWatch(1.5, 0.5).hand_back_n == 1.5


def test_the_offline_scores_reach_one_where_the_online_watch_aborts():
    t = np.arange(2000) * DT
    f = _up(2000, 0.0, noise=0.02)
    f[300:, 2] += 1.8  # dropped at 0.3 s
    w = PayloadWatch(1.0, 0.5)
    online = _feed(PayloadWatch(1.0, 0.5), f)
    s = w.scores(t, f, 2000)
    assert np.flatnonzero(s > 1.0)[0] == int(round(online / DT))  # flagged: over 1
    assert s.max() < 1.0 + 1e-12
    assert np.isneginf(s[:300]).all() and s[300] == 0.0
    assert 0.0 < s[600] < 1.0 and w.since != w.since  # the watch's own state is untouched
    assert np.isneginf(w.scores(t, f, 300)).all()  # from the first contact on: not judged
    assert np.isneginf(PayloadWatch(None, 0.5).scores(t, f, 2000)).all()


def test_a_contact_that_comes_to_rest_is_no_drop():
    """A setpoint that slows down onto a raised fixture: the force rises from 0.5 to 1.4 N over
    0.8 s, then stays where the setpoint rests. Steady at the end, but not from its first tick
    over the force: a contact, not a drop. The same plateau as a step is a drop."""
    rise = np.linspace(0.5, 1.4, 800)
    ramp = _up(3000, 1.4, noise=0.02)
    ramp[:800, 2] = rise
    assert _feed(PayloadWatch(1.0, 0.5), ramp) is None
    step = _up(3000, 1.4, noise=0.02)
    step[:800, 2] = 0.0
    assert _feed(PayloadWatch(1.0, 0.5), step) == pytest.approx(1.3, abs=2 * DT)
    ramp[2000, 2] = 0.2  # a tick under the force: a new span may be a drop again
    assert _feed(PayloadWatch(1.0, 0.5), ramp) == pytest.approx(2.501, abs=2 * DT)


def test_a_lighter_tool_reads_its_upward_force_at_the_rules_size_and_direction():
    w = PayloadWatch(1.0, 0.5)
    assert w.lighter(np.array([0.0, 0.0, 1.8])) == pytest.approx(1.8)
    assert w.lighter(np.array([0.0, 0.0, 0.99])) is None  # under drop_force_n
    assert w.lighter(np.array([0.0, 0.0, -1.8])) is None  # heavier: pressed down
    side = math.sqrt(1.0 / UPWARD**2 - 1.0) * 1.8  # F_z just the fraction UPWARD of |F|
    assert w.lighter(np.array([0.999 * side, 0.0, 1.8])) == pytest.approx(1.8)
    assert w.lighter(np.array([1.001 * side, 0.0, 1.8])) is None
    assert PayloadWatch(None, 0.5).lighter(np.array([0.0, 0.0, 5.0])) is None


def test_the_offline_scores_flag_a_lighter_tool_on_the_tick_a_run_ended_done():
    """After the first contact nothing in flight is judged; the tick that ended the run done
    is, by the lighter-tool rule (online, the probe takes it from there)."""
    t = np.arange(2000) * DT
    f = _up(2000, 0.0, noise=0.02)
    f[1200:, 2] += 1.8  # dropped after the first contact at 0.3 s
    w = PayloadWatch(1.0, 0.5)
    s = w.scores(t, f, 300, done_at=1999)
    assert np.flatnonzero(s > 1.0).tolist() == [1999]
    assert np.isneginf(w.scores(t, f, 300)).all()  # no done tick given: nothing after the contact
    f[1999, 2] = 0.5  # at rest at the goal with nothing lighter
    assert np.isneginf(w.scores(t, f, 300, done_at=1999)).all()
    assert np.isneginf(PayloadWatch(None, 0.5).scores(t, f, 300, done_at=1999)).all()
