"""The simulated case: one type for the API, the command line and the evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from tadmp.sim.case import SimCase


@pytest.mark.parametrize("mm", [0.0, 0.2, 0.7, 1.1, 3.0, 6.0, 0.123456789, 8.0])
def test_millimetres_convert_as_the_command_line_does_and_read_back(mm):
    case = SimCase.in_mm(offset_mm=mm, goal_mm=(-400.0 + mm, -100.0, 200.0), yaw_deg=2.0)
    # the metres are those of `mm * 1e-3`, bit for bit (the simulated outcome depends on them)
    assert case.offset_m == mm * 1e-3
    assert case.goal == tuple(np.array([-400.0 + mm, -100.0, 200.0]) * 1e-3)
    # and the millimetres read back as given, for grouping results by them
    assert case.offset_mm == mm
    assert case.goal_mm == (-400.0 + mm, -100.0, 200.0)
    assert case.yaw_deg == 2.0


def test_a_case_without_a_goal_keeps_the_models():
    case = SimCase.in_mm(offset_mm=3.0)
    assert case.goal is None and case.goal_mm is None
    with pytest.raises(TypeError):
        SimCase.in_mm(offset_mm=1.0, radius=2.0)  # no such field


def test_the_scenes_failure_is_named_by_the_case_and_converts_from_millimetres():
    from tadmp.sim.case import SCENE_FAILURES

    cases = {
        "no_peg": SimCase(peg=False, debris_m=0.01),  # an empty gripper hides the rest
        "dropped": SimCase(drop_s=5.0, debris_m=0.01),  # so does a part that drops
        "slip": SimCase(grip_n=3.0, debris_m=0.01),  # and one that slides in the fingers
        "blocked": SimCase.in_mm(debris_mm=15.0, fixture_dz_mm=2.0),
        "fixture_high": SimCase.in_mm(fixture_dz_mm=5.0),
        "fixture_low": SimCase.in_mm(fixture_dz_mm=-8.0),
        "tilt": SimCase(pitch_deg=3.0),
        "light_contact": SimCase.in_mm(offset_mm=3.0, press_limit_n=4.0),
    }
    assert set(cases) == set(SCENE_FAILURES)
    for name, case in cases.items():
        assert case.failure == name
    assert SimCase.in_mm(offset_mm=3.0, yaw_deg=2.0).failure is None  # a search recovers those
    # a press limit alone, or with an offset within the clearance, leaves the part able to go in
    assert SimCase.in_mm(offset_mm=0.5, press_limit_n=4.0).failure is None
    case = SimCase.in_mm(fixture_dz_mm=-8.0, debris_mm=15.0)
    assert case.fixture_dz_m == -8.0e-3 and case.debris_m == 15.0e-3


def test_the_sensed_stage_changes_once_per_boundary_in_a_nominal_run(teleop_model):
    """The stage sequencer (ExecutorConfig.stage_dwell_s): the classifier's per-sample stage
    flickers at the boundaries; the sensed one goes through the three stages in order."""
    from tadmp.sim.case import run_case

    def changes(**settings):
        run = run_case(teleop_model, SimCase(executor_settings=tuple(settings.items())))
        stage = run.log["stage"].astype(int)
        assert run.summary["success"]
        return int(np.count_nonzero(np.diff(stage))), [e.kind for e in run.log.events]

    n, kinds = changes()
    assert n == 2 and "stage_back" not in kinds
    raw, _ = changes(stage_dwell_s=0.0, stage_back_dwell_s=0.0)  # the paper: per sample
    assert raw > 2


def test_a_part_dropped_in_the_approach_is_named_and_no_search_starts(teleop_model):
    """The tool grows lighter by the peg's weight, far under any contact force: the payload
    watch names it, before any contact, and the run is no success."""
    from tadmp.config import EXECUTOR
    from tadmp.sim.case import run_case

    run = run_case(teleop_model, SimCase(drop_s=5.0, seed=21))
    s = run.summary
    assert s["abort_reason"] == "part_dropped" and not s["success"]
    assert not s["recovery"]["attempted"]
    assert 5.0 + EXECUTOR.drop_hold_s <= s["detection_time_s"] <= 5.0 + 0.6
    assert s["max_force_n"] < 0.5 * float(teleop_model.detector.max_force_n_)
    # without the watch the part is simply gone: nothing touches, and the probe below the goal
    # finds nothing either
    off = run_case(teleop_model, SimCase(drop_s=5.0, seed=21,
                                         executor_settings=(("drop_force_n", None),)))  # fmt: skip
    assert off.summary["abort_reason"] == "no_contact" and not off.summary["success"]
    assert "probe" in [e["kind"] for e in off.summary["events"]]
    assert not off.summary["recovery"]["attempted"]


def test_a_part_dropped_after_the_first_contact_is_found_at_the_goal_and_a_press_is_not(teleop_model):
    """Lost in the alignment, after the first contact: the empty tool follows the replay to the
    goal, 1.8 N lighter, and the probe below it meets nothing: part_dropped, no search, no
    success (it used to end done, short). Debris 0.7 mm over the insertion depth holds the
    part pressed at the goal, lighter by the press: the probe's press grows, and it is done."""
    from tadmp.sim.case import run_case

    late = run_case(teleop_model, SimCase(drop_s=25.0, seed=21)).summary
    assert late["abort_reason"] == "part_dropped" and not late["success"], late["message"]
    assert not late["recovery"]["attempted"]
    assert "lighter at the goal and a probe 15 mm down met nothing" in late["message"]
    assert late["detection_time_s"] > float(teleop_model.dmp.duration_)  # at the goal, not before
    press = run_case(teleop_model, SimCase.in_mm(debris_mm=29.3, seed=21)).summary
    assert press["status"] == "done", press["message"]
    assert "lighter at the goal, and the probe's press grew" in press["message"]


