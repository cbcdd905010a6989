import numpy as np
import pytest

pytest.importorskip("mujoco")

from tadmp.sim.teleop import teleop_demonstration


@pytest.fixture(scope="module")
def demos():
    return [teleop_demonstration(seed) for seed in (0, 1)]


def test_demonstration_looks_like_the_papers(demos):
    for demo in demos:
        assert 32.0 < demo.duration < 44.0
        ivs = {iv.name: iv.end - iv.start for iv in demo.stage_intervals()}
        assert list(ivs) == ["approach", "alignment", "insertion"]
        assert 14.0 < ivs["approach"] < 20.0
        assert 10.0 < ivs["alignment"] < 20.0
        assert 3.5 < ivs["insertion"] < 7.0
        align = demo.labels == 1
        assert np.median(demo.force[align, 2]) > 2.0  # pressing on the rim while searching
        np.testing.assert_allclose(demo.position[-1], demo.goal, atol=5e-4)


def test_human_like_and_seeded(demos):
    a, b = demos
    assert not np.allclose(a.position[:1000], b.position[:1000])
    again = teleop_demonstration(0)
    np.testing.assert_array_equal(again.position, a.position)
    # tremor: small high-frequency motion on top of the smooth path (free space, first 14 s)
    from scipy.signal import savgol_filter

    y = a.position[:14000, 1]
    wiggle = y - savgol_filter(y, 501, 3)
    assert 2e-6 < np.std(wiggle) < 2e-4


def test_a_recording_with_the_wrench_and_pose_is_a_6dof_recording(demos):
    d = teleop_demonstration(0, record_wrench_and_pose=True)
    np.testing.assert_array_equal(d.position, demos[0].position)  # the same demonstration
    assert d.orientation.shape == (d.n_samples, 4) and d.torque.shape == (d.n_samples, 3)
    np.testing.assert_allclose(np.linalg.norm(d.orientation, axis=1), 1.0, atol=1e-9)
    # pressed on the rim, the contact's moment about the TCP shows in the torque
    pressing = d.labels == 1
    assert np.abs(d.torque[pressing]).max() > 10 * np.abs(d.torque[d.labels == 0]).std()


def test_the_demonstration_carries_the_setpoints_it_sent(demos):
    """Each sample's setpoint is the one in effect when it was measured: the home pose first,
    then each one sent; the impedance holds the tool near it in free space and presses the tool
    above it (a setpoint under the rim) while searching."""
    from tadmp.sim.scene import SceneParams

    d = demos[0]
    assert d.command.shape == (d.n_samples, 3)
    free = d.labels == 0
    assert np.abs(d.command[free] - d.position[free]).max() < 5e-3
    align = d.labels == 1
    k = SceneParams().stiffness[2]
    gap = d.position[align, 2] - d.command[align, 2]  # the setpoint under the tool: the press
    np.testing.assert_allclose(np.median(gap), np.median(d.force[align, 2]) / k, rtol=0.2)
