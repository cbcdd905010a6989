"""The robosuite arm scene: its parameters and rotations everywhere, its physics where robosuite
is installed (the ``arm`` extra's own environment, docs/arms.md)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tadmp.errors import ConfigError
from tadmp.sim.arm import ArmPegInHoleEnv, ArmScene, _down, _quat, _rotvec

HAS_ROBOSUITE = importlib.util.find_spec("robosuite") is not None


@pytest.mark.parametrize("seed", range(5))
def test_down_points_z_down_by_the_smallest_turn(seed: int) -> None:
    R = Rotation.random(random_state=seed).as_matrix()
    D = _down(R)
    np.testing.assert_allclose(D[:, 2], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(D @ D.T, np.eye(3), atol=1e-12)
    turn = Rotation.from_matrix(D @ R.T).magnitude()
    assert turn == pytest.approx(math.acos(float(-R[2, 2])), abs=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_quaternion_and_rotation_vector_match_scipy(seed: int) -> None:
    rot = Rotation.random(random_state=seed)
    R = rot.as_matrix()
    q = _quat(R)
    assert abs(float(q @ rot.as_quat())) == pytest.approx(1.0, abs=1e-12)  # q or -q
    np.testing.assert_allclose(_rotvec(R), rot.as_rotvec(), atol=1e-9)


@pytest.mark.skipif(HAS_ROBOSUITE, reason="robosuite is installed here")
def test_without_robosuite_the_error_says_how_to_get_it() -> None:
    with pytest.raises(ConfigError, match=r"pip install -e \"\.\[arm\]\""):
        ArmPegInHoleEnv(ArmScene())


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
@pytest.mark.parametrize("robot", ["panda", "ur5e"])
def test_arm_at_rest_reads_no_force_and_a_push_reads_as_pushed(robot: str) -> None:
    env = ArmPegInHoleEnv(ArmScene.for_robot(robot), seed=0)
    start = np.add(env.scene.goal, [0.0, 0.0, 0.05])
    obs = env.reset(start)
    assert np.linalg.norm(obs.position - start) < 2e-3  # the OSC's sag, a millimetre or so
    np.testing.assert_allclose(obs.orientation, [0, 0, 0, 1], atol=5e-3)
    assert np.all(env.stiffness > 300.0)
    rest = np.mean([env.step(start).force for _ in range(200)], axis=0)
    assert np.linalg.norm(rest) < 0.2  # weight of gripper and peg compensated, tared
    stage, contact, depth, *_ = env.truth_row()
    assert (stage, contact) == (0, False) and depth == pytest.approx(-0.02, abs=3e-3)
    # a known push on the peg reads as that force, in the world frame, with its sign
    d = env.data
    for _ in range(300):
        d.xfrc_applied[env.peg_body, :3] = [0.0, 2.0, 0.0]
        obs = env.step(start)
    d.xfrc_applied[env.peg_body] = 0.0
    np.testing.assert_allclose(obs.force, [0.0, 2.0, 0.0], atol=0.4)


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_panda_touches_the_rim_presses_and_drops_into_the_hole() -> None:
    """Seconds of contact: down onto the rim 2 mm off the hole, a press, then over the hole."""
    env = ArmPegInHoleEnv(ArmScene(robot="panda"), seed=1)
    goal = np.array(env.scene.goal)
    above = goal + np.array([0.002, 0.0, 0.035])  # the tip 5 mm above the top, 2 mm off: on the rim
    env.reset(above)
    sp = above.copy()
    touched = None
    for i in range(4000):
        sp[2] = above[2] - 5e-3 * i * env.control_dt  # 5 mm/s down
        obs = env.step(sp)
        if env.in_contact() and obs.force[2] > 1.0:
            touched = obs.position.copy()  # where the tool is: the setpoint lags it moving
            break
    assert touched is not None and env.truth_row()[0] == 1  # alignment: on the rim
    k = env.stiffness[2]
    press = touched - [0.0, 0.0, 3.0 / k]  # 3 N by the identified stiffness
    f = np.mean([env.step(press).force for _ in range(800)][-200:], axis=0)
    # the compensated, tared reading of the press: upwards on the tool, a few newtons (the rim
    # touches the peg's edge, off the TCP, so the arm's tilt takes part: not exactly 3 N)
    assert 1.5 < f[2] < 8.0 and np.hypot(f[0], f[1]) < 0.5 * f[2]
    assert env.truth_row()[0] == 1
    for i in range(2000):  # slide over the hole, pressing: the peg drops in
        u = min(1.0, i / 1000)
        obs = env.step(press - [0.002 * u + 0.001 * u, 0.0, 0.0])
        if env.truth_row()[0] == 2:
            break
    assert env.truth_row()[0] == 2 and env.truth_row()[2] > 0.0005
    along, across, turn = env.grasp_drift()
    assert abs(along) < 1e-3 and across < 1e-3 and abs(turn) < 0.02  # held in the fingers


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_a_grasp_the_fingers_cannot_keep_is_refused_with_what_moved() -> None:
    """14 mm off across the Panda's 16 mm pads the peg slides out of the fingers at once."""
    env = ArmPegInHoleEnv(ArmScene(robot="panda", grasp_offset=(0.0, 0.014)), seed=0)
    with pytest.raises(ConfigError, match=r"did not keep the peg .* moved \d+\.\d mm"):
        env.reset(np.add(env.scene.goal, [0.0, 0.0, 0.1]))


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_the_grip_force_sets_each_finger_s_limit_and_holds_the_peg_where_robosuite_s_does_not() -> None:
    import mujoco

    start = None
    held = {}
    for force in (None, 60.0):
        env = ArmPegInHoleEnv(ArmScene.for_robot("ur5e", grip_force=force), seed=0)
        m = env.model
        fingers = [i for i in range(m.nu) if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i).startswith("gripper0_")]
        assert len(fingers) == 2
        limit = np.abs(m.actuator_forcerange[fingers]).max(axis=1)
        np.testing.assert_allclose(limit, 20.0 if force is None else force)  # the Panda hand's 20 N
        start = np.add(env.scene.goal, [0.0, 0.0, 0.1])
        env.reset(start)
        # 8 N along the closing axis at the tip for 0.3 s: how far the peg moves in the fingers
        for _ in range(300):
            tip, f = env.tip(), 8.0 * env.closing_axis()
            env.data.xfrc_applied[env.peg_body, :3] = f
            env.data.xfrc_applied[env.peg_body, 3:] = np.cross(tip - env.data.xipos[env.peg_body], f)
            env.step(start)
        held[force] = env.grasp_drift()[1]
    assert held[60.0] < 2e-3 < held[None]  # the stronger grip keeps it, robosuite's lets it slide


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_the_gripper_holds_the_peg_until_a_push_knocks_it_out_of_the_fingers() -> None:
    env = ArmPegInHoleEnv(ArmScene(robot="panda"), seed=0)
    start = np.add(env.scene.goal, [0.0, 0.0, 0.1])
    env.reset(start)
    assert env.holding and env.peg_tilt() < 1.0
    # across the closing axis at the tip: the Panda hand keeps the peg under 2 N and loses it
    # under 8 N (arm_grasp.py); a harder push sends the loose peg off unstably (MuJoCo's warning)
    across = np.cross([0.0, 0.0, 1.0], env.closing_axis())
    for push, held in ((2.0, True), (8.0, False)):
        for _ in range(600):
            tip, f = env.tip(), push * across
            env.data.xfrc_applied[env.peg_body, :3] = f
            env.data.xfrc_applied[env.peg_body, 3:] = np.cross(tip - env.data.xipos[env.peg_body], f)
            env.step(start)
        assert env.holding is held, push
    assert not ArmPegInHoleEnv(ArmScene(robot="panda", peg_present=False), seed=0).holding


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_a_grip_force_on_fingers_without_a_force_limit_is_refused() -> None:
    with pytest.raises(ConfigError, match="grip_force needs a gripper whose fingers have a force limit"):
        ArmPegInHoleEnv(ArmScene(robot="ur5e", grip_force=60.0))  # the Robotiq 2F-85 has none