def test_a_lowered_fixture_is_seated_by_the_probe_and_an_empty_gripper_is_named(teleop_model):
    """Nothing touches on the way to the goal in either. Under the lowered fixture's part the
    probe finds the hole's floor, 2 mm (the scene's floor below the insertion depth) plus the
    fixture's 5 mm further down: done, and a success of the simulator's ground truth; under an
    empty gripper it finds nothing: no_contact, and no search."""
    from tadmp.sim.case import run_case

    low = run_case(teleop_model, SimCase.in_mm(fixture_dz_mm=-5.0, seed=21)).summary
    assert low["status"] == "done" and low["success"], low["message"]
    kinds = [e["kind"] for e in low["events"]]
    assert "probe" in kinds and not low["recovery"]["attempted"]
    assert "nothing was felt until the probe touched" in low["message"]  # its touch is its own
    below = float(low["message"].split("probe touched ")[1].split(" mm")[0])
    assert 7.0 <= below <= 8.0, low["message"]
    empty = run_case(teleop_model, SimCase(peg=False, seed=21)).summary
    assert empty["abort_reason"] == "no_contact" and not empty["recovery"]["attempted"]
    # with a 3 mm grasp offset the part lands on the lowered surface, 5 mm under the demonstrated
    # contact; the search finds the hole, the replay ends 5 mm short, and the probe seats it
    both = run_case(teleop_model, SimCase.in_mm(fixture_dz_mm=-5.0, offset_mm=3.0, seed=21)).summary
    assert both["status"] == "done" and both["success"], both["message"]
    assert both["recovery"]["succeeded"] and "first contact 4.9 mm lower" in both["message"]
    assert both["final_depth_mm"] > 31.0  # on the floor, 2 mm under the insertion depth


def test_a_part_that_slips_on_the_rim_is_named_before_it_ends_short(teleop_model):
    """A 3 mm grasp offset puts the part on the rim; a 3 N grip lets it slide up in the fingers
    under the press, at a force no higher than the demonstration's: the slip watch names it and
    no search starts. Without the watch it slides on, and the run ends short of its depth."""
    from tadmp.config import EXECUTOR
    from tadmp.sim.case import run_case

    peak = float(teleop_model.detector.max_force_n_)
    case = SimCase.in_mm(offset_mm=3.0, grip_n=3.0, seed=21)
    s = run_case(teleop_model, case).summary
    assert s["abort_reason"] == "part_slipped" and not s["recovery"]["attempted"]
    assert s["max_force_n"] < peak
    assert 1e3 * EXECUTOR.slip_depth_m <= s["grasp_drift"]["axial_mm"] <= 12.0
    off = run_case(teleop_model, SimCase.in_mm(offset_mm=3.0, grip_n=3.0, seed=21,
                                               executor_settings=(("slip_depth_m", None),)))  # fmt: skip
    assert not off.summary["success"] and off.summary["grasp_drift"]["axial_mm"] > 15.0


def test_a_part_that_meets_the_hole_at_once_replays_the_insertion_from_there(teleop_model):
    """A 1 mm grasp offset at 45 deg cancels most of the demonstrated aim: the part touches the
    rim's edge and drops into the hole's mouth where the demonstration began its slide. The
    entry watch resumes the insertion there, seconds early, and the sensed stage follows the
    ground truth; without it the replay's alignment runs on in the hole, read as the approach.
    2 mm off, the part goes in without touching anything: not judged, as before."""
    from tadmp.sim.case import run_case

    case = dict(offset_mm=1.0, direction_deg=45.0, seed=11, strategy="auto")
    on = run_case(teleop_model, SimCase.in_mm(**case)).summary
    off = run_case(teleop_model, SimCase.in_mm(**case, executor_settings=(("entry_depth_m", None),))).summary
    assert on["success"] and off["success"]
    assert [e["kind"] for e in on["events"]] == ["entered", "done"]
    assert on["stage_accuracy"] > 0.95 and off["stage_accuracy"] < 0.85
    assert on["duration_s"] < off["duration_s"] - 10.0
    untouched = run_case(teleop_model, SimCase.in_mm(**{**case, "offset_mm": 2.0})).summary
    assert untouched["success"] and "entered" not in [e["kind"] for e in untouched["events"]]


