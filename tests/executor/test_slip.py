"""The slip watch (tadmp.executor.slip): the tool going down under a press straight down is a
part that slid in the gripper; a still press, a sideways one, a broken span or a search is not."""

import math

import numpy as np
import pytest

from tadmp.executor.slip import NONE, VERTICAL, SlipWatch


def _feed(watch, z, force, judged=True):
    """Note each height (n,) with the force (n, 3) or one force (3,); the first index that
    returned a message, or None."""
    z = np.asarray(z, dtype=float)
    f = np.broadcast_to(np.asarray(force, dtype=float), (z.shape[0], 3))
    for i in range(z.shape[0]):
        if watch.note(judged, float(z[i]), f[i]) is not None:
            return i
    return None


DOWN = np.linspace(0.03, 0.0, 301)  # the tool 30 mm down in 300 ticks (0.1 mm a tick)


def test_going_down_under_a_vertical_press_is_a_slip_past_the_depth():
    w = SlipWatch(2.0, 0.008)
    assert _feed(w, DOWN, (0.3, 0.0, 3.0)) == 81  # 8.1 mm below the span's first tick
    w.reset()
    assert w.top == NONE
    assert _feed(w, DOWN[:81], (0.3, 0.0, 3.0)) is None  # 8.0 mm: not past the depth


def test_a_still_press_a_light_one_or_a_sideways_one_is_no_slip():
    w = SlipWatch(2.0, 0.008)
    assert _feed(w, np.full(500, 0.03), (0.0, 0.0, 30.0)) is None  # pressing, not moving
    assert _feed(w, DOWN, (0.0, 0.0, 1.9)) is None  # under the contact force
    side = math.sqrt(1.0 / VERTICAL**2 - 1.0)  # F_xy / F_z at the bound
    assert _feed(w, DOWN, (1.02 * side * 3.0, 0.0, 3.0)) is None
    assert _feed(w, DOWN, (0.0, -1.02 * side * 3.0, 3.0)) is None  # sideways along y
    w.reset()
    assert _feed(w, DOWN, (0.98 * side * 3.0, 0.0, 3.0)) == 81


def test_a_tick_that_lets_go_starts_a_new_span():
    w = SlipWatch(2.0, 0.008)
    f = np.tile((0.0, 0.0, 3.0), (301, 1))
    f[50] = (0.0, 0.0, 0.5)  # the part entered the hole: the press let go for a tick
    assert _feed(w, DOWN, f) == 51 + 81


def test_only_what_is_judged_counts_and_off_judges_nothing():
    w = SlipWatch(2.0, 0.008)
    assert _feed(w, DOWN, (0.0, 0.0, 7.0), judged=False) is None  # the probe presses down
    assert w.top == NONE  # and leaves no span behind
    for off in (SlipWatch(None, 0.008), SlipWatch(2.0, None)):
        assert not off.enabled and _feed(off, DOWN, (0.0, 0.0, 30.0)) is None
        assert off.compiled_constants()["slip_n"] >= NONE


def test_the_message_gives_the_descent_and_the_press():
    w = SlipWatch(2.0, 0.008)
    msg = None
    for z in DOWN:
        msg = msg or w.note(True, float(z), np.array([0.0, 0.0, 4.8]))
    assert msg is not None and "8.1 mm down" in msg and "4.8 N" in msg
    assert w.packed_state()["slip_top"] == pytest.approx(0.03)
    w.unpack_state({"slip_top": NONE})
    assert w.top == NONE


def test_the_offline_scores_cross_one_where_the_online_watch_aborts():
    f = np.tile((0.3, 0.0, 3.0), (301, 1))
    f[50] = (0.0, 0.0, 0.5)  # a tick that lets go
    f[200:210] = (3.0, 0.0, 3.0)  # and a sideways stretch
    w = SlipWatch(2.0, 0.004)
    online = _feed(w, DOWN, f)
    s = SlipWatch(2.0, 0.004).scores(DOWN, f)
    assert online == int(np.flatnonzero(s > 1.0)[0])
    assert np.isneginf(s[50]) and np.isneginf(s[200:210]).all()
    assert s[51] == 0.0 and s[210] == 0.0  # each span starts from its own first tick
    assert np.isneginf(SlipWatch(None, 0.004).scores(DOWN, f)).all()
