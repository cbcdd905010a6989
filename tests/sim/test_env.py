"""Contract tests of the simulator, parametrised over scenarios."""

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tadmp.errors import ConfigError
from tadmp.sim.env import PegInHoleEnv, SensorParams
from tadmp.sim.scene import SceneParams, build_scene_xml

GOAL = np.array(SceneParams().goal)


def scripted_insertion(env, speed=0.01, t_max=6.0):
    """Straight down from 20 mm above the hole to full insertion at `speed` (m/s)."""
    start = GOAL + np.array([0, 0, 0.05])
    obs = env.reset(start)
    rows = []
    while env.t < t_max:
        z = max(start[2] - speed * env.t, GOAL[2])
        obs = env.step(np.array([GOAL[0], GOAL[1], z]))
        g = env.ground_truth()
        rows.append((env.t, *obs.position, *obs.force, g.stage, g.depth, g.contact))
    return np.array(rows)


SCENARIOS = {
    "nominal": SceneParams(),
    "offset_3mm": SceneParams(grasp_offset=(0.003, 0.0)),
    "offset_diag": SceneParams(grasp_offset=(0.002, -0.002)),
    "yaw_and_friction": SceneParams(grasp_yaw=0.02, friction=0.5),
    "shifted_goal": SceneParams(goal=(-0.4, -0.1, 0.2)),
    "rigid_orientation": SceneParams(rot_stiffness=None),
}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_no_nan_and_bounded(name):
    sc = SCENARIOS[name]
    env = PegInHoleEnv(sc, seed=0)
    global GOAL
    GOAL = np.array(sc.goal)
    rows = scripted_insertion(env, t_max=4.0)
    GOAL = np.array(SceneParams().goal)
    assert np.all(np.isfinite(rows))
    assert np.max(np.abs(rows[:, 4:7])) < 200.0


def test_nominal_insertion_goes_in_with_small_force():
    env = PegInHoleEnv(SceneParams(), SensorParams(noise_n=0.0), seed=0)
    rows = scripted_insertion(env)
    depth = rows[:, 8]
    assert depth[-1] > 0.95 * 0.030
    assert rows[-1, 7] == 2  # insertion
    assert env.max_force < 25.0


def test_three_mm_offset_jams_with_growing_force():
    env = PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0.0)), SensorParams(noise_n=0.0), seed=0)
    rows = scripted_insertion(env, t_max=4.0)
    assert rows[-1, 8] < 0.001  # still on the rim
    assert rows[-1, 7] == 1  # alignment: in contact, never inside
    fz = rows[:, 6]
    t = rows[:, 0]
    late = (t > 2.5) & (t < 3.5)
    slope = np.polyfit(t[late], fz[late], 1)[0]
    assert 10.0 < slope < 30.0  # ~ stiffness x speed = 20 N/s


def test_penetration_under_60_newtons_is_below_half_a_millimetre():
    env = PegInHoleEnv(SceneParams(grasp_offset=(0.004, 0.0)), SensorParams(noise_n=0.0), seed=0)
    sc = env.scene
    env.reset(GOAL + np.array([0, 0, 0.035]))
    z_press = sc.z_top - 60.0 / sc.stiffness[2]  # equilibrium that presses 60 N
    for _ in range(3000):
        env.step(np.array([GOAL[0], GOAL[1], z_press]))
    f = env.true_force()
    assert f[2] == pytest.approx(60.0, rel=0.05)
    g = env.ground_truth()
    assert g.depth < 0.0005


def test_same_seed_same_run_bit_for_bit():
    runs = [scripted_insertion(PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0)), seed=7), t_max=3.0)
            for _ in range(2)]  # fmt: skip
    np.testing.assert_array_equal(runs[0], runs[1])
    other = scripted_insertion(PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0)), seed=8), t_max=3.0)
    assert not np.array_equal(runs[0][:, 4:7], other[:, 4:7])


