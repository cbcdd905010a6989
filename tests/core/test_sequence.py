"""The stage sequencer (tadmp.core.sequence) and its compiled twin."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tadmp.core import kernels
from tadmp.core.sequence import StageSequencer, dwell_samples
from tadmp.errors import ConfigError


def test_a_stage_moves_forward_once_it_held_and_blips_are_ignored():
    seq = StageSequencer(forward=3, back=5)
    assert list(seq.sequence([0, 1, 0, 1, 1, 0, 1, 1, 1, 2, 1, 2, 2, 2])) == [
        0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 2,
    ]  # fmt: skip


def test_no_stage_is_skipped_forward():
    assert list(StageSequencer(forward=2, back=4).sequence([2, 2, 2, 2])) == [0, 1, 1, 2]


def test_going_back_waits_longer_and_another_stage_restarts_the_count():
    seq = StageSequencer(forward=1, back=3)
    seq.set_online_state({"seq_stage": 2, "seq_candidate": -1, "seq_count": 0})
    assert [seq.update(k) for k in (1, 2, 1, 1, 1)] == [2, 2, 2, 2, 1]  # 2 interrupted the 1s
    assert seq.stage == 1 and seq.candidate == -1 and seq.count == 0


def test_no_stage_is_skipped_back_and_a_stage_two_back_is_never_a_candidate():
    seq = StageSequencer(forward=1, back=3)
    seq.set_online_state({"seq_stage": 2, "seq_candidate": -1, "seq_count": 0})
    assert [seq.update(0) for _ in range(50)] == [2] * 50  # the approach, after the insertion
    assert seq.candidate == -1 and seq.count == 0
    # it ends the count toward going back one stage, as another stage does
    assert [seq.update(k) for k in (1, 1, 0, 1, 1, 1)] == [2, 2, 2, 2, 2, 1]
    # a one-sample back dwell is the classifier's stage (the paper), wherever it is
    paper = StageSequencer(forward=1, back=1)
    paper.set_online_state({"seq_stage": 2, "seq_candidate": -1, "seq_count": 0})
    assert paper.update(0) == 0


def test_one_sample_dwells_are_the_classifiers_stage():
    stages = np.random.default_rng(0).integers(0, 3, 500)
    assert np.array_equal(StageSequencer(1, 1).sequence(stages), stages)
    # and a longer forward dwell never skips a stage, a one-sample one does
    assert list(StageSequencer(2, 1).sequence([0, 2, 2, 2])) == [0, 0, 1, 1]


def test_dwells_in_seconds_and_bad_ones():
    assert dwell_samples(0.02, 1e-3) == 20 and dwell_samples(0.0, 1e-3) == 1
    assert dwell_samples(0.0004, 1e-3) == 1
    with pytest.raises(ConfigError, match="stage dwell"):
        dwell_samples(-0.1, 1e-3)
    with pytest.raises(ConfigError, match=">= 1 sample"):
        StageSequencer(0, 1)


def test_its_state_round_trips():
    a = StageSequencer(3, 5)
    a.sequence([0, 1, 1])
    b = StageSequencer(3, 5)
    b.set_online_state(a.get_online_state())
    assert [a.update(1), a.update(1)] == [b.update(1), b.update(1)] == [1, 1]


@pytest.mark.skipif(not kernels.AVAILABLE, reason="numba missing")
@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(0, 3), min_size=1, max_size=200), st.integers(1, 6), st.integers(1, 9))
def test_the_compiled_step_is_the_python_one(stages, forward, back):
    ref = StageSequencer(forward, back)
    state = np.array([0.0, -1.0, 0.0])
    for k in stages:
        assert kernels.sequence_step(state, k, float(forward), float(back)) == ref.update(k)
        assert list(state) == [ref.stage, ref.candidate, ref.count]
