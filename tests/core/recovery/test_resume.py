import numpy as np
import pytest

from tadmp.core.recovery import ResumePolicy
from tadmp.errors import ConfigError

NAMES = ("approach", "alignment", "insertion")
STARTS = np.array([0.0, 17.0, 32.8])


def plan(policy, failure_stage, seated_at=None):
    return policy.plan(stage_names=NAMES, stage_starts=STARTS, failure_stage=failure_stage,
                       p_dmp=np.array([0.1, 0.2, 0.3]), dmp_goal=np.array([0.09, 0.21, 0.2]),
                       p_world=np.array([1.1, 1.2, 1.3]), offset=np.array([0.002, -0.001]),
                       seated_at=seated_at)  # fmt: skip


def test_a_part_left_at_the_goal_s_depth_ends_the_replay_where_the_tool_is():
    for stage in (1, 2):
        p = plan(ResumePolicy("insertion", grace_s=0.5), failure_stage=stage, seated_at=40.0)
        assert p.stage == 2 and p.time == 40.0 and p.hold_xy is None and p.grace_s == 0.5
        assert not p.replays  # seated: from rest, nothing to replay
        np.testing.assert_allclose(p.goal_shift, [0.01, -0.01, 0.0])  # the goal under the tool


def test_a_jam_before_the_resume_stage_replays_it_from_its_start_holding_x_y():
    p = plan(ResumePolicy("insertion", grace_s=0.5), failure_stage=1)
    assert p.stage == 2 and p.time == 32.8 and p.grace_s == 0.5 and p.replays
    np.testing.assert_allclose(p.goal_shift, [0.01, -0.01, 0.0])  # the goal moves under the peg
    np.testing.assert_array_equal(p.hold_xy, [1.1, 1.2])  # where the search found the hole


def test_a_jam_during_the_resume_stage_replays_it_too():
    p = plan(ResumePolicy("insertion"), failure_stage=2)
    assert p.stage == 2 and p.time == 32.8 and p.hold_xy is not None


def test_a_jam_after_the_resume_stage_continues_where_it_paused():
    p = plan(ResumePolicy("alignment"), failure_stage=2)
    assert p.stage == 1 and p.time is None and p.hold_xy is None and not p.replays
    np.testing.assert_allclose(p.goal_shift, [0.002, -0.001, 0.0])  # shifted by the offset found


def test_without_a_resume_stage_the_next_stage_is_replayed():
    assert plan(ResumePolicy(None), failure_stage=0).stage == 1
    assert plan(ResumePolicy(None), failure_stage=2).stage == 2  # the last stage: itself


def test_bad_policies_are_refused():
    with pytest.raises(ConfigError, match="grace_s"):
        ResumePolicy("insertion", grace_s=-1.0)
    with pytest.raises(ConfigError, match="'seating' is not one of"):
        plan(ResumePolicy("seating"), failure_stage=1)