def test_sensor_is_tared_and_noise_and_bias_apply():
    env = PegInHoleEnv(SceneParams(), SensorParams(noise_n=0.0, bias_n=(0.0, 0.0, 0.5)), seed=0)
    obs = env.reset(GOAL + np.array([0, 0, 0.05]))
    np.testing.assert_allclose(obs.force, [0, 0, 0.5], atol=1e-6)  # weight tared, bias remains
    noisy = PegInHoleEnv(SceneParams(), SensorParams(noise_n=0.2), seed=0)
    fs = np.array([noisy.step(GOAL + np.array([0, 0, 0.05])).force for _ in range(2000)])
    assert np.std(fs[:, 0]) == pytest.approx(0.2, rel=0.1)


def test_scene_geometry_and_bad_parameters():
    sc = SceneParams()
    assert sc.hole_size == pytest.approx(0.035)
    assert sc.z_top == pytest.approx(0.230)
    assert 'mesh="pegmesh"' in build_scene_xml(sc)
    with pytest.raises(ConfigError, match="grasp_offset"):
        PegInHoleEnv(SceneParams(grasp_offset=(0.02, 0.0)))
    with pytest.raises(ConfigError, match="friction"):
        SceneParams(friction=-1).validated()
    assert math.isclose(PegInHoleEnv(sc).control_dt, 0.001)


def test_contact_shortcut_equals_the_full_geom_check():
    """in_contact skips reading the contact list when the table is out of reach: it must agree
    with the full check on every tick, on the rim, in the hole and next to the fixture."""
    env = PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0.0)), seed=0)
    d = env.data

    def full_check():
        return d.ncon > 0 and bool(np.any((d.contact.geom[: d.ncon] != env._table).all(axis=1)))

    seen = set()
    for xy in ((0.0, 0.0), (0.003, 0.0), (0.09, 0.0)):  # in, on the rim, beside the fixture
        env.reset(GOAL + np.array([xy[0], xy[1], 0.05]))
        for i in range(3000):
            z = GOAL[2] + 0.05 - 0.03 * i / 1000
            env.step(np.array([GOAL[0] + xy[0], GOAL[1] + xy[1], z]))
            assert env.in_contact() == full_check()
            row = env.truth_row()
            seen.add((row[1], d.ncon > 0))
    assert (True, True) in seen and (False, False) in seen
    assert (False, True) in seen  # beside the fixture the peg lands on the table: not a contact


def test_islands_off_is_the_same_physics_bit_for_bit():
    """The scene turns MuJoCo's constraint islands off for speed: with one moving body the contact
    solution must not change at all, on the rim and while sliding along it."""
    import mujoco

    env = PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0.0)), SensorParams(noise_n=0.0), seed=0)
    assert env.model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_ISLAND
    on = PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0.0)), SensorParams(noise_n=0.0), seed=0)
    on.model.opt.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_ISLAND)
    start = GOAL + np.array([0.0, 0.0, 0.035])
    forces = []
    for e in (env, on):
        e.reset(start)
        rows = []
        for i in range(2000):  # press on the rim, then circle 2 mm on it
            w = 2 * math.pi * max(i - 800, 0) / 1000
            rows.append(e.step(start + np.array([0.002 * math.sin(w), 0.0, -0.012])).force)
        forces.append(np.array(rows))
    assert env.data.ncon >= 4 and abs(forces[0][-1, 2]) > 5.0  # really in contact
    np.testing.assert_array_equal(forces[0], forces[1])


def test_the_scenes_failures_change_the_geometry_they_name():
    base = SceneParams()
    high = SceneParams(fixture_dz=0.005)
    assert high.z_top == pytest.approx(base.z_top + 0.005)
    xml = build_scene_xml(SceneParams(debris_depth=0.015))
    assert 'name="debris"' in xml and 'name="debris"' not in build_scene_xml(base)
    empty = build_scene_xml(SceneParams(peg_present=False))
    peg = 'mesh="pegmesh" mass="0.18" rgba=".2 .4 .9 '
    assert peg + '.15" contype="0" conaffinity="0"' in empty  # drawn faintly, touches nothing
    assert peg + '1"/>' in build_scene_xml(base)
    assert 'euler="0.01 -0.02 0.0"' in build_scene_xml(SceneParams(grasp_tilt=(0.01, -0.02)))
    for bad, match in (({"fixture_dz": 0.03}, "fixture_dz"),
                       ({"debris_depth": base.hole_depth + 1e-3}, "debris_depth"),
                       ({"grasp_tilt": (0.3, 0.0)}, "grasp_tilt"),
                       ({"grasp_tilt": (0.0,)}, "grasp_tilt")):  # fmt: skip
        with pytest.raises(ConfigError, match=match):
            SceneParams(**bad).validated()