PANDA_MODEL = Path(__file__).parents[1] / "files" / "panda_model.npz"
"""A model of three simulated Panda demonstrations: ``python benchmarks/arm_eval.py --robot panda
--out OUT`` writes it as ``OUT/panda/model0_of3/model.npz`` (its SHA-256 begins 4eade7c74067, as
in docs/results/arm_eval_panda.json)."""


@pytest.mark.skipif(not HAS_ROBOSUITE, reason="needs the arm extra (robosuite)")
def test_the_executor_on_the_panda_flags_a_3mm_grasp_offset_at_the_rim_and_the_search_puts_it_in() -> None:
    """The whole online loop on robosuite's arm: its OSC, its flange sensor through the sensor
    model, the peg held by friction; the executor's detector, its rotational search, the resume."""
    from tadmp.model import TaskModel
    from tadmp.sim.case import SimCase, run_case

    model = TaskModel.load(PANDA_MODEL)
    s = run_case(model, SimCase(robot="panda", offset_m=0.003, seed=8200)).summary
    assert s["finite_commands"]
    assert s["success"] and s["status"] == "done", s["message"]
    # flagged where the offset peg meets the rim, in the alignment: after the approach
    assert s["failure_detected"] and s["detection_time_s"] > model.stage_starts[1]
    flag = next(e for e in s["events"] if e["kind"] == "failure")
    assert "during alignment" in flag["message"]
    rec = s["recovery"]
    assert rec["attempted"] and rec["succeeded"] and rec["strategy"] == "rotational"
    assert rec["radius_mm"] < 10.0  # where the offset put the hole, not at the end of the travel
    assert s["stage_accuracy"] > 0.9
    assert s["grasp_drift"]["lateral_mm"] < 2.0  # the fingers kept the peg
