"""The contact watch's rules (tadmp.executor.contact): where the first contact is expected, when
it is late, what a contact elsewhere means, and when a failure is a jam inside the hole."""

from types import SimpleNamespace

import numpy as np
import pytest

from tadmp.executor.contact import CONTACT_FRACTION, FIXTURE_RANGE_M, ContactWatch

GOAL = np.array([0.1, 0.2, 0.3])


def _model(contact_force=(0.0, 0.0, 4.0), height=0.03, position_dim=3):
    """The attributes of a TaskModel the watch reads: three stages, the second in contact."""
    means = np.zeros((3, 6))
    means[1, :3] = contact_force
    starts = [GOAL + np.array([0.0, 0.0, dz]) for dz in (0.1, height, height - 0.002)]
    return SimpleNamespace(detector=SimpleNamespace(means_=means), position_dim=position_dim,
                           stage_names=("approach", "alignment", "insertion"),
                           stage_starts=np.array([0.0, 10.0, 20.0]), stage_start_positions=starts,
                           goal=GOAL)  # fmt: skip


def _watch(model=None, goal=GOAL, tau=1.0, tolerance_m=0.002, wait_s=2.0, force_n=None,
           jam_depth_m=0.005, alone_m=None, wedge_ratio=None):  # fmt: skip
    return ContactWatch(model or _model(), np.asarray(goal, dtype=float), tau,
                        tolerance_m=tolerance_m, wait_s=wait_s, force_n=force_n,
                        jam_depth_m=jam_depth_m, alone_m=alone_m,
                        wedge_ratio=wedge_ratio)  # fmt: skip


def test_the_contact_is_expected_at_the_demonstrated_phase_and_height_above_this_goal():
    moved = GOAL + np.array([0.05, 0.0, -0.01])
    w = _watch(goal=moved, tau=1.5)
    assert w.stage == 1 and w.watching
    assert w.phase_s == 10.0
    assert w.expected_z == pytest.approx(moved[2] + 0.03)  # the fixture follows the goal
    assert w.force_n == pytest.approx(CONTACT_FRACTION * 4.0)
    assert w.deadline == pytest.approx(1.5 * (10.0 + 2.0))  # on the DMP's (slowed) clock
    assert _watch(force_n=0.7).force_n == 0.7


def test_due_at_the_contact_force_or_the_deadline_and_never_after_the_first_contact():
    w = _watch()
    assert not w.due(11.9, 1.99)
    assert w.due(11.9, 2.0)
    assert w.due(12.0, 0.0)
    w.touched(GOAL[2] + 0.03)
    assert not w.due(12.0, 10.0)
    w.reset()
    assert w.watching and w.contact_z is None


def test_a_contact_at_the_demonstrated_height_ends_the_watch_without_an_abort():
    w = _watch()
    for dz in (0.0, 0.0019, -0.0019):
        w.reset()
        assert w.judge(w.expected_z + dz, 2.5, 10.0) is None
        assert not w.watching and w.contact_z == pytest.approx(w.expected_z + dz)


@pytest.mark.parametrize("dz", [0.0021, 0.0149])
def test_a_contact_higher_than_demonstrated_is_a_displaced_fixture(dz):
    w = _watch()
    reason, message = w.judge(w.expected_z + dz, 3.0, 9.0)
    assert reason == "fixture_displaced"
    assert f"{1e3 * dz:.1f} mm higher than demonstrated" in message
    assert f"displaced {1e3 * dz:+.1f} mm" in message
    assert not w.watching


def test_a_lower_first_contact_is_not_judged():
    """The part may have gone into the hole's mouth past the rim: it touches later, lower."""
    w = _watch()
    assert w.judge(w.expected_z - 0.005, 3.0, 14.0) is None
    assert not w.watching and w.contact_z == pytest.approx(w.expected_z - 0.005)


def test_a_contact_beyond_the_fixture_range_is_left_to_the_detector():
    w = _watch()
    assert w.judge(w.expected_z + FIXTURE_RANGE_M + 1e-4, 3.0, 5.0) is None
    assert not w.watching  # the watch ended all the same: it judges one contact