def test_debris_stops_the_peg_where_it_lies_and_an_empty_gripper_touches_nothing():
    """The scripted insertion: debris 15 mm below the top stops the tip there; without the peg
    the tool goes down to the goal with no force at all."""
    blocked = PegInHoleEnv(SceneParams(debris_depth=0.015), SensorParams(noise_n=0.0), seed=0)
    rows = scripted_insertion(blocked, t_max=6.0)
    assert rows[:, 8].max() == pytest.approx(0.015, abs=1.5e-3)  # the ground truth's depth
    empty = PegInHoleEnv(SceneParams(peg_present=False), SensorParams(noise_n=0.0), seed=0)
    rows = scripted_insertion(empty, t_max=6.0)
    assert np.abs(rows[:, 4:7]).max() < 0.05 and rows[-1, 3] == pytest.approx(GOAL[2], abs=1e-3)


def test_a_dropped_part_leaves_the_sensor_lighter_by_its_weight_and_touches_nothing():
    """The flange sensor carries the peg's weight (tared at the reset); the drop takes it away,
    and with it every contact (a 3 mm offset: the held peg lands on the rim); a reset gives the
    part back."""
    scene = SceneParams(grasp_offset=(0.003, 0.0), drop_at_s=0.5)
    env = PegInHoleEnv(scene, SensorParams(noise_n=0.0), seed=0)
    held = PegInHoleEnv(scene.with_(drop_at_s=None), SensorParams(noise_n=0.0), seed=0)
    rows, rows_held = scripted_insertion(env, t_max=6.0), scripted_insertion(held, t_max=6.0)
    before, after = rows[:, 0] < 0.45, rows[:, 0] > 0.7
    assert np.abs(rows[before, 4:7]).max() < 0.05  # tared, moving in free space
    weight = scene.peg_mass * 9.81
    np.testing.assert_allclose(rows[after, 4:7].mean(axis=0), [0.0, 0.0, weight], atol=0.05)
    assert not env.holding and held.holding
    assert not rows[after, 9].any() and rows_held[:, 9].any()  # nothing touches once it dropped
    assert np.abs(rows_held[:, 4:7]).max() > 10.0  # the held one jams on the rim
    env.reset(GOAL + np.array([0, 0, 0.05]))
    assert env.holding and env.model.body_mass[env.model.body("peg").id] == scene.peg_mass
    with pytest.raises(ConfigError, match="drop_at_s"):
        SceneParams(drop_at_s=-1.0).validated()


def test_a_grasp_by_friction_slides_under_a_push_past_the_grip_and_stays():
    """The scripted insertion with a 3 mm offset lands on the rim: a rigid grasp presses on, a
    4 N grip slides the part up in the fingers at a force of about grip plus weight, and it
    stays where it slid; a push under the grip only creeps (MuJoCo's dry friction is a soft
    constraint)."""
    scene = SceneParams(grasp_offset=(0.003, 0.0), grip_n=4.0)
    env = PegInHoleEnv(scene, SensorParams(noise_n=0.0), seed=0)
    rows = scripted_insertion(env, t_max=6.0)
    weight = scene.peg_mass * 9.81
    assert env.slipped() > 0.015  # the tool went on down over the part
    # on the rim from 2 s; sliding at the setpoint's 10 mm/s until the palm, 25 mm on
    sliding = rows[(rows[:, 0] > 2.5) & (rows[:, 0] < 4.0)]
    assert sliding[:, 6].mean() == pytest.approx(scene.grip_n + weight, rel=0.1)
    assert rows[-1, 3] < GOAL[2] + 0.025  # the tool is far below where the tip rests
    strong = PegInHoleEnv(scene.with_(grip_n=100.0), SensorParams(noise_n=0.0), seed=0)
    scripted_insertion(strong, t_max=3.0)  # pressed up to 20 N, a fifth of the grip, for 1 s
    assert 0.0 <= strong.slipped() < 0.005
    assert PegInHoleEnv(SceneParams(), SensorParams(noise_n=0.0), seed=0).slipped() == 0.0
