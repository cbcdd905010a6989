import numpy as np
import pytest

from tadmp import DataError, Demonstration
from tadmp.core.signal import jump_segments
from tadmp.data.streams import align_to, tare_force, unwrap_angles


def test_align_streams_of_different_rates_on_time():
    t = np.arange(0, 1, 0.005)  # 200 Hz clock
    t_src = np.r_[np.arange(0, 1.02, 0.001), 0.5]  # 1 kHz, a few rows longer, one repeated stamp
    vals = np.column_stack([np.sin(t_src), 2 * t_src])
    out = align_to(t, t_src, vals)
    np.testing.assert_allclose(out[:, 0], np.sin(t), atol=1e-6)
    np.testing.assert_allclose(out[:, 1], 2 * t, atol=1e-9)
    with pytest.raises(DataError):
        align_to(t, t_src, vals[:-3])


def test_unwrap_removes_two_pi_jumps():
    true = np.linspace(3.0, 3.4, 50)  # crosses pi
    wrapped = (true + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(np.diff(wrapped))) > 6.0
    out = unwrap_angles(np.column_stack([wrapped, wrapped]))
    np.testing.assert_allclose(out[:, 0], true - 2 * np.pi * (true[0] > np.pi), atol=1e-12)
    assert np.max(np.abs(np.diff(out, axis=0))) < 0.01


def test_tare_removes_a_bias_drift():
    t = np.arange(0, 5, 0.005)
    force = np.zeros((t.size, 3)) + np.array([0.7, -0.3, 1.2])  # this session's bias
    force[t > 2, 2] += 10.0  # contact
    demo = Demonstration(t=t, position=np.zeros((t.size, 3)), velocity=None, force=force)
    tared = tare_force(demo, 0.5)
    np.testing.assert_allclose(tared.force[t < 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(tared.force[t > 2, 2], 10.0)


def test_velocity_is_not_differentiated_across_a_jump():
    t = np.arange(0, 2, 0.005)
    z = 0.5 - 0.01 * t
    z[t >= 1.0] += 0.055  # the logged pose jumps 55 mm in one sample (a frame switch)
    pos = np.column_stack([np.zeros_like(t), np.zeros_like(t), z])
    assert len(jump_segments(t, pos, 2.0)) == 2
    demo = Demonstration(t=t, position=pos, velocity=None, force=np.zeros((t.size, 3)))
    np.testing.assert_allclose(demo.velocity[:, 2], -0.01, atol=1e-6)
