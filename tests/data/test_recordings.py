"""CSV, NPZ and labels I/O, and the DataError cases of the core issue."""

import warnings

import numpy as np
import pytest

from tadmp import DataError, Demonstration, load_demonstration, save_demonstration
from tadmp.data.csv import UnitsWarning
from tadmp.data.labels import labels_from_intervals, read_label_goal, read_labels, write_labels

HEADER = "t,x,y,z,vx,vy,vz,fx,fy,fz"


def write(tmp_path, text, name="rec.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def rows(n=20, fmt=lambda i: f"{i * 0.01},0.1,0,{0.3 - i * 1e-3},0,0,-0.1,0,0,1"):
    return "\n".join(fmt(i) for i in range(n))


def test_round_trip_csv_and_npz(tmp_path, demo):
    small = demo.replace(
        t=demo.t[::100], position=demo.position[::100], velocity=demo.velocity[::100],
        force=demo.force[::100], labels=demo.labels[::100],
    )  # fmt: skip
    for name in ("d.csv", "d.npz"):
        save_demonstration(small, tmp_path / name)
        back = load_demonstration(tmp_path / name)
        np.testing.assert_allclose(back.position, small.position, rtol=1e-8)
        np.testing.assert_allclose(back.force, small.force, rtol=1e-8, atol=1e-12)
        assert back.labels.tolist() == small.labels.tolist()
        assert back.stage_names == small.stage_names


def test_velocity_estimated_when_absent(tmp_path):
    t = np.arange(0, 2, 0.005)  # 200 Hz
    z = 0.3 - 0.05 * t**2
    text = "t,x,y,z,fx,fy,fz\n" + "\n".join(f"{a},0,0,{b},0,0,0" for a, b in zip(t, z, strict=True))
    demo = load_demonstration(write(tmp_path, text))
    np.testing.assert_allclose(demo.velocity[5:-5, 2], -0.1 * t[5:-5], atol=1e-6)


def test_labels_yaml_and_any_number_of_stages(tmp_path):
    p = write(tmp_path, HEADER + "\n" + rows(40))
    lab = write(tmp_path, "stages:\n- {name: a, start: 0, end: 0.1}\n- {name: b, start: 0.1, end: 0.2}\n"
                "- {name: c, start: 0.2, end: 0.3}\n- {name: d, start: 0.3, end: 0.39}\n", "l.yaml")  # fmt: skip
    demo = load_demonstration(p, labels=lab)
    assert demo.stage_names == ("a", "b", "c", "d")
    assert demo.samples_per_stage() == {"a": 10, "b": 10, "c": 10, "d": 10}
    write_labels(demo.stage_intervals(), tmp_path / "again.yaml")
    assert [iv.name for iv in read_labels(tmp_path / "again.yaml")] == ["a", "b", "c", "d"]
    assert read_label_goal(tmp_path / "again.yaml") is None


def test_labels_yaml_carries_the_goal_it_is_given(tmp_path):
    p = write(tmp_path, HEADER + "\n" + rows(40))
    lab = write(tmp_path, "stages:\n- {name: a, start: 0, end: 0.2}\n"
                "- {name: b, start: 0.2, end: 0.39}\n", "l.yaml")  # fmt: skip
    demo = load_demonstration(p, labels=lab)
    goal = np.array([0.1, -0.2, 0.810000123])
    write_labels(demo.stage_intervals(), tmp_path / "g.yaml", goal=goal)
    np.testing.assert_allclose(read_label_goal(tmp_path / "g.yaml"), goal, atol=1e-9)
    # the recording's goal is the labels' (without one, its last position)
    again = load_demonstration(p, labels=tmp_path / "g.yaml")
    np.testing.assert_allclose(again.goal, goal, atol=1e-9)
    assert not np.allclose(demo.goal, goal)
    with pytest.raises(DataError, match="goal must be three finite numbers"):
        write_labels(demo.stage_intervals(), tmp_path / "bad.yaml", goal=[0.0, np.nan, 1.0])
    assert not (tmp_path / "bad.yaml").exists()


@pytest.mark.parametrize(
    ("text", "match", "line"),
    [
        ("t,x,y,z,fx,fy\n" + rows(20), r"missing column\(s\) \['fz'\]", 1),
        (HEADER + "\n" + rows(20).replace("0.3,", "nan,", 1), None, None),
        (HEADER + "\n" + rows(20, lambda i: f"{i * 0.01},0.1,{'zero' if i == 5 else 0},0.3,0,0,0,0,0,1"),
         "'zero' is not a number", 7),
        (HEADER + "\n" + rows(20).replace("0.05,", "0.03,", 1), "time must increase", 7),
        (HEADER + "\n" + rows(20).replace("0.05,", "0.04,", 1), "repeats", 7),
        (HEADER + "\n" + rows(3), "too few samples", None),
        (HEADER + "\n" + rows(20).replace("1\n", "inf\n", 1), "not finite", 2),
        ("", "empty file", None),
        ("t,x,y,z,vx,fx,fy,fz\n" + rows(20), "velocity columns", 1),
    ],
)  # fmt: skip
def test_bad_csv_gets_a_data_error_naming_line_and_problem(tmp_path, text, match, line):
    p = write(tmp_path, text)
    with pytest.raises(DataError, match=match) as info:
        load_demonstration(p)
    assert str(p) in str(info.value)
    if line is not None:
        assert f"line {line}" in str(info.value)


@pytest.mark.parametrize(
    ("yaml_text", "match"),
    [
        (
            "stages:\n- {name: a, start: 0, end: 0.1}\n- {name: b, start: 0.05, end: 0.19}\n",
            "overlap",
        ),
        ("stages:\n- {name: a, start: 0, end: 0.05}\n- {name: b, start: 0.1, end: 0.19}\n", "gap"),
        ("stages:\n- {name: a, start: 0, end: 0.1}\n- {name: b, start: 0.1, end: 5.0}\n", "span"),
        (
            "stages:\n- {name: a, start: 0, end: 0.1}\n- {name: a, start: 0.1, end: 0.19}\n",
            "named twice",
        ),
        ("stages:\n- {name: a, start: 0, end: 0.19}\n", "at least 2"),
        ("stages: [oops\n", "not valid YAML"),
        (
            "stages:\n- {name: a, start: x, end: 0.1}\n- {name: b, start: 0.1, end: 0.19}\n",
            "numbers",
        ),
    ],
)
def test_bad_labels(tmp_path, yaml_text, match):
    p = write(tmp_path, HEADER + "\n" + rows(20))
    lab = write(tmp_path, yaml_text, "l.yaml")
    with pytest.raises(DataError, match=match):
        load_demonstration(p, labels=lab)


def test_unknown_stage_column_and_file_type(tmp_path):
    text = (
        HEADER
        + ",stage\n"
        + rows(20, lambda i: f"{i * 0.01},0,0,0,0,0,0,0,0,0,{'a' if i < 10 else 'b'}")
    )
    demo = load_demonstration(write(tmp_path, text))
    assert demo.stage_names == ("a", "b")
    with pytest.raises(DataError, match="unknown recording type"):
        load_demonstration(write(tmp_path, "x", "rec.txt"))
    with pytest.raises(DataError, match="no such file"):
        load_demonstration(tmp_path / "missing.csv")


def test_millimetres_are_warned(tmp_path):
    p = write(
        tmp_path, HEADER + "\n" + rows(20, lambda i: f"{i * 0.01},-400,0,{300 - i},0,0,0,0,0,1")
    )
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_demonstration(p)
    assert any(issubclass(w.category, UnitsWarning) for w in caught)


def test_labels_from_intervals_assigns_boundaries_to_the_later_stage():
    t = np.arange(0, 1.0001, 0.1)
    ivs = [type("I", (), {"name": n, "start": s, "end": e})() for n, s, e in
           [("a", 0.0, 0.5), ("b", 0.5, 1.0)]]  # fmt: skip
    labels, names = labels_from_intervals(t, ivs)
    assert labels.tolist() == [0] * 5 + [1] * 6
    assert names == ("a", "b")


def test_demonstration_validates_arrays():
    t = np.arange(20) * 0.01
    with pytest.raises(DataError, match="shape"):
        Demonstration(t=t, position=np.zeros((20, 2)), velocity=None, force=np.zeros((20, 3)))
    with pytest.raises(DataError, match="unknown stage"):
        Demonstration(t=t, position=np.zeros((20, 3)), velocity=None, force=np.zeros((20, 3)),
                      labels=np.array(["approach"] * 19 + ["wiggle"]))  # fmt: skip


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_the_controllers_stiffness_travels_with_the_recording(tmp_path, demo, suffix):
    k = np.array([3000.0, 2500.0, 2000.0])
    path = tmp_path / f"demo{suffix}"
    save_demonstration(demo.replace(stiffness=k), path)
    back = load_demonstration(path)
    np.testing.assert_array_equal(back.stiffness, k)
    save_demonstration(demo, tmp_path / f"plain{suffix}")  # none known: none written, none read
    assert load_demonstration(tmp_path / f"plain{suffix}").stiffness is None


def test_csv_stiffness_line_is_checked_and_line_numbers_count_it(tmp_path):
    body = "t,x,y,z,fx,fy,fz\n" + "".join(f"{i * 1e-3},0,0,0,0,0,0\n" for i in range(20))
    bad = tmp_path / "bad.csv"
    bad.write_text("# recorded on the lab arm\n# stiffness_n_per_m: 3000,-1,2000\n" + body)
    with pytest.raises(DataError, match=r"line 2: stiffness_n_per_m must be 3 positive"):
        load_demonstration(bad)
    # a bad cell after two comment lines is reported on its line of the file
    cells = body.splitlines()
    cells[5] = "0.004,0,zero,0,0,0,0"
    shifted = tmp_path / "shifted.csv"
    shifted.write_text("# a note\n# stiffness_n_per_m: 1,2,3\n" + "\n".join(cells) + "\n")
    with pytest.raises(DataError, match=r"shifted.csv, line 8: column 'y': 'zero'"):
        load_demonstration(shifted)


def test_demonstration_refuses_a_bad_stiffness(demo):
    for bad in ([1.0, 2.0], [1.0, 0.0, 3.0], [np.nan, 1.0, 1.0]):
        with pytest.raises(DataError, match="stiffness must be 3 positive"):
            demo.replace(stiffness=np.array(bad))


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_the_demonstrations_setpoints_travel_with_the_recording(tmp_path, demo, suffix):
    sent = demo.position + np.array([1e-3, -2e-4, 7e-4])  # a controller that settles off them
    path = tmp_path / f"demo{suffix}"
    save_demonstration(demo.replace(command=sent), path)
    np.testing.assert_allclose(load_demonstration(path).command, sent, rtol=1e-8, atol=1e-12)
    save_demonstration(demo, tmp_path / f"plain{suffix}")  # none recorded: none read
    assert load_demonstration(tmp_path / f"plain{suffix}").command is None


def test_setpoints_of_the_wrong_shape_or_partial_columns_are_refused(tmp_path, demo):
    with pytest.raises(DataError, match=r"command must have shape \(\d+, 3\)"):
        demo.replace(command=demo.position[:-1])
    with pytest.raises(DataError, match="command must be finite|command.*NaN|non-finite"):
        bad = demo.position.copy()
        bad[3, 1] = np.nan
        demo.replace(command=bad)
    body = "t,x,y,z,fx,fy,fz,command_x,command_y\n" + "".join(
        f"{i * 1e-3},0,0,0,0,0,0,0,0\n" for i in range(20)
    )
    with pytest.raises(DataError, match=r"command columns must be all of"):
        load_demonstration(write(tmp_path, body))