def test_no_contact_by_the_deadline_is_no_contact():
    w = _watch()
    reason, message = w.judge(w.expected_z - 0.01, 0.3, 12.0)
    assert reason == "no_contact"
    assert "2.0 s after the demonstration touched" in message and "1.0 N" not in message
    assert "under 2.0 N" in message and not w.watching
    assert "before the demonstration touched" in w.absent(8.5)[1]


def test_a_setting_of_none_turns_its_judgement_off():
    w = _watch(tolerance_m=None)
    assert w.watching and w.judge(w.expected_z + 0.005, 3.0, 10.0) is None
    w = _watch(wait_s=None)
    assert w.deadline == float("inf") and not w.due(1e9, 0.0)
    assert not _watch(tolerance_m=None, wait_s=None).watching


def test_a_demonstration_that_touched_nothing_or_a_plane_task_has_no_watch():
    for model in (_model(contact_force=(0.0, 0.0, 0.9)), _model(position_dim=2)):
        w = _watch(model)
        assert not w.enabled and not w.watching and not w.due(1e9, 1e9)


def test_the_first_stage_in_contact_after_the_first_is_the_contact_stage():
    model = _model(contact_force=(0.0, 0.0, 0.5))
    model.detector.means_[2, :3] = (0.6, 0.0, 0.8)  # |F| = 1 N: the third stage touches
    w = _watch(model)
    assert w.stage == 2 and w.phase_s == 20.0 and w.force_n == pytest.approx(0.5)
    assert w.expected_z == pytest.approx(GOAL[2] + 0.028)
    model.detector.means_[0, :3] = (0.0, 0.0, 9.0)  # the first stage is free flight by definition
    assert _watch(model).stage == 2


def test_a_failure_deep_below_the_first_contact_and_above_the_goal_is_a_jam():
    w = _watch()
    z0 = GOAL[2] + 0.03
    assert not w.jammed_inside(z0 - 0.01)  # no contact yet
    w.touched(z0)
    assert w.depth_below_contact(z0 - 0.01) == pytest.approx(0.01)
    assert w.jammed_inside(z0 - 0.0051)
    assert not w.jammed_inside(z0 - 0.0049)  # on the rim, tilted by a grasp offset
    assert w.jammed_inside(GOAL[2] + 0.0051)
    assert not w.jammed_inside(GOAL[2] + 0.0049)  # at the bottom: the insertion is complete
    w = _watch(jam_depth_m=None)
    w.touched(z0)
    assert not w.jammed_inside(z0 - 0.02)


def test_a_part_pressing_sideways_deep_below_the_first_contact_is_wedged():
    w = _watch(wedge_ratio=0.3, force_n=1.0)
    z0 = GOAL[2] + 0.03
    side = np.array([-1.5, 0.0, 3.0])  # |F_xy| / |F| = 0.447
    assert w.wedged(z0 - 0.01, side) is None  # no contact yet
    w.touched(z0)
    assert w.wedged(z0 - 0.01, side) == pytest.approx(1.5 / np.hypot(1.5, 3.0))
    assert w.wedged(z0 - 0.0049, side) is None  # on the rim: a grasp offset tilts it so
    assert w.wedged(GOAL[2] + 0.001, side) is not None  # near the goal too: short of it
    assert w.wedged(z0 - 0.01, np.array([-0.5, 0.5, 3.0])) is None  # straight down: blocked
    assert w.wedged(z0 - 0.01, np.array([-0.3, 0.0, 0.35])) is None  # |F| 0.46 N: no press
    assert w.wedged(z0 - 0.01, np.array([-0.3, 0.0, 0.6])) is not None  # |F| 0.67 N: a faded one
    assert w.wedged(z0 - 0.01, np.array([0.0, 0.9, 2.8])) is not None  # share 0.306
    assert w.wedged(z0 - 0.01, np.array([0.0, 0.85, 2.8])) is None  # share 0.290
    for off in ({"wedge_ratio": None}, {"jam_depth_m": None}):
        w = _watch(**{"wedge_ratio": 0.3, "force_n": 1.0, **off})
        w.touched(z0)
        assert w.wedged(z0 - 0.01, side) is None


