"""Acceptance of the simulator issue: trained once on a simulated teleoperated demonstration."""

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tadmp import TaskModel
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.scene import SceneParams
from tadmp.sim.teleop import teleop_demonstration


@pytest.fixture(scope="module")
def sim_model():
    demo = teleop_demonstration(0)
    return TaskModel.learn(demo, stiffness=np.array(SceneParams().stiffness))


def test_nominal_run(sim_model):
    s = run_case(sim_model, SimCase()).summary
    assert s["success"] and s["status"] == "done"
    assert not s["failure_detected"]
    assert s["stage_accuracy"] >= 0.95
    assert s["final_depth_mm"] >= 0.95 * 30.0


@pytest.mark.parametrize("start", ["same_home", "translated"])
def test_shifted_goal_without_retraining(sim_model, start):
    goal = (-0.400, -0.100, 0.200)
    p0 = None if start == "same_home" else sim_model.dmp.start_ + (np.array(goal) - sim_model.goal)
    s = run_case(sim_model, SimCase(goal=goal), start=p0).summary
    assert s["success"]
    assert not s["failure_detected"]
    assert s["stage_accuracy"] >= 0.95


def test_three_mm_offset_jams_without_recovery_and_recovers_with_it(sim_model):
    off = run_case(sim_model, SimCase(offset_m=0.003, recovery=False)).summary
    assert not off["success"]
    assert off["failure_detected"]
    assert off["final_depth_mm"] < 5.0  # jammed on the rim
    on = run_case(sim_model, SimCase(offset_m=0.003)).summary
    assert on["failure_detected"] and on["recovery"]["attempted"]
    assert on["success"], on["message"]


@pytest.mark.parametrize("direction", [0, 90, 180, 270])
def test_six_mm_offset_recovers_in_four_directions(sim_model, direction):
    s = run_case(sim_model, SimCase(offset_m=0.006, direction_deg=direction)).summary
    assert s["success"], s["message"]
    assert s["recovery"]["succeeded"]
    assert s["max_force_n"] < 60.0


def test_run_log_has_ground_truth_and_figures(sim_model, tmp_path):
    pytest.importorskip("matplotlib")
    from tadmp.eval.figures import run_figures

    run = run_case(sim_model, SimCase(offset_m=0.003))
    for col in ("gt_stage", "gt_depth", "tip_z", "wrist_yaw", "command_yaw"):
        assert col in run.log.columns
    files = run_figures(run.log, tmp_path)
    assert [f.name for f in files] == ["trajectory.png", "forces.png", "stages.png",
                                       "distance.png", "spiral.png", "yaw.png"]  # fmt: skip
    assert all(f.stat().st_size > 10_000 for f in files)


def test_closed_loop_is_deterministic(sim_model):
    case = SimCase(offset_m=0.003, direction_deg=30.0, seed=5)
    a = run_case(sim_model, case).log.array()
    b = run_case(sim_model, case).log.array()
    np.testing.assert_array_equal(a, b)
