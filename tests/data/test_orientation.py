"""Orientation and torque in recordings (issue 16's first part): every format carries them, signs
are made continuous, and a quaternion that is no rotation is refused with its file and line."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from tadmp import DataError, Demonstration, load_demonstration, save_demonstration
from tadmp.core.rotation import continuous, first_non_unit


def turning_demo(n: int = 400) -> Demonstration:
    """A tool that yaws by 60 deg while it moves down, with a torque about z."""
    t = np.arange(n) * 1e-3
    p = np.column_stack([0.1 + 0 * t, 0 * t, 0.3 - 0.05 * t])
    q = Rotation.from_euler("z", np.linspace(0, 60, n)[:, None], degrees=True).as_quat()
    f = np.column_stack([0 * t, 0 * t, 2.0 + t])
    tau = np.column_stack([0 * t, 0 * t, 0.1 * np.sin(t)])
    return Demonstration(t=t, position=p, velocity=None, force=f, orientation=q, torque=tau)


def test_quaternion_signs_are_made_continuous():
    q = Rotation.from_euler("x", np.linspace(0, 170, 50)[:, None], degrees=True).as_quat()
    flipped = q.copy()
    flipped[7:23] *= -1
    flipped[31] *= -1
    out = continuous(flipped * 1.003)  # and slightly off unit norm
    np.testing.assert_allclose(out, q, atol=1e-12)
    assert np.all(np.einsum("ij,ij->i", out[1:], out[:-1]) > 0)
    demo = turning_demo()
    again = demo.replace(orientation=-demo.orientation)  # the other sign throughout
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", again.orientation, demo.orientation)),
                               1.0, atol=1e-12)  # fmt: skip


def test_non_unit_quaternions_are_found():
    q = np.tile([0.0, 0.0, 0.0, 1.0], (5, 1))
    assert first_non_unit(q) is None
    q[3] = [0.0, 0.0, 0.0, 0.0]
    assert first_non_unit(q) == 3
    q[1] = [0.0, 0.0, 0.0, 1.02]  # beyond the 1e-2 tolerance
    assert first_non_unit(q) == 1
    q[1] = [0.0, 0.0, 0.0, 1.005]
    assert first_non_unit(q) == 3


@pytest.mark.parametrize("name", ["d.csv", "d.npz", "d.mcap"])
def test_every_format_keeps_orientation_and_torque(tmp_path, name):
    if name.endswith(".mcap"):
        pytest.importorskip("rosbags")
    demo = turning_demo()
    path = tmp_path / name
    save_demonstration(demo, path)
    back = load_demonstration(path)
    np.testing.assert_allclose(back.orientation, demo.orientation, atol=1e-8)
    np.testing.assert_allclose(back.torque, demo.torque, atol=1e-8)
    np.testing.assert_allclose(back.position, demo.position, atol=1e-8)


def test_recordings_without_them_stay_as_they_were(tmp_path):
    demo = turning_demo().replace(orientation=None, torque=None)
    save_demonstration(demo, tmp_path / "d.csv")
    header = (tmp_path / "d.csv").read_text().splitlines()[0]
    assert header == "t,x,y,z,vx,vy,vz,fx,fy,fz"
    back = load_demonstration(tmp_path / "d.csv")
    assert back.orientation is None and back.torque is None


def _csv(tmp_path, rows_q, header="t,x,y,z,fx,fy,fz,qx,qy,qz,qw"):
    lines = [header]
    for i, q in enumerate(rows_q):
        lines.append(f"{i * 1e-3},0.1,0,0.3,0,0,1," + ",".join(str(v) for v in q))
    path = tmp_path / "q.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(("bad", "match"), [
    ((0.0, 0.0, 0.0, 0.0), r"columns qx,qy,qz,qw: norm 0, not a unit quaternion"),
    ((0.0, 0.0, 0.0, 2.0), r"columns qx,qy,qz,qw: norm 2, not a unit quaternion"),
    (("nan", 0.0, 0.0, 1.0), r"column 'qx': 'nan' is not finite"),
])  # fmt: skip
def test_a_quaternion_that_is_no_rotation_names_the_file_line_and_columns(tmp_path, bad, match):
    rows = [(0.0, 0.0, 0.0, 1.0)] * 12
    rows[6] = bad
    path = _csv(tmp_path, rows)
    with pytest.raises(DataError, match=match) as err:
        load_demonstration(path)
    assert "q.csv" in str(err.value) and "line 8" in str(err.value)  # header, then rows 0..6


def test_partial_orientation_or_torque_columns_are_refused(tmp_path):
    path = _csv(tmp_path, [(0.0, 0.0, 1.0)] * 12, header="t,x,y,z,fx,fy,fz,qx,qy,qw")
    with pytest.raises(DataError, match=r"orientation columns must be all of"):
        load_demonstration(path)
    with pytest.raises(DataError, match="orientation must have shape"):
        turning_demo().replace(orientation=np.zeros((400, 3)))
    with pytest.raises(DataError, match="orientation at sample 0 has norm 0"):
        turning_demo().replace(orientation=np.zeros((400, 4)))