def test_the_fused_tick_reads_its_constants_and_state_by_name():
    w = _watch(wait_s=None)
    assert w.packed_state() == {"watch": 1.0, "contact_by": 1e300, "deep_below": -1e300,
                                "deep_above": 1e300}  # fmt: skip
    w = _watch(tau=2.0, alone_m=0.005)
    w.touched(0.0)
    assert w.packed_state() == {"watch": 0.0, "contact_by": pytest.approx(24.0),
                                "deep_below": pytest.approx(-0.005),
                                "deep_above": pytest.approx(GOAL[2] + 0.005)}  # fmt: skip


def test_deep_in_the_hole_is_below_the_first_contact_and_above_the_goal():
    w = _watch(alone_m=0.005)
    assert not w.deep(0.31)  # no contact yet: nowhere deep
    w.touched(0.33)
    assert w.deep_below == pytest.approx(0.325) and w.deep_above == pytest.approx(0.305)
    assert w.deep(0.3249) and not w.deep(0.3251)
    assert w.deep(0.3051) and not w.deep(0.3049)  # near the goal: at the hole's bottom
    off = _watch()  # insertion_alone_m off (the default)
    off.touched(0.33)
    assert not off.deep(0.31)
    w.reset()
    assert w.deep_below == -np.inf


def test_the_offline_deep_mask_follows_the_online_rule():
    w = _watch(alone_m=0.005)
    z = np.array([0.34, 0.335, 0.33, 0.327, 0.3249, 0.32, 0.3251])
    f = np.array([0.0, 1.0, 2.5, 3.0, 3.0, 0.0, 3.0])  # the contact force (2 N) first at index 2
    np.testing.assert_array_equal(w.deep_mask(z, f), [0, 0, 0, 0, 1, 1, 0])
    online = []
    for zi, fi in zip(z, f, strict=True):
        if w.due(0.0, fi):
            w.judge(zi, fi, 10.0)
        online.append(w.deep(zi))
    np.testing.assert_array_equal(online, w.deep_mask(z, f))
    assert not _watch().deep_mask(z, f).any()  # off
    assert not _watch(alone_m=0.005).deep_mask(z, np.zeros(7)).any()  # never touched


def _replay(watch, t, z, f):
    """The online rule tick by tick (due, then judge): the first index it aborts at, or -1."""
    for i in range(t.shape[0]):
        if watch.due(t[i], f[i]) and watch.judge(z[i], f[i], t[i] / watch.tau) is not None:
            return i
    return -1


@pytest.mark.parametrize(("contact_t", "dz"), [(9.0, 0.0), (9.0, 0.004), (11.5, -0.001),
                                               (13.0, 0.0), (None, 0.0), (9.0, 0.02),
                                               (9.0, -0.004)])  # fmt: skip
def test_the_offline_scores_cross_one_where_the_online_watch_aborts(contact_t, dz):
    tau = 1.25
    t = np.arange(0.0, 20.0, 1e-3) * tau
    z = np.full(t.shape, GOAL[2] + 0.03 + dz)
    f = np.zeros(t.shape)
    if contact_t is not None:
        f[t >= contact_t * tau] = 3.0
    s = _watch(tau=tau).scores(t, z, f)
    crossed = np.flatnonzero(s >= 1.0)
    online = _replay(_watch(tau=tau), t, z, f)
    assert (crossed[0] if crossed.size else -1) == online
    assert (online >= 0) == (contact_t is None or contact_t * tau >= 12.0 * tau or
                             0.002 < dz <= FIXTURE_RANGE_M)  # fmt: skip
    assert np.all(s[t > (contact_t or 99.0) * tau] == -np.inf)  # nothing judged after the contact


def test_a_flag_near_the_demonstrated_contact_height_names_a_raised_fixture_too():
    w = _watch()
    assert "5.0 mm above the demonstrated contact's height" in w.near_fixture(w.expected_z + 0.005)
    assert w.near_fixture(w.expected_z + 0.0151) == ""  # beyond the fixture's range
    assert w.near_fixture(w.expected_z - 0.001) == ""  # below: not a raised fixture
