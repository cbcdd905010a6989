"""Sensor frame, tool gravity and tare (tadmp.data.wrench) against a forward model built on scipy."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tadmp.core.rotation import as_matrix as quaternion_matrix
from tadmp.data.wrench import GRAVITY, SensorModel
from tadmp.errors import ConfigError, DataError

# the stand-in: the tool points down, the sensor turned 30 deg about the tool axis,
# a bias of (3, -2, 5) N and a 1.2 kg tool with its centre of mass 80 mm out along the tool axis
DOWN = Rotation.from_euler("x", 180, degrees=True)
SENSOR = Rotation.from_euler("z", 30, degrees=True)
BIAS = np.array([3.0, -2.0, 5.0, 0.1, -0.2, 0.05])
MASS, COM, OFFSET = 1.2, np.array([0.0, 0.0, 0.08]), np.array([0.0, 0.0, -0.05])


def reading(f_env, tau_env_tcp, tcp):
    """What the sensor reads (the module's convention, written with scipy): tcp a Rotation."""
    R_ws = (tcp * SENSOR).as_matrix()
    R_wt = tcp.as_matrix()
    w = MASS * GRAVITY
    # the environment's torque about the sensor's origin: tau_tcp - (R_wt o) x f
    tau_s_world = tau_env_tcp - np.cross(R_wt @ OFFSET, f_env)
    f_s = R_ws.T @ (f_env + w) + BIAS[:3]
    tau_s = R_ws.T @ (tau_s_world + np.cross(R_ws @ COM, w)) + BIAS[3:]
    return f_s, tau_s


def sensor(bias=BIAS):
    return SensorModel(frame="tool", rotation=SENSOR.as_quat(), offset_m=OFFSET, tool_mass_kg=MASS,
                       tool_com_m=COM, bias=bias)  # fmt: skip


def test_quaternion_matrix_equals_scipy():
    q = Rotation.random(50, random_state=3).as_quat()
    q[::2] *= 3.7  # not normalised: normalised first
    np.testing.assert_allclose(quaternion_matrix(q), Rotation.from_quat(q).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quaternion_matrix(q[0]), Rotation.from_quat(q[0]).as_matrix(),
                               atol=1e-12)  # fmt: skip
    with pytest.raises(DataError, match="non-zero norm"):
        quaternion_matrix(np.zeros(4))


def test_the_environments_wrench_comes_back_from_the_reading():
    rng = np.random.default_rng(0)
    tcps = Rotation.random(20, random_state=1) * DOWN
    f_env = rng.normal(0, 10, (20, 3))
    tau_env = rng.normal(0, 1, (20, 3))
    raw = [reading(f, tau, tcp) for f, tau, tcp in zip(f_env, tau_env, tcps, strict=True)]
    f_s, tau_s = (np.array(x) for x in zip(*raw, strict=True))
    s, q = sensor(), tcps.as_quat()
    np.testing.assert_allclose(s.force(f_s, q), f_env, atol=1e-9)
    np.testing.assert_allclose(s.torque(f_s, tau_s, q), tau_env, atol=1e-9)
    fast = np.array([s.force_one(f, tuple(qq)) for f, qq in zip(f_s, q, strict=True)])
    np.testing.assert_allclose(fast, s.force(f_s, q), atol=1e-12)
    fast_tau = np.array([s.torque_one(tau, tuple(qq), s.force_one(f, tuple(qq)))
                         for f, tau, qq in zip(f_s, tau_s, q, strict=True)])  # fmt: skip
    np.testing.assert_allclose(fast_tau, tau_env, atol=1e-9)


@pytest.mark.parametrize("frame", ["world", "tool"])
@pytest.mark.parametrize("offset", [np.zeros(3), np.array([0.01, -0.02, 0.12])])
def test_the_per_tick_torque_equals_the_reference(frame, offset):
    rng = np.random.default_rng(4)
    s = SensorModel(frame=frame, rotation=SENSOR.as_quat(), offset_m=offset, tool_mass_kg=MASS,
                    tool_com_m=np.array([0.01, 0.0, 0.05]), bias=rng.normal(size=6))  # fmt: skip
    for q in Rotation.random(10, random_state=7).as_quat():
        f, tau = rng.normal(0, 10, 3), rng.normal(0, 1, 3)
        qq = q if frame == "tool" else None
        want = s.torque(f, tau, qq)
        np.testing.assert_allclose(s.torque_one(tau, tuple(q), s.force_one(f, tuple(q))), want,
                                   atol=1e-12)  # fmt: skip


def test_the_forward_reading_is_the_convention():
    s = sensor()
    rng = np.random.default_rng(5)
    for tcp in Rotation.random(5, random_state=6):
        f_env = rng.normal(0, 10, 3)
        f_s, tau_s = s.reading(f_env, tcp.as_quat())
        want_f, want_tau = reading(f_env, np.zeros(3), tcp)
        np.testing.assert_allclose(f_s, want_f, atol=1e-12)
        np.testing.assert_allclose(tau_s, want_tau, atol=1e-12)


def test_tare_finds_the_bias_from_a_still_tool_hanging_free():
    tcp = DOWN * Rotation.from_euler("y", 3, degrees=True)
    f_s, tau_s = reading(np.zeros(3), np.zeros(3), tcp)
    noise = np.random.default_rng(2).normal(0, 0.05, (200, 3))
    q = np.tile(tcp.as_quat(), (200, 1))
    untared = sensor(bias=np.zeros(6))
    raw = np.linalg.norm(untared.force(f_s, tcp.as_quat()))
    assert raw > 5.0  # the bias reads as a force
    tared = untared.tare(f_s + noise, np.tile(tau_s, (200, 1)), q)
    np.testing.assert_allclose(tared.bias, BIAS, atol=0.02)
    assert np.linalg.norm(tared.force(f_s, tcp.as_quat())) < 0.02
    np.testing.assert_allclose(tared.torque(f_s, tau_s, tcp.as_quat()), 0.0, atol=1e-3)
    # then a press of 10 N on the tool reads as 10 N up, in the world frame
    f_p, _ = reading(np.array([0.0, 0.0, 10.0]), np.zeros(3), tcp)
    np.testing.assert_allclose(tared.force(f_p, tcp.as_quat()), [0, 0, 10.0], atol=0.02)


def test_the_tools_weight_is_removed_at_any_orientation_without_a_tare():
    s = sensor()
    for tcp in Rotation.random(5, random_state=4):
        f_s, _ = reading(np.zeros(3), np.zeros(3), tcp)
        np.testing.assert_allclose(s.force(f_s, tcp.as_quat()), 0.0, atol=1e-9)
    # without the mass the weight (11.8 N) stays in the reading
    light = SensorModel(frame="tool", rotation=SENSOR.as_quat(), bias=BIAS)
    f_s, _ = reading(np.zeros(3), np.zeros(3), DOWN)
    np.testing.assert_allclose(light.force(f_s, DOWN.as_quat()), MASS * GRAVITY, atol=1e-9)


def test_the_world_frame_only_removes_bias_and_weight():
    s = SensorModel(tool_mass_kg=1.0, bias=np.r_[1.0, 2.0, 3.0, 0, 0, 0])
    np.testing.assert_allclose(s.force(np.array([1.0, 2.0, 3.0 - 9.81])), 0.0, atol=1e-12)
    np.testing.assert_allclose(s.force_one(np.array([1.0, 2.0, 3.0 - 9.81]), None), 0.0, atol=1e-12)
    assert SensorModel().identity and not s.identity


def test_bad_sensor_descriptions_are_refused():
    with pytest.raises(ConfigError, match="wrench_frame must be one of"):
        SensorModel(frame="base")
    with pytest.raises(ConfigError, match="unit quaternion"):
        SensorModel(frame="tool", rotation=np.array([0.0, 0.0, 0.5, 0.5]))
    with pytest.raises(ConfigError, match="tool_mass_kg"):
        SensorModel(tool_mass_kg=-1.0)
    with pytest.raises(ConfigError, match="tool_com_m"):
        SensorModel(tool_com_m=np.array([0.0, np.nan, 0.0]))
    with pytest.raises(DataError, match="needs the TCP's orientation"):
        SensorModel(frame="tool").force(np.zeros(3))
    with pytest.raises(DataError, match="at least one"):
        SensorModel().tare(np.zeros((0, 3)))
