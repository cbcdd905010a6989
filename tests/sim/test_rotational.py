"""Grasp yaw in the simulator: the square peg jams beyond the clearance, the default rule finds the
yaw from the torque, and the DMP finishes with the yaw found."""

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tadmp.sim.case import SimCase, run_case
from tadmp.sim.env import PegInHoleEnv, hinge_angles
from tadmp.sim.scene import SceneParams


def _yaw(q):
    x, y, z, w = q
    return math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


def test_torque_is_about_the_tcp_and_gives_where_the_peg_rests():
    # the peg held 3 mm off in x, pressed on the rim: it rests on the strip beyond the hole's
    # edge (17.5 .. 19.5 mm from the hole's axis): the centre of pressure is about 18.5 mm in +x
    env = PegInHoleEnv(SceneParams(grasp_offset=(0.003, 0.0)), seed=0)
    g = np.array(env.scene.goal)
    z = g[2] + 0.04
    obs = env.reset(np.array([g[0], g[1], z]))
    for _ in range(8000):
        if obs.force[2] < 7.0:
            z -= 1e-5
        obs = env.step(np.array([g[0], g[1], z]))
    f, tq = obs.force, obs.torque
    assert f[2] == pytest.approx(7.0, abs=0.5)
    cop = np.array([-tq[1], tq[0]]) / f[2]
    assert cop[0] == pytest.approx(0.0185, abs=0.001) and abs(cop[1]) < 0.001
    # the wrist tilts a little under the one-sided load (rotational compliance): under 0.25 deg
    np.testing.assert_allclose(obs.orientation, [0, 0, 0, 1], atol=2e-3)


def test_orientation_setpoints_turn_the_wrist():
    env = PegInHoleEnv(SceneParams(), seed=0)
    obs = env.reset(np.array([-0.4, 0.0, 0.3]))
    q = np.array([0.0, 0.0, math.sin(math.radians(5) / 2), math.cos(math.radians(5) / 2)])
    for _ in range(500):
        obs = env.step(obs.position.copy(), q)
    assert _yaw(obs.orientation) == pytest.approx(5.0, abs=0.05)
    np.testing.assert_allclose(hinge_angles(q), [0.0, 0.0, math.radians(5)], atol=1e-12)


@pytest.mark.parametrize(("yaw", "offset_m"), [(6.0, 0.0), (-8.0, 0.002)])
def test_a_yawed_grasp_is_recovered_and_the_yaw_found_is_held(teleop_model, yaw, offset_m):
    run = run_case(teleop_model, SimCase(yaw_deg=yaw, offset_m=offset_m, direction_deg=90.0))
    s = run.summary
    assert s["success"], s["message"]
    assert s["failure_detected"] and s["recovery"]["succeeded"]
    found = [e for e in s["events"] if e["kind"] == "recovered"]
    assert found and "rotational search found the hole at yaw" in found[0]["message"]
    assert s["recovery"]["duration_s"] < 15.0
    # the commanded yaw took up the grasp's: the residual lies within the clearance's 3.6 deg
    yaw_cmd = float(found[0]["message"].split("yaw ")[1].split(" deg")[0])
    assert abs(yaw + yaw_cmd) < 3.7


def test_without_recovery_a_yawed_grasp_jams(teleop_model):
    s = run_case(teleop_model, SimCase(yaw_deg=6.0, recovery=False)).summary
    assert not s["success"] and s["failure_detected"]
    assert s["final_depth_mm"] < 1.0


def test_the_rule_takes_the_spiral_when_asked(teleop_model):
    # the paper's spiral cannot find a yawed hole: its radius runs out (a short one here)
    case = SimCase(yaw_deg=6.0, strategy="spiral", recovery_params=(("max_radius", 0.001),))
    s = run_case(teleop_model, case).summary
    assert s["abort_reason"] == "radius_exhausted", s["message"]
    assert "spiral search" in s["message"]
