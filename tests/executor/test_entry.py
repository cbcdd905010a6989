"""The entry watch's rule (tadmp.executor.entry): a part low in the hole's mouth after its first
contact, pressing nothing, before the demonstrated insertion, has entered the hole early."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from tadmp.executor.contact import PRESS_FRACTION, ContactWatch
from tadmp.executor.entry import HOLD_S, NEVER, EntryWatch

GOAL = np.array([0.1, 0.2, 0.3])
STARTS = np.array([0.0, 10.0, 20.0])


def _model():
    """The attributes of a TaskModel the contact watch reads: three stages, the second pressing
    4 N, touched 30 mm above the goal."""
    means = np.zeros((3, 6))
    means[1, :3] = (0.0, 0.0, 4.0)
    starts = [GOAL + np.array([0.0, 0.0, dz]) for dz in (0.1, 0.03, 0.028)]
    return SimpleNamespace(detector=SimpleNamespace(means_=means), position_dim=3,
                           stage_names=("approach", "alignment", "insertion"),
                           stage_starts=STARTS, stage_start_positions=starts, goal=GOAL)  # fmt: skip


def _entry(depth_m=0.0015, resume=2, tau=1.0, touched=None):
    contact = ContactWatch(_model(), GOAL, tau, tolerance_m=0.002, wait_s=None, force_n=None)
    if touched is not None:
        contact.touched(contact.expected_z + touched)
    return EntryWatch(contact, STARTS, resume, tau, depth_m), contact


def _hold(w, t0, time, z, force, ticks):
    """``ticks`` ticks 1 ms apart from ``t0``; whether the last fired."""
    fired = False
    for i in range(ticks):
        fired = w.note(t0 + 1e-3 * i, time, z, force)
    return fired


def test_a_part_low_without_a_press_for_the_hold_after_a_contact_has_entered():
    w, contact = _entry()
    low, quiet = contact.expected_z - 0.004, 0.1
    n = round(HOLD_S / 1e-3) + 2
    assert w.below == -math.inf  # nothing touched yet: a lowered fixture reads the same
    assert not _hold(w, 11.0, 12.0, low, quiet, n)
    contact.touched(contact.expected_z)
    assert w.below == pytest.approx(contact.expected_z - 0.0015)
    n = round(HOLD_S / 1e-3)
    assert not _hold(w, 12.0, 12.0, low, quiet, n)  # the hold is not over yet
    assert w.note(12.0 + 1e-3 * (n + 1), 12.0, low, quiet)
    assert "4.0 mm below its first contact, pressing nothing" in w.entered(low)
    assert w.below == -math.inf and not w.note(13.0, 12.0, low, quiet)  # once per execution


def test_after_a_contact_the_part_must_be_below_where_it_touched():
    w, contact = _entry()
    contact.touched(contact.expected_z - 0.004)  # a fixture 4 mm lower than demonstrated
    assert w.below == pytest.approx(contact.expected_z - 0.0055)
    n = round(HOLD_S / 1e-3) + 2
    assert not _hold(w, 12.0, 12.0, contact.expected_z - 0.005, 0.1, n)  # on that surface
    assert _hold(w, 13.0, 12.0, contact.expected_z - 0.006, 0.1, n)
    assert "2.0 mm below its first contact," in w.entered(contact.expected_z - 0.006)


@pytest.mark.parametrize(("time", "force", "z_below"), [
    (9.9, 0.1, 0.002),  # before the demonstrated first contact
    (20.0, 0.1, 0.002),  # the insertion has begun: nothing to skip
    (12.0, PRESS_FRACTION * 2.0 + 0.01, 0.002),  # pressing (the contact force is 2 N): a rim, a slip
    (12.0, 0.1, 0.001),  # not deep enough
])  # fmt: skip
def test_outside_the_window_pressing_or_too_high_nothing_enters(time, force, z_below):
    w, contact = _entry(touched=0.0)
    assert w.force_n == pytest.approx(PRESS_FRACTION * contact.force_n)
    assert not _hold(w, 12.0, time, contact.expected_z - z_below, force, 400)
    assert math.isnan(w.since)


def test_a_press_between_ticks_restarts_the_hold():
    w, contact = _entry(touched=0.0)
    low = contact.expected_z - 0.002
    n = round(HOLD_S / 1e-3)
    _hold(w, 12.0, 12.0, low, 0.1, n - 10)
    assert not w.note(12.0 + 1e-3 * (n - 10), 12.0, low, 5.0)
    assert not _hold(w, 12.3, 12.0, low, 0.1, n)


def test_the_window_is_on_the_dmp_s_clock_and_the_rule_can_be_off():
    slow, _ = _entry(tau=2.0)
    assert (slow.start, slow.end) == (20.0, 40.0)
    for w in (_entry(depth_m=None)[0], _entry(resume=None)[0], _entry(resume=1)[0]):
        assert not w.enabled and w.below == -math.inf
        assert w.packed_state()["entry_below"] == -NEVER
    w, _ = _entry(touched=0.0)
    state = w.packed_state()
    assert state["entry_from"] == 10.0 and state["entry_until"] == 20.0
    w.unpack_state({**state, "entry_since": 3.5})
    assert w.since == 3.5
    w.reset()
    assert math.isnan(w.since) and w.enabled


def test_the_words_measure_from_a_contact_at_height_zero():
    """A contact at z = 0 (a robot's frame may put the surface there) is a contact, not none."""
    w, contact = _entry()
    contact.touched(0.0)
    assert contact.contact_z == 0.0
    assert "3.0 mm below its first contact," in w.entered(-0.003)