def test_a_blocked_hole_is_named_before_the_press_passes_one_and_a_half_demonstrated(teleop_model):
    """Debris 15 mm down: deep below the first contact the detector judges the insertion alone
    (insertion_alone_m, on by default), so the jam is named under 1.5 times the demonstration's
    largest |F|, without a search; the transition rule everywhere lets the press pass that."""
    from tadmp.sim.case import run_case

    limit = 1.5 * float(teleop_model.detector.max_force_n_)
    s = run_case(teleop_model, SimCase.in_mm(debris_mm=15.0, seed=21)).summary
    assert s["abort_reason"] == "blocked" and not s["recovery"]["attempted"], s["message"]
    assert s["max_force_n"] < limit
    off = run_case(teleop_model, SimCase.in_mm(debris_mm=15.0, seed=21,
                                               executor_settings=(("insertion_alone_m", None),)))  # fmt: skip
    assert off.summary["abort_reason"] == "blocked" and off.summary["max_force_n"] > limit


def test_a_part_sliding_deep_under_a_firmer_grip_is_a_slip_not_a_jam(teleop_model):
    """A 6 N grip, 3 mm off: the part slides up in the fingers until the tool is deep below the
    first contact, where the deep rule (insertion_alone_m) flags the press; the tool is still
    going down, so it is no jam (blocked) and the slip watch names it."""
    from tadmp.sim.case import run_case

    s = run_case(teleop_model, SimCase.in_mm(offset_mm=3.0, grip_n=6.0, seed=21)).summary
    assert s["abort_reason"] == "part_slipped" and not s["recovery"]["attempted"], s["message"]


def test_a_part_on_the_rim_under_a_light_press_is_flagged_by_progress_and_searched(teleop_model):
    """A controller that clips its force below the demonstration's largest, the part on the
    rim: no force threshold sees it; the progress watch does, at the demonstrated alignment's
    end plus its slack, and the search that cause calls for finds the hole."""
    from tadmp.config import EXECUTOR
    from tadmp.sim.case import run_case

    peak = float(teleop_model.detector.max_force_n_)
    case = SimCase.in_mm(offset_mm=3.0, press_limit_n=0.8 * peak, seed=21)
    run = run_case(teleop_model, case)
    s = run.summary
    assert s["max_force_n"] < peak  # never harder than demonstrated
    assert s["success"] and s["recovery"]["succeeded"]
    first = next(e for e in s["events"] if e["kind"] == "failure")
    assert first["message"].startswith("no progress in alignment")
    due = float(teleop_model.stage_starts[2]) + EXECUTOR.progress_slack_s
    assert due < s["detection_time_s"] < due + 0.1
    off = run_case(teleop_model, SimCase.in_mm(offset_mm=3.0, press_limit_n=0.8 * peak, seed=21,
                                               executor_settings=(("progress_slack_s", None),)))  # fmt: skip
    assert off.summary["abort_reason"] == "goal_not_reached"  # unflagged until the motion ended
    assert not off.summary["failure_detected"]


def test_a_part_wedged_by_a_tilted_grasp_is_tilted_upright_and_goes_in(teleop_model):
    """A 5 deg grasp pitch, replayed through the demonstrated alignment (the entry watch off),
    wedges the part between the walls short of its depth: the side force names it wedged, and
    the tilt search, yielding to the walls' moment, tilts the tool about -5 deg and the part goes
    in. Without the wedge rule the run ends goal_not_reached. With the entry watch on (the
    default) the part drops into the hole's mouth early and the insertion resumes from there; it
    wedges 1.1 mm short, under a press faded below the contact force, and the tilt search frees
    it all the same."""
    from tadmp.sim.case import run_case

    no_entry = (("entry_depth_m", None),)
    s = run_case(teleop_model, SimCase.in_mm(pitch_deg=5.0, seed=21, executor_settings=no_entry)).summary
    assert s["success"] and s["recovery"]["strategy"] == "tilt" and s["recovery"]["succeeded"]
    assert any("the part is wedged" in e["message"] for e in s["events"])
    assert s["final_depth_mm"] > 29.0
    off = run_case(teleop_model, SimCase.in_mm(pitch_deg=5.0, seed=21,
                                               executor_settings=(*no_entry, ("wedge_ratio", None))))  # fmt: skip
    assert off.summary["abort_reason"] == "goal_not_reached" and not off.summary["success"]
    default = run_case(teleop_model, SimCase.in_mm(pitch_deg=5.0, seed=21)).summary
    assert default["success"] and default["recovery"]["strategy"] == "tilt"
    kinds = [e["kind"] for e in default["events"]]
    assert kinds.index("entered") < kinds.index("failure") < kinds.index("recovered")
    assert default["final_depth_mm"] > 29.0
