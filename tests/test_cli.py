import importlib.util
import json
import subprocess
import sys

import numpy as np
import pytest

from markdown_tables import ragged, tables
from tadmp import TaskModel, __version__
from tadmp.cli import build_parser, main
from tadmp.data.io import save_demonstration
from tadmp.data.labels import write_labels


@pytest.fixture(scope="module")
def files(tmp_path_factory, demo):
    d = tmp_path_factory.mktemp("cli")
    save_demonstration(demo.replace(labels=None), d / "demo.csv")
    write_labels(demo.stage_intervals(), d / "labels.yaml")
    if importlib.util.find_spec("rosbags") is not None:
        save_demonstration(demo, d / "demo.mcap")
        (d / "bad.mcap").write_bytes(b"\x89MCAP0\r\n" + bytes(300))
    return d


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_pressing_recording_without_stiffness_warns_once(files, capsys):
    code, out, err = run_cli(capsys, "train", files / "demo.csv", "--labels", files / "labels.yaml",
                             "--out", files / "plain.npz")  # fmt: skip
    assert code == 0 and err.count("warning:") == 1
    assert err.startswith("tadmp train: warning:") and "--stiffness KX,KY,KZ" in err
    assert "will not press" in err and err.count("\n") == 1  # one line


def test_train_and_classify_json(files, capsys):
    code, out, _ = run_cli(capsys, "train", files / "demo.csv", "--labels", files / "labels.yaml",
                           "--out", files / "m.npz", "--stiffness", "3000,3000,2000", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    assert set(rec) >= {"n_samples", "stages", "n_basis", "reproduction_rmse_mm", "thresholds"}
    assert rec["stages"] == {"approach": 17000, "alignment": 15800, "insertion": 5201}
    assert len(rec["reproduction_rmse_mm"]) == 3 and max(rec["reproduction_rmse_mm"]) < 1.0
    code, out, _ = run_cli(capsys, "classify", files / "m.npz", files / "demo.csv", "--labels",
                           files / "labels.yaml", "--out", files / "c.csv", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    keys = {"accuracy", "n_samples", "intervals", "confusion", "failure_detected",
            "first_failure_s", "max_distance_over_threshold"}  # fmt: skip
    assert keys <= set(rec)
    assert rec["accuracy"] > 0.95
    assert [iv["stage"] for iv in rec["intervals"]] == ["approach", "alignment", "insertion"]
    assert abs(rec["intervals"][1]["start_s"] - 17.0) < 0.5
    assert (files / "c.csv").read_text().startswith("t,stage,p_approach")
    code, out, _ = run_cli(capsys, "classify", files / "m.npz", files / "demo.csv", "--json")
    assert json.loads(out)["accuracy"] is None


@pytest.mark.parametrize(
    ("args", "margin"),
    [((), 1.25), (("--force-margin", "1.5"), 1.5), (("--force-margin", "0"), None),
     (("--paper-detector",), None)],
)  # fmt: skip
def test_train_force_margin_default_and_off(files, capsys, tmp_path, args, margin):
    from tadmp import TaskModel

    code, _, _ = run_cli(capsys, "train", files / "demo.csv", "--labels", files / "labels.yaml",
                         "--out", tmp_path / "m.npz", "--n-basis", "50", *args)  # fmt: skip
    assert code == 0
    assert TaskModel.load(tmp_path / "m.npz").detector.force_margin == margin


@pytest.mark.skipif(importlib.util.find_spec("rosbags") is None, reason="needs the ros2 extra")
def test_bags_wherever_csv_is_accepted(files, capsys, tmp_path):
    code, out, _ = run_cli(capsys, "train", files / "demo.mcap", "--out", tmp_path / "m.npz",
                           "--stiffness", "3000,3000,2000", "--json")  # fmt: skip
    assert code == 0
    assert json.loads(out)["stages"] == {"approach": 17000, "alignment": 15800, "insertion": 5201}
    code, out, _ = run_cli(capsys, "classify", tmp_path / "m.npz", files / "demo.mcap", "--json")
    assert code == 0 and json.loads(out)["accuracy"] > 0.95  # labels from the stage topic
    # a bag folder with custom topic names
    from tadmp.data.bag import BagTopics, write_bag
    from tadmp.data.io import load_demonstration

    write_bag(load_demonstration(files / "demo.mcap"), tmp_path / "folder",
              topics=BagTopics(pose="/arm/pose", wrench="/arm/ft"))  # fmt: skip
    code, out, _ = run_cli(capsys, "classify", tmp_path / "m.npz", tmp_path / "folder",
                           "--topic", "pose=/arm/pose", "--topic", "wrench=/arm/ft", "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["accuracy"] > 0.95


def test_text_output_is_readable(files, capsys):
    run_cli(
        capsys,
        "train",
        files / "demo.csv",
        "--labels",
        files / "labels.yaml",
        "--out",
        files / "m2.npz",
    )
    code, out, _ = run_cli(capsys, "classify", files / "m2.npz", files / "demo.csv")
    assert code == 0 and "approach" in out and "samples" in out


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["train", "missing.csv", "--out", "m.npz"], "no such file"),
        (["train", "{d}/demo.csv", "--out", "{d}/x.npz"], "no stage labels"),
        (["classify", "{d}/demo.csv", "{d}/demo.csv"], "not a"),
        (["train", "{d}/demo.csv", "--goal", "1,2", "--out", "x"], "3 finite numbers"),
        (["frobnicate"], "invalid choice"),
        (["train", "{d}/bad.mcap", "--out", "{d}/x.npz"], "not a readable ROS 2 bag"),
        (["train", "{d}/demo.mcap", "--topic", "pose=/robot/pose", "--out", "{d}/x.npz"],
         "no topic '/robot/pose' in the bag; topics present: /current_pose"),
        (["train", "{d}/demo.mcap", "--topic", "elbow=/x", "--out", "{d}/x.npz"], "--topic expects KEY=NAME"),
    ],
)
def test_errors_exit_2_with_one_line(files, capsys, args, needle):
    with (
        pytest.raises(SystemExit)
        if args[0] == "frobnicate" or "--goal" in args
        else _nullctx() as exc
    ):
        code, out, err = run_cli(capsys, *[a.format(d=files) for a in args])
    if exc is not None and hasattr(exc, "value"):
        assert exc.value.code == 2
        err = capsys.readouterr().err
    else:
        assert code == 2
        assert len(err.strip().splitlines()) == 1
        assert "Traceback" not in err
    assert needle in err


