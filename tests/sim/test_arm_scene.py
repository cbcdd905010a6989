"""The robosuite arm scene's parameters (no robosuite needed)."""

from __future__ import annotations

import pytest

from tadmp.config import SIM
from tadmp.errors import ConfigError
from tadmp.sim.arm_scene import ARM_GRIPPERS, ARMS, TABLE_TOP, ArmScene
from tadmp.sim.scene import SceneParams


def test_scene_geometry_follows_the_paper_and_the_table() -> None:
    s = ArmScene()
    assert s.hole_size == pytest.approx(0.035)
    assert s.z_top == pytest.approx(TABLE_TOP + 0.04)
    assert s.goal[2] == pytest.approx(s.z_top - 0.030)
    # a displaced fixture moves the real top, not the taught goal
    high = s.with_(fixture_dz=0.005)
    assert high.z_top == pytest.approx(s.z_top + 0.005) and high.goal == s.goal


@pytest.mark.parametrize(
    ("change", "word"),
    [({"robot": "kuka"}, "robot"), ({"grasp_offset": (0.02, 0.0)}, "grasp_offset"),
     ({"kp": 0.0}, "kp"), ({"grip_depth": 0.07}, "grip_depth"),
     ({"grasp_yaw": 1.0}, "grasp_yaw"), ({"grip_force": 0.5}, "grip_force")],
)  # fmt: skip
def test_bad_scene_parameters_are_refused_by_name(change: dict, word: str) -> None:
    with pytest.raises(ConfigError, match=word):
        ArmScene(**change).validated()


def test_every_arm_has_a_robosuite_name_and_is_a_choice_of_the_robot_setting() -> None:
    from tadmp.config import settings

    (robot,) = [s for s in settings(SIM) if s.name == "robot"]
    assert robot.choices == ("scene", *ARMS) and robot.default == "scene"
    assert ARMS["ur5e"] == "UR5e" and ARMS["panda"] == "Panda"


def test_a_tilted_grasp_on_an_arm_is_refused() -> None:
    from tadmp.sim.case import SimCase, arm_env

    with pytest.raises(ConfigError, match="tilted grasp"):
        arm_env("panda", SimCase(pitch_deg=2.0), (0.0, 0.0, 0.81))


def test_the_task_sizes_are_tadmp_scene_s() -> None:
    arm, own = ArmScene(), SceneParams()
    for name in ("peg_size", "clearance", "hole_depth", "insertion_depth", "friction", "peg_mass"):
        assert getattr(arm, name) == getattr(own, name)


def test_each_arm_s_scene_has_its_gripper_and_grip_and_changes_over_them() -> None:
    assert set(ARM_GRIPPERS) == set(ARMS)
    ur = ArmScene.for_robot("ur5e")
    assert (ur.robot, ur.gripper, ur.grip_force) == ("ur5e", "PandaGripper", 60.0)
    panda = ArmScene.for_robot("panda", grip_force=40.0)
    assert (panda.gripper, panda.grip_force) == ("default", 40.0)
    with pytest.raises(ConfigError, match="robot must be one of"):
        ArmScene.for_robot("kuka")
