"""The progress watch's rule (tadmp.executor.progress): a sensed stage stalls once the DMP's clock
is past its demonstrated end by the slack and the stage has been sensed for the slack."""

from types import SimpleNamespace

import numpy as np
import pytest

from tadmp.executor.progress import NEVER, ProgressWatch

HELD = 0.006  # m: the tool held that far from the setpoint (over the 5 mm gap)


def _model(starts=(0.0, 10.0, 20.0), duration=25.0):
    return SimpleNamespace(stage_starts=np.array(starts), stage_names=("approach", "alignment", "insertion"),
                           dmp=SimpleNamespace(duration_=duration))  # fmt: skip


def test_each_stage_but_the_last_has_a_limit_on_the_dmps_slowed_clock():
    w = ProgressWatch(_model(), 1.5, slack_s=2.0, gap_m=0.005)
    np.testing.assert_allclose(w.limit[:2], [1.5 * 12.0, 1.5 * 22.0])
    assert w.limit[2] == NEVER  # the last stage ends with the phase: the done test judges it
    np.testing.assert_allclose(w.durations_s, [10.0, 10.0, 5.0])
    off = ProgressWatch(_model(), 1.0, slack_s=None, gap_m=0.005)
    assert not off.enabled and np.all(off.limit == NEVER)
    assert not off.stalled(0, 1e6, HELD)


def test_stalled_past_the_limit_and_only_once_the_stage_was_sensed_for_the_slack():
    w = ProgressWatch(_model(), 1.0, slack_s=2.0, gap_m=0.005)
    w.note(0, 0.0)
    assert not w.stalled(0, 12.0, HELD)  # at the limit: not yet
    assert w.stalled(0, 12.01, HELD)
    assert not w.stalled(0, 12.01, 0.005)  # the tool follows the setpoint: it progresses
    w.note(1, 11.0)  # alignment sensed from 11 s
    assert not w.stalled(1, 22.0, HELD)
    assert w.stalled(1, 22.01, HELD)
    w.note(0, 30.0)  # approach sensed again, long past its end: it has lasted nothing yet
    assert not w.stalled(0, 31.9, HELD)
    assert w.stalled(0, 32.01, HELD)
    w.note(0, 40.0)  # the same stage again: its start stays
    assert w.since == 30.0
    assert not w.stalled(2, 1e6, HELD)  # the last stage never stalls


def test_the_message_says_how_long_the_stage_was_sensed_and_demonstrated():
    w = ProgressWatch(_model(), 2.0, slack_s=2.0, gap_m=0.005)
    w.note(1, 2.0 * 11.0)
    text = w.describe(1, 2.0 * 23.2, 0.0071)
    assert text.startswith("no progress in alignment for 12.2 s; demonstrated 10.0 s")
    assert "3.2 s past its end, the tool held 7.1 mm from the setpoint" in text


def test_the_score_over_a_log_is_one_where_the_online_rule_begins_to_hold():
    w = ProgressWatch(_model(), 1.0, slack_s=2.0, gap_m=0.005)
    t = np.arange(0.0, 25.0, 0.001)
    k = np.where(t < 11.0, 0, 1)
    k[(t >= 23.0) & (t < 23.5)] = 0  # approach sensed again late: not stalled at once
    k[t >= 24.0] = 2
    gap = np.where(t < 22.5, 0.008, 0.002)  # the setpoint catches up with the tool at 22.5 s
    score = w.scores(t, k, gap)
    online = ProgressWatch(_model(), 1.0, slack_s=2.0, gap_m=0.005)
    flags = []
    for ti, ki, gi in zip(t, k, gap, strict=True):
        online.note(int(ki), float(ti))
        flags.append(online.stalled(int(ki), float(ti), float(gi)))
    flags = np.array(flags)
    assert np.array_equal(score > 1.0, flags)
    assert flags.any() and np.isneginf(score[k == 2]).all()
    first = t[np.argmax(flags)]
    assert first == pytest.approx(22.001, abs=1e-9)
    assert not flags[t >= 22.5].any()  # held no more: not stalled


def test_after_a_recovery_the_stages_before_the_resumed_one_are_not_judged():
    w = ProgressWatch(_model(), 1.0, slack_s=2.0, gap_m=0.005)
    w.resumed(1)
    w.note(0, 30.0)  # free flight sensed again after the search: the task had been past it
    assert not w.stalled(0, 40.0, HELD)
    w.note(1, 30.0)
    assert w.stalled(1, 40.0, HELD)
    w.reset()  # a new execution: every stage judged again
    assert w.floor == 0 and w.stalled(0, 40.0, HELD)


def test_a_logs_gap_is_each_position_against_the_command_of_the_tick_before():
    p = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.01], [0.0, 0.0, 0.02]])
    cmd = np.array([[0.0, 0.0, 0.004], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    np.testing.assert_allclose(ProgressWatch.gaps(p, cmd), [0.0, 0.006, 0.02])