class _nullctx:
    def __enter__(self):
        return None

    def __exit__(self, *a):
        return False


def test_console_script_version_and_help():
    out = subprocess.run(
        [sys.executable, "-m", "tadmp.cli", "--version"], capture_output=True, text=True
    )
    assert out.stdout.strip() == f"tadmp {__version__}"
    for cmd in ([], ["train"], ["classify"]):
        res = subprocess.run(
            [sys.executable, "-m", "tadmp.cli", *cmd, "--help"], capture_output=True, text=True
        )
        assert res.returncode == 0 and "example:" in res.stdout


def test_debug_shows_traceback(files, capsys):
    code, out, err = run_cli(capsys, "train", "missing.csv", "--out", "m.npz", "--debug")
    assert code == 2 and "Traceback" in err


def test_sim_demo_run_and_demo(tmp_path, capsys):
    pytest.importorskip("mujoco")
    pytest.importorskip("matplotlib")
    code, out, _ = run_cli(capsys, "sim-demo", "--out", tmp_path / "d.csv", "--labels-out",
                           tmp_path / "l.yaml", "--seed", "2", "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["n_samples"] > 30000
    # plain train, as a user types it first: the recording carries the setpoints the simulated
    # teleoperation sent, and the model replays them (so that it presses as demonstrated)
    code, out, err = run_cli(capsys, "train", tmp_path / "d.csv", "--labels", tmp_path / "l.yaml",
                             "--out", tmp_path / "m.npz", "--json")  # fmt: skip
    assert code == 0 and not err
    rec = json.loads(out)
    assert rec["dmp_learnt_on"] == "command" and rec["stiffness_from"] is None
    # the recorded stiffness when asked for it: the controller's equilibrium
    code, out, err = run_cli(capsys, "train", tmp_path / "d.csv", "--labels", tmp_path / "l.yaml",
                             "--out", tmp_path / "me.npz", "--stiffness", "3000,3000,2000",
                             "--json")  # fmt: skip
    rec = json.loads(out)
    assert code == 0 and rec["dmp_learnt_on"] == "equilibrium" and rec["stiffness_from"] == "option"
    # the labels carry the scene's goal, its full insertion, which the CSV does not
    from tadmp import TaskModel
    from tadmp.data.labels import read_label_goal
    from tadmp.sim.scene import SceneParams

    np.testing.assert_allclose(read_label_goal(tmp_path / "l.yaml"), SceneParams().goal, atol=1e-9)
    np.testing.assert_allclose(TaskModel.load(tmp_path / "m.npz").goal, SceneParams().goal, atol=1e-9)
    code, out, _ = run_cli(capsys, "run", tmp_path / "m.npz", "--sim", "--json")
    assert code == 0 and json.loads(out)["stage_accuracy"] > 0.9
    # a fixture 5 mm higher than demonstrated: the first contact comes early, under any force
    # threshold's reach, and the run says so (an empty gripper is no success, wherever it ends)
    code, out, _ = run_cli(capsys, "run", tmp_path / "m.npz", "--sim", "--fixture-dz-mm", "5",
                           "--json")  # fmt: skip
    rec = json.loads(out)
    assert code == 0 and rec["abort_reason"] == "fixture_displaced" and not rec["success"]
    assert rec["case"]["scene_failure"] == "fixture_high" and rec["max_force_n"] < 10.0
    # measured positions when asked (a stiff robot): no stiffness and no warning
    code, out, err = run_cli(capsys, "train", tmp_path / "d.csv", "--labels", tmp_path / "l.yaml",
                             "--out", tmp_path / "m0.npz", "--no-stiffness", "--json")  # fmt: skip
    assert code == 0 and not err and json.loads(out)["stiffness_from"] is None
    code, _, err = run_cli(capsys, "train", tmp_path / "d.csv", "--out", tmp_path / "m1.npz",
                           "--no-stiffness", "--stiffness", "1,1,1")  # fmt: skip
    assert code == 2 and "exclude each other" in err
    code, out, _ = run_cli(capsys, "run", tmp_path / "m.npz", "--sim", "--offset-mm", "3",
                           "--direction-deg", "45", "--out", tmp_path / "run", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    keys = {"success", "status", "abort_reason", "final_depth_mm", "failure_detected",
            "detection_time_s", "recovery", "stage_accuracy", "max_force_n", "duration_s"}  # fmt: skip
    assert keys <= set(rec)
    assert set(rec["recovery"]) == {"attempted", "succeeded", "duration_s", "radius_mm",
                                    "strategy", "yaw_deg"}  # fmt: skip
    assert rec["recovery"]["strategy"] == "rotational"  # the simulated sensor gives torque
    assert (tmp_path / "run" / "log.csv").exists() and (tmp_path / "run" / "spiral.png").exists()
    code, _, err = run_cli(capsys, "run", tmp_path / "m.npz")
    assert code == 2 and "--sim" in err


def test_demo_main_job(tmp_path, capsys):
    pytest.importorskip("mujoco")
    pytest.importorskip("matplotlib")
    code, out, _ = run_cli(capsys, "demo", "--out", tmp_path / "demo", "--json")
    assert code == 0
    rec = json.loads(out)
    runs = rec["runs"]
    assert runs["nominal"]["success"] and runs["shifted_goal"]["success"]
    assert runs["misaligned_3mm"]["success"] and runs["misaligned_3mm"]["failure_detected"]
    assert not runs["misaligned_3mm_no_recovery"]["success"]
    yawed = runs["yawed_6deg"]  # 6 deg jams the square peg: the rotational search turns it in
    assert yawed["success"] and yawed["recovery"]["strategy"] == "rotational"
    assert abs(6.0 + yawed["recovery"]["yaw_deg"]) < 3.7
    summary = (tmp_path / "demo" / "summary.md").read_text()
    assert "| nominal | yes |" in summary
    (_, header, rows), = tables(summary)  # one table, a row per run, a cell per column
    assert header[:2] == ["run", "success"] and [r[0] for r in rows] == list(runs)
    assert ragged(summary) == []
    for name in runs:
        for fig in ("trajectory", "forces", "stages", "distance", "spiral"):
            assert (tmp_path / "demo" / name / f"{fig}.png").exists()


@pytest.mark.parametrize(("command", "option", "dest", "scale"), [
    (["train", "demo.csv", "--out", "m.npz"], "--goal", "goal", 1.0),
    (["calibrate", "m.npz", "run.csv", "--alpha", "0.5", "--out", "c.npz"], "--goal", "goal", 1.0),
    (["train", "demo.csv", "--out", "m.npz"], "--stiffness", "stiffness", 1.0),
    (["classify", "m.npz", "demo.csv"], "--goal", "goal", 1.0),
    (["train", "demo.bag", "--out", "m.npz"], "--tool-com", "tool_com", 1.0),
    (["classify", "m.npz", "demo.bag"], "--tool-com", "tool_com", 1.0),
    (["run", "m.npz", "--sim"], "--goal-mm", "goal", 1e-3),
    (["ros2", "run", "m.npz"], "--goal", "goal", 1.0),
    (["ros2", "sim"], "--goal-mm", "goal", 1e-3),
    (["ros2", "sim"], "--start-mm", "start", 1e-3),
])  # fmt: skip
def test_negative_numbers_parse_in_every_xyz_option(command, option, dest, scale):
    parser = build_parser()
    for value in ("-400,-100,200", "-0.4,-1e-1,.2"):
        args = parser.parse_args([*command, option, value])
        expected = np.array([float(v) for v in value.split(",")]) * scale
        got = getattr(args, dest)
        np.testing.assert_allclose(got[0] if isinstance(got, list) else got, expected)  # --goal per recording
    # single negative numbers too, and the value is never taken for an option
    args = parser.parse_args(["run", "m.npz", "--sim", "--offset-mm", "-3", "--direction-deg", "-90"])
    assert (args.offset_mm, args.direction_deg) == (-3.0, -90.0)


def test_train_on_several_recordings(files, capsys, tmp_path):
    code, out, _ = run_cli(capsys, "train", files / "demo.csv", files / "demo.csv", "--labels",
                           files / "labels.yaml", files / "labels.yaml", "--out", tmp_path / "two.npz",
                           "--stiffness", "3000,3000,2000", "--reference", "1", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    assert rec["n_demonstrations"] == 2 and rec["n_samples"] == 2 * 38001
    assert rec["stages"] == {"approach": 34000, "alignment": 31600, "insertion": 10402}
    code, _, err = run_cli(capsys, "train", files / "demo.csv", files / "demo.csv", "--labels",
                           files / "labels.yaml", "--out", tmp_path / "bad.npz")  # fmt: skip
    assert code == 2 and "2 recording(s) and 1 labels file(s)" in err
    code, _, err = run_cli(capsys, "train", files / "demo.csv", files / "demo.csv", "--goal",
                           "-0.4,0,0.2", "--out", tmp_path / "bad.npz")  # fmt: skip
    assert code == 2 and "2 recording(s) and 1 --goal: give --goal once per recording" in err
    code, _, err = run_cli(capsys, "train", files / "demo.csv", "--labels", files / "labels.yaml",
                           "--reference", "1", "--out", tmp_path / "bad.npz")  # fmt: skip
    assert code == 2 and "--reference must be 0..0" in err


def test_train_and_classify_a_raw_sensors_recording(files, demo, capsys, tmp_path):
    # the wrench as a world-aligned sensor reads it: a bias and a 1.2 kg tool's weight on top
    raw = demo.replace(force=demo.force + np.array([3.0, -2.0, 5.0 - 1.2 * 9.81]))
    save_demonstration(raw, tmp_path / "raw.csv")
    base = ["--labels", files / "labels.yaml", "--stiffness", "3000,3000,2000", "--json"]
    code, out, _ = run_cli(capsys, "train", files / "demo.csv", "--out", tmp_path / "clean.npz", *base)
    assert code == 0
    clean = json.loads(out)["thresholds"]
    code, out, err = run_cli(capsys, "train", tmp_path / "raw.csv", "--out", tmp_path / "raw.npz",
                             "--tool-mass", "1.2", "--tare", "0.2", *base)  # fmt: skip
    assert code == 0, err
    for name, thr in json.loads(out)["thresholds"].items():
        assert thr == pytest.approx(clean[name], rel=0.05), name
    # the forces learnt are the environment's (distances and posteriors cannot see an offset)
    np.testing.assert_allclose(TaskModel.load(tmp_path / "raw.npz").detector.means_,
                               TaskModel.load(tmp_path / "clean.npz").detector.means_, atol=0.2)  # fmt: skip
    code, out, _ = run_cli(capsys, "classify", tmp_path / "raw.npz", tmp_path / "raw.csv",
                           "--labels", files / "labels.yaml", "--tool-mass", "1.2", "--tare", "0.2",
                           "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["accuracy"] > 0.9
    code, _, err = run_cli(capsys, "train", tmp_path / "raw.csv", "--out", tmp_path / "x.npz",
                           "--wrench-frame", "tool")  # fmt: skip
    assert code == 2 and "needs the TCP's orientation" in err
    args = build_parser().parse_args(["train", "r.mcap", "--out", "m.npz", "--sensor-rotation",
                                      "-0.5,0.5,-0.5,0.5"])  # fmt: skip
    np.testing.assert_allclose(args.sensor_rotation, [-0.5, 0.5, -0.5, 0.5])


def test_train_and_classify_a_tool_frame_sensors_recording(files, demo, capsys, tmp_path):
    # a sensor at the flange: the tool points down (180 deg about x), still for the tare, then
    # tilts by up to 20 deg and yaws by up to 30 deg (so the weight moves in the sensor frame);
    # the sensor is turned 30 deg about the tool axis, and the reading is
    # f_s = R_ws^T (f_env + m g) + b (the README's convention), computed here with scipy
    from scipy.spatial.transform import Rotation

    ramp = np.clip((demo.t - demo.t[0] - 1.0) / 20.0, 0.0, 1.0)[:, None]
    r_wt = (Rotation.from_euler("zx", np.radians([30.0, 20.0]) * ramp)
            * Rotation.from_euler("x", np.pi))  # fmt: skip
    r_ts = Rotation.from_euler("z", 30.0, degrees=True)
    gravity = 1.2 * np.array([0.0, 0.0, -9.81])
    reading = (r_wt * r_ts).inv().apply(demo.force + gravity) + np.array([3.0, -2.0, 5.0])
    save_demonstration(demo.replace(force=reading, orientation=r_wt.as_quat()), tmp_path / "raw.csv")
    base = ["--labels", files / "labels.yaml", "--stiffness", "3000,3000,2000", "--json"]
    sensor = ["--wrench-frame", "tool", "--sensor-rotation", ",".join(map(str, r_ts.as_quat())),
              "--tool-mass", "1.2", "--tool-com", "0,0,0.05", "--tare", "0.2"]  # fmt: skip
    code, out, _ = run_cli(capsys, "train", files / "demo.csv", "--out", tmp_path / "clean.npz", *base)
    assert code == 0
    clean = json.loads(out)["thresholds"]
    code, out, err = run_cli(capsys, "train", tmp_path / "raw.csv", "--out", tmp_path / "raw.npz",
                             *sensor, *base)  # fmt: skip
    assert code == 0, err
    for name, thr in json.loads(out)["thresholds"].items():
        assert thr == pytest.approx(clean[name], rel=0.05), name
    code, out, _ = run_cli(capsys, "classify", tmp_path / "raw.npz", tmp_path / "raw.csv",
                           "--labels", files / "labels.yaml", *sensor, "--json")  # fmt: skip
    assert code == 0 and json.loads(out)["accuracy"] > 0.9
    # the forces the model learnt are the environment's, as from the clean recording (the
    # thresholds above are distances, blind to a constant offset); the reading taken for a
    # world-frame one puts the weight and the bias into them
    means = {k: TaskModel.load(tmp_path / f"{k}.npz").detector.means_ for k in ("clean", "raw")}
    np.testing.assert_allclose(means["raw"], means["clean"], atol=0.2)
    code, _, _ = run_cli(capsys, "train", tmp_path / "raw.csv", "--out", tmp_path / "w.npz", *base)
    assert code == 0
    assert np.abs(TaskModel.load(tmp_path / "w.npz").detector.means_ - means["clean"]).max() > 5.0


def test_train_reports_the_orientation_rmse_when_the_recording_has_orientation(files, demo, capsys,
                                                                               tmp_path):  # fmt: skip
    from scipy.spatial.transform import Rotation

    yaw = np.radians(5.0) * np.clip((demo.t - demo.t[0]) / 10.0, 0.0, 1.0)
    save_demonstration(demo.replace(orientation=Rotation.from_euler("z", yaw[:, None]).as_quat()),
                       tmp_path / "q.csv")  # fmt: skip
    args = ["train", "--labels", files / "labels.yaml", "--stiffness", "3000,3000,2000", "--json"]
    code, out, _ = run_cli(capsys, *args[:1], tmp_path / "q.csv", "--out", tmp_path / "q.npz", *args[1:])
    assert code == 0
    assert 0.0 <= json.loads(out)["orientation_rmse_deg"] < 0.1
    code, out, _ = run_cli(capsys, *args[:1], files / "demo.csv", "--out", tmp_path / "p.npz", *args[1:])
    assert json.loads(out)["orientation_rmse_deg"] is None
    assert json.loads(out)["features"] == ["position", "force", "velocity"]
    assert json.loads(out)["detector_features"] == ["force"]
    # a feature set: the recording with orientation gives the orientation error
    code, out, _ = run_cli(capsys, *args[:1], tmp_path / "q.csv", "--out", tmp_path / "f.npz",
                           *args[1:], "--features", "paper+orientation")  # fmt: skip
    assert code == 0 and json.loads(out)["features"][-1] == "orientation"
    assert TaskModel.load(tmp_path / "f.npz").classifier.n_features_in_ == 12
    code, _, err = run_cli(capsys, *args[:1], files / "demo.csv", "--out", tmp_path / "g.npz",
                           *args[1:], "--features", "paper+torque")  # fmt: skip
    assert code == 2 and "need a torque" in err and not (tmp_path / "g.npz").exists()
    code, _, err = run_cli(capsys, *args[:1], files / "demo.csv", "--out", tmp_path / "h.npz",
                           *args[1:], "--detector-features", "force+torque")  # fmt: skip
    assert code == 2 and "needs the torque" in err and not (tmp_path / "h.npz").exists()


@pytest.mark.parametrize("command", [["ros2", "sim"], ["ros2", "run", "m.npz"]])
def test_a_bad_realtime_priority_is_refused_before_any_node_starts(capsys, command):
    code, out, err = run_cli(capsys, *command, "--realtime-priority", "120")
    assert code == 2 and "realtime priority must be 1-" in err and out == ""


def _noisy_runs(folder, n):
    """Successful runs of the synthetic task as CSV recordings (other seeds, more force noise)."""
    from synthetic import synthetic_demo

    paths = []
    for seed in range(20, 20 + n):
        d = synthetic_demo(seed=seed)
        rng = np.random.default_rng(seed)
        force = d.force * rng.uniform(0.8, 1.3) + rng.normal(0.0, 2.0, d.force.shape)
        save_demonstration(d.replace(force=force, labels=None), folder / f"run{seed}.csv")
        paths.append(folder / f"run{seed}.csv")
    return paths


def test_calibrate_writes_a_model_whose_thresholds_hold_the_rate(files, capsys, tmp_path):
    from tadmp import TaskModel

    code, _, _ = run_cli(capsys, "train", files / "demo.csv", "--labels", files / "labels.yaml",
                         "--out", tmp_path / "m.npz", "--stiffness", "3000,3000,2000",
                         "--force-margin", "0", "--n-basis", "50")  # fmt: skip
    assert code == 0
    runs = _noisy_runs(tmp_path, 9)
    code, out, _ = run_cli(capsys, "calibrate", tmp_path / "m.npz", *runs, "--alpha", "0.1",
                           "--out", tmp_path / "cal.npz", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    assert rec["n_runs"] == 9 and rec["alpha"] == 0.1
    assert rec["scale"] == max(r["score"] for r in rec["runs"])  # 9 runs at 0.1: the largest
    assert any(r["flagged_before"] for r in rec["runs"])  # the fitted thresholds false-alarm
    cal = TaskModel.load(tmp_path / "cal.npz")
    assert cal.calibration.runs == tuple(str(r) for r in runs)
    assert rec["thresholds"] == pytest.approx({k: v * rec["scale"]
                                               for k, v in rec["thresholds_before"].items()})  # fmt: skip
    # too few runs for the rate: a usage error that says what n allows
    code, _, err = run_cli(capsys, "calibrate", tmp_path / "m.npz", *runs[:3], "--alpha", "0.05",
                           "--out", tmp_path / "no.npz")  # fmt: skip
    assert code == 2 and "smallest they allow is 1/(n+1) = 0.25" in err
    assert not (tmp_path / "no.npz").exists()
    code, _, err = run_cli(capsys, "calibrate", tmp_path / "m.npz", *runs[:2], "--alpha", "0.5",
                           "--goal", "0,0,0", "--out", tmp_path / "no.npz")  # fmt: skip
    assert code == 2 and "2 recording(s) and 1 --goal" in err


def test_train_takes_a_goal_per_recording_or_from_each_labels_file(files, capsys, tmp_path):
    from tadmp import TaskModel
    from tadmp.data.labels import read_labels

    labels = files / "labels.yaml"
    with_goal = tmp_path / "goal.yaml"
    with_goal.write_text(labels.read_text() + "goal: [-0.4, 0.001, 0.2]\n")
    assert read_labels(with_goal) == read_labels(labels)
    base = ["train", files / "demo.csv", files / "demo.csv", "--n-basis", "50",
            "--stiffness", "3000,3000,2000", "--out", tmp_path / "m.npz"]  # fmt: skip
    code, _, err = run_cli(capsys, *base, "--labels", labels, labels, "--goal", "-0.4,0,0.2")
    assert code == 2 and "2 recording(s) and 1 --goal" in err
    code, _, _ = run_cli(capsys, *base, "--labels", labels, labels,
                         "--goal", "-0.4,0,0.2", "--goal", "-0.4,0.002,0.2")  # fmt: skip
    assert code == 0
    np.testing.assert_allclose(TaskModel.load(tmp_path / "m.npz").goal, [-0.4, 0.0, 0.2])
    # the labels file's goal (the reference recording's is the model's)
    code, _, _ = run_cli(capsys, *base, "--labels", with_goal, labels)
    assert code == 0
    np.testing.assert_allclose(TaskModel.load(tmp_path / "m.npz").goal, [-0.4, 0.001, 0.2])
    # the last recording held out to calibrate on
    code, out, _ = run_cli(capsys, *base, "--labels", labels, labels, "--hold-out", "1",
                           "--calibration-alpha", "0.5", "--json")  # fmt: skip
    assert code == 0
    rec = json.loads(out)
    assert rec["n_demonstrations"] == 1 and rec["calibration"]["n"] == 1
    assert TaskModel.load(tmp_path / "m.npz").calibration.alpha == 0.5
    code, _, err = run_cli(capsys, *base, "--labels", labels, labels, "--hold-out", "1")
    assert code == 2 and "hold_out needs calibration_alpha" in err
    bad = tmp_path / "bad.yaml"
    bad.write_text(labels.read_text() + "goal: [1, 2]\n")
    code, _, err = run_cli(capsys, *base, "--labels", bad, labels)
    assert code == 2 and "goal must be three finite numbers" in err
