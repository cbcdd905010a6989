import dataclasses
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tadmp import ModelFileError, TaskModel
from tadmp.core.features import stage_features
from tadmp.model import SCHEMA_VERSION


def test_learn_reports_rmse_and_thresholds(model, demo):
    assert model.info["samples_per_stage"] == demo.samples_per_stage()
    assert max(model.info["reproduction_rmse_m"]) < 1e-3
    assert set(model.thresholds()) == set(demo.stage_names)
    assert model.resume_stage == "insertion"


def test_the_dmp_is_fit_for_the_demonstrations_goal(demo):
    # the hole lies 3 mm below where the recording stops: the DMP must be fit for that goal,
    # not fit for the last sample and moved after (which replays a path 2.8 mm off in z)
    goal = demo.position[-1] + np.array([0.0, 0.0, -3e-3])
    model = TaskModel.learn(dataclasses.replace(demo, goal=goal))
    np.testing.assert_allclose(model.dmp.goal_, goal, atol=1e-12)
    rmse = model.reproduction_rmse(demo.position, demo.t - demo.t[0])
    assert np.all(rmse < 2e-4), rmse


def test_save_load_round_trip(model, demo, tmp_path):
    path = tmp_path / "m.npz"
    model.save(path)
    back = TaskModel.load(path)
    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)[::200]
    np.testing.assert_allclose(
        back.classifier.predict_proba(X), model.classifier.predict_proba(X), atol=1e-14
    )
    np.testing.assert_array_equal(back.dmp.weights_, model.dmp.weights_)
    np.testing.assert_array_equal(back.detector.thresholds_, model.detector.thresholds_)
    np.testing.assert_allclose(
        back.dmp.rollout(dt=0.01).position, model.dmp.rollout(dt=0.01).position
    )
    assert back.stage_names == model.stage_names
    assert not list(tmp_path.glob(".*.tmp"))  # the atomic write left nothing behind


def _rewrite(src, dst, change):
    with np.load(src, allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    change(data)
    with open(dst, "wb") as fh:
        np.savez(fh, **data)


def _meta(data):
    return json.loads(data["__meta__"].tobytes())


def _set_meta(data, meta):
    data["__meta__"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)


@pytest.fixture()
def saved(model, tmp_path):
    path = tmp_path / "m.npz"
    model.save(path)
    return path


def test_newer_schema_is_refused(saved, tmp_path):
    def newer(d):
        m = _meta(d)
        m["schema_version"] = SCHEMA_VERSION + 1
        _set_meta(d, m)

    _rewrite(saved, tmp_path / "new.npz", newer)
    with pytest.raises(ModelFileError, match="schema version"):
        TaskModel.load(tmp_path / "new.npz")


def test_tampered_array_is_refused(saved, tmp_path):
    def tamper(d):
        d["dmp.weights"] = d["dmp.weights"] * 1.01

    _rewrite(saved, tmp_path / "t.npz", tamper)
    with pytest.raises(ModelFileError, match="checksum"):
        TaskModel.load(tmp_path / "t.npz")


def test_wrong_shape_with_matching_checksum_is_refused(saved, tmp_path):
    from tadmp.model.file import sha256 as _sha256

    def reshape(d):
        d["classifier.log_det"] = np.zeros(7)
        m = _meta(d)
        m["arrays"]["classifier.log_det"] = {
            "shape": [7],
            "sha256": _sha256(d["classifier.log_det"]),
        }
        _set_meta(d, m)

    _rewrite(saved, tmp_path / "s.npz", reshape)
    with pytest.raises(ModelFileError, match="log_det"):
        TaskModel.load(tmp_path / "s.npz")


def test_truncated_file_is_refused(saved, tmp_path):
    data = saved.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(ModelFileError, match="truncated|corrupt|not a"):
        TaskModel.load(tmp_path / "cut.npz")


def test_embedded_pickle_is_refused_and_never_run(saved, tmp_path):
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    with zipfile.ZipFile(saved, "a") as z:
        arr = np.array([Evil()], dtype=object)
        with z.open("evil.npy", "w") as fh:
            np.lib.format.write_array(fh, arr, allow_pickle=True)
    with pytest.raises(ModelFileError, match="pickle"):
        TaskModel.load(saved)
    assert not marker.exists()
    # a plain pickle file is refused as well
    (tmp_path / "p.npz").write_bytes(pickle.dumps({"a": 1}))
    with pytest.raises(ModelFileError):
        TaskModel.load(tmp_path / "p.npz")


def test_failed_save_leaves_the_old_file(model, saved, monkeypatch):
    before = saved.read_bytes()

    def boom(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError):
        model.save(saved)
    assert saved.read_bytes() == before
    assert not list(saved.parent.glob(".*.tmp"))


def test_package_contains_no_pickle_use():
    from pathlib import Path

    import tadmp

    src = Path(tadmp.__file__).parent
    for py in src.rglob("*.py"):
        text = py.read_text()
        assert "import pickle" not in text, py
        assert "allow_pickle=True" not in text, py


FILES = Path(__file__).parent / "files"


@pytest.mark.parametrize(("version", "spiral"), [(1, {"k": 3e-4}), (2, {}), (3, {})])
def test_an_older_file_loads_and_runs_as_it_did(demo, version, spiral):
    """tests/files/model_v1.npz was written by tadmp before the schema named its recovery strategy
    (schema 1, spiral k = 0.3 mm/s), model_v2.npz by the release before the orientation part
    (schema 2, position only), model_v3.npz by the release before the feature sets (schema 3,
    with an orientation part that executor did not follow: run here without orientations, as
    then); model_vN_runs.json holds what their executions did then."""
    import json

    from fake_robot import FakeRobot, run
    from tadmp import Executor

    old = TaskModel.load(FILES / f"model_v{version}.npz")
    assert old.recovery_strategy == "spiral" and old.recovery_params == spiral
    assert (old.orientation_dmp is None) == (version < 3)
    assert old.features == ("position", "force", "velocity")
    expected = json.loads((FILES / f"model_v{version}_runs.json").read_text())
    for name, offset in (("nominal", (0.0, 0.0)), ("offset_3mm", (0.003, 0.0))):
        # the stage as the executor sensed it then: the classifier's of each sample; and no
        # payload watch, which came later (at the goal these runs press on the hole's bottom,
        # read as a lighter tool, and the probe below the goal would feel it first)
        ex = Executor(old, stage_dwell_s=0.0, stage_back_dwell_s=0.0, drop_force_n=None)
        run(ex, FakeRobot(demo.position[0], hole_offset=offset), max_time=90)
        want = expected[name]
        assert ex.status.mode == want["mode"] and len(ex.log) == want["ticks"]
        assert [e.kind for e in ex.log.events] == [k for _, k in want["events"]]
        np.testing.assert_allclose(
            [e.t for e in ex.log.events], [t for t, _ in want["events"]], atol=1e-9
        )
        assert ex.status.recovery_radius_m == pytest.approx(want["recovery_radius_m"], abs=1e-9)
        final, then = ex.log["command_position"][-1], np.array(want["final_command"])
        np.testing.assert_allclose(final[:2], then[:2], atol=1e-9)
        if ex.status.recovery_succeeded:  # the replayed insertion now restarts at the
            # demonstrated velocity instead of from rest: it overshoots the goal less
            goal_z = float(old.goal[2])
            assert abs(final[2] - goal_z) < abs(then[2] - goal_z)
        else:
            assert final[2] == pytest.approx(then[2], abs=1e-9)


def test_the_schema_names_the_recovery_strategy(model, tmp_path):
    import json

    model.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["schema_version"] == SCHEMA_VERSION and meta["params"]["orientation"] is None
    assert meta["params"]["recovery"] == {"strategy": "spiral", "params": {}, "rotational": {}}
    assert "spiral" not in meta["params"]
    again = TaskModel.load(tmp_path / "m.npz")
    assert again.recovery_strategy == "spiral"


def test_the_rotational_searchs_own_parameters_are_stored_and_reach_the_executor(model, tmp_path):
    """Schema 6 only with them; the executor's rotational search (the ``auto`` rule's choice at
    a failure with a torque) takes them, an executor argument still overrides them."""
    from tadmp import Executor

    tuned = dataclasses.replace(model, rotational_params={"yaw_period_s": 0.8, "centre_gain": 0.5})
    tuned.save(tmp_path / "m.npz")
    with np.load(tmp_path / "m.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["schema_version"] == SCHEMA_VERSION >= 6
    assert meta["params"]["recovery"]["rotational"] == {"yaw_period_s": 0.8, "centre_gain": 0.5}
    again = TaskModel.load(tmp_path / "m.npz")
    assert again.rotational_params == tuned.rotational_params
    def rotational(m, **kw):  # the search the auto rule runs at a failure with a torque
        return Executor(m, **kw).recovery.choose(has_torque=True)

    rot = rotational(again).get_params()
    assert rot["yaw_period_s"] == 0.8 and rot["centre_gain"] == 0.5
    assert rotational(again, rotational_params={"yaw_period_s": 2.0}).yaw_period_s == 2.0
    assert rotational(model).yaw_period_s == 1.5  # the default
    # a parameter the search does not take: the file is refused when it is read, not at a failure
    meta["params"]["recovery"]["rotational"] = {"yaw_speed": 1.0}
    with np.load(tmp_path / "m.npz") as z:
        arrays = {k: z[k] for k in z.files if k != "__meta__"}
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "bad.npz", __meta__=blob, **arrays)
    with pytest.raises(ModelFileError, match="yaw_speed"):
        TaskModel.load(tmp_path / "bad.npz")


def test_stage_phases_are_stored_and_a_one_phase_model_loads_as_one_phase(demo, tmp_path):
    """The file always holds the current schema, with the phases (one, or several) and the
    sustain."""
    import json

    from fake_robot import K

    for phases, schema in ((3, SCHEMA_VERSION), (1, SCHEMA_VERSION)):
        model = TaskModel.learn(demo, stiffness=K, phases=phases,
                                sustained_s=2.0 if phases > 1 else None)  # fmt: skip
        assert model.classifier.n_classes_ == 3 * phases
        model.save(tmp_path / "m.npz")
        with np.load(tmp_path / "m.npz") as z:
            meta = json.loads(z["__meta__"].tobytes())
        assert meta["schema_version"] == schema
        assert meta["params"]["classifier"]["phases"] == phases
        assert meta["params"]["detector"]["sustain"] == (2000 if phases > 1 else 0)
        again = TaskModel.load(tmp_path / "m.npz")
        assert again.classifier.phases == phases
        X = model.features_of(demo)[::40]
        np.testing.assert_allclose(again.classifier.predict_proba(X),
                                   model.classifier.predict_proba(X), atol=1e-14)  # fmt: skip


def test_a_stage_too_short_for_its_phases_gets_fewer(demo):
    import dataclasses

    from fake_robot import K
    from tadmp import ConfigError

    labels = demo.labels.copy()
    ins = int(np.argmax(labels == 2))
    labels[ins + 25 :] = 2  # alignment: 25 samples, room for two phases of more than 9
    labels[ins : ins + 25] = 1
    labels[:ins] = np.where(labels[:ins] == 1, 0, labels[:ins])
    short = dataclasses.replace(demo, labels=labels)
    assert TaskModel.learn(short, stiffness=K).classifier.phases == 2
    assert TaskModel.learn(demo, stiffness=K, phases=2).classifier.n_classes_ == 6
    with pytest.raises(ConfigError, match="phases"):
        TaskModel.learn(demo, stiffness=K, phases=0)


def test_an_unknown_recovery_strategy_is_refused(demo, model, tmp_path):
    from tadmp.errors import ConfigError

    with pytest.raises(
        ConfigError,
        match="unknown recovery strategy 'wiggle'; strategies: \\['rotational', 'spiral', 'tilt'\\]",
    ):
        TaskModel.learn(demo, recovery_strategy="wiggle")
    import dataclasses

    dataclasses.replace(model, recovery_strategy="wiggle").save(tmp_path / "m.npz")
    with pytest.raises(ModelFileError, match="unknown recovery strategy 'wiggle'"):
        TaskModel.load(tmp_path / "m.npz")


def test_learn_replays_the_recorded_stiffness(demo):
    import warnings

    from fake_robot import K

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a recording that says its stiffness gives no warning
        recorded = TaskModel.learn(demo.replace(stiffness=K))
    assert recorded.info["stiffness"] == [float(k) for k in K]
    given = TaskModel.learn(demo, stiffness=K)  # the same as the option
    np.testing.assert_allclose(recorded.dmp.weights_, given.dmp.weights_)
    # an explicit stiffness overrides the recording's
    other = TaskModel.learn(demo.replace(stiffness=K), stiffness=2 * K)
    assert other.info["stiffness"] == [float(k) for k in 2 * K]


def test_a_pressing_demonstration_without_stiffness_warns_once(demo):
    import warnings

    from tadmp.errors import StiffnessWarning

    def pressing(seconds):
        """The demonstration with 5 N for ``seconds`` and 1 N elsewhere."""
        f = np.zeros_like(demo.force)
        f[:, 2] = 1.0
        f[(demo.t >= 10.0) & (demo.t < 10.0 + seconds), 2] = 5.0
        return demo.replace(force=f)

    with pytest.warns(StiffnessWarning, match=r"presses \(\|F\| over 2 N for 1.1 s, up to 5.0 N\)"):
        TaskModel.learn(pressing(1.1))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        TaskModel.learn(pressing(0.9))  # shorter than PRESS_TIME_S: not pressing
        TaskModel.learn(pressing(5.0), stiffness=np.array([3000.0, 3000.0, 2000.0]))
        stiff = TaskModel.learn(
            pressing(5.0).replace(stiffness=np.ones(3)), measured_positions=True
        )
    assert stiff.info["stiffness"] is None  # a stiff robot: the measured positions, as asked
    assert not [w for w in caught if issubclass(w.category, StiffnessWarning)]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        TaskModel.learn(demo)  # the synthetic demonstration presses: one warning, not one per run
    assert len([w for w in caught if issubclass(w.category, StiffnessWarning)]) == 1


def test_measured_positions_exclude_a_stiffness(demo):
    from tadmp.errors import ConfigError

    with pytest.raises(ConfigError, match="measured_positions excludes a stiffness"):
        TaskModel.learn(demo, stiffness=np.ones(3), measured_positions=True)


def test_learn_from_several_demonstrations(demo):
    from fake_robot import K
    from synthetic import synthetic_demo
    from tadmp.core.features import stage_features

    others = [synthetic_demo(seed=1, duration=34.0), synthetic_demo(seed=2, duration=41.0)]
    demos = [d.replace(stiffness=K) for d in (demo, *others)]
    model = TaskModel.learn(demos, reference=1)
    assert model.info["n_demonstrations"] == 3 and model.info["reference"] == 1
    assert model.info["n_samples"] == sum(d.n_samples for d in demos)
    # the DMP, goal and stage starts are the reference's
    alone = TaskModel.learn(demos[1])
    np.testing.assert_allclose(model.dmp.weights_, alone.dmp.weights_)
    np.testing.assert_allclose(model.stage_starts, alone.stage_starts)
    assert model.dmp.duration_ == pytest.approx(34.0, abs=2e-3)
    # the classifier and the detector learn from every sample, each to its own goal
    X = np.vstack([stage_features(d.position, d.force, d.velocity, d.goal) for d in demos])
    y = np.concatenate([d.labels for d in demos])
    np.testing.assert_allclose(model.classifier.scaler_mean_, X.mean(axis=0))
    forces = np.vstack([d.force for d in demos])
    for k in range(3):
        np.testing.assert_allclose(model.detector.means_[k], forces[y == k].mean(axis=0))
    # dwell times are the mean over the demonstrations, not their sum
    per_demo = np.array([[np.sum(d.labels == k) * 1e-3 for k in range(3)] for d in demos])
    np.testing.assert_allclose(
        model.classifier.dwell_s_.reshape(3, -1).sum(axis=1), per_demo.mean(axis=0)
    )
    assert model.detector.max_force_n_ == pytest.approx(np.linalg.norm(forces, axis=1).max())
    # the detector's statistics: the thresholds in-sample by default (the force margin keeps
    # another success quiet), the sustained rule's scaled by the held-out statistics (each
    # demonstration's distances under the others' Gaussians); every threshold held out on request
    from tadmp import FailureDetector

    det = model.detector
    groups = np.repeat(np.arange(3), [d.n_samples for d in demos])
    params = {**det.get_params(), "held_out": "all"}
    held = FailureDetector(**params).fit(forces, y, 3, groups=groups)
    in_sample = FailureDetector(**params).fit(forces, y, 3)
    np.testing.assert_allclose(det.thresholds_, in_sample.thresholds_)
    assert det.held_out == "sustained" and in_sample.sustain_scale_ == 1.0
    assert det.sustain_scale_ == pytest.approx(np.max(held.thresholds_ / in_sample.thresholds_))
    assert det.sustain_scale_ > 1.0
    held_model = TaskModel.learn(demos, reference=1, held_out_statistics="all").detector
    np.testing.assert_allclose(held_model.thresholds_, held.thresholds_)
    np.testing.assert_allclose(held_model.means_, det.means_)
    assert held_model.sustain_scale_ == 1.0
    assert np.all(held_model.thresholds_ >= det.thresholds_)
    assert np.any(held_model.thresholds_ > det.thresholds_)
    none = TaskModel.learn(demos, reference=1, held_out_statistics="none").detector
    np.testing.assert_allclose(none.thresholds_, det.thresholds_)
    assert none.sustain_scale_ == 1.0


def test_demonstrations_that_cannot_be_learnt_together_are_refused(demo, tmp_path):
    from synthetic import synthetic_demo
    from tadmp.errors import ConfigError, DataError

    slow = synthetic_demo(seed=1, rate_hz=200.0).replace(source="slow.csv")
    with pytest.raises(
        DataError, match=r"slow.csv: sampled at 200 Hz, the reference demonstration at 1000 Hz"
    ):
        TaskModel.learn([demo, slow])
    renamed = demo.replace(stage_names=("free", "touch", "in"), source="renamed.csv")
    with pytest.raises(
        DataError, match=r"renamed.csv: its stages \['free', 'touch', 'in'\] differ"
    ):
        TaskModel.learn([demo, renamed])
    unlabelled = demo.replace(labels=None, source="bare.csv")
    with pytest.raises(DataError, match="bare.csv"):
        TaskModel.learn([demo, unlabelled])
    no_alignment = demo.replace(
        labels=np.where(demo.labels == 1, 2, demo.labels), source="skip.csv"
    )
    assert (
        TaskModel.learn([demo, no_alignment]).info["n_demonstrations"] == 2
    )  # others may skip one
    with pytest.raises(DataError, match=r"skip.csv: stage\(s\) \['alignment'\] have fewer than 2"):
        TaskModel.learn([demo, no_alignment], reference=1)  # the reference shows every stage
    with pytest.raises(ConfigError, match="reference must index one of the 2"):
        TaskModel.learn([demo, demo], reference=2)
    with pytest.raises(DataError, match="no demonstration"):
        TaskModel.learn([])


def test_a_demonstration_with_orientation_learns_it_on_the_same_phase(demo, tmp_path):
    from scipy.spatial.transform import Rotation

    from fake_robot import K

    n = demo.n_samples
    yaw = np.radians(8.0) * np.clip((demo.t - demo.t[0]) / 20.0, 0.0, 1.0) ** 2  # turns, then holds
    q = Rotation.from_euler("z", yaw[:, None]).as_quat()
    model = TaskModel.learn(demo.replace(orientation=q), stiffness=K)
    od = model.orientation_dmp
    assert od is not None and od.dmp.n_dims_ == 6
    assert model.info["orientation_rmse_deg"] < 0.05
    np.testing.assert_allclose(od.dmp.weights_[:3], model.dmp.weights_, atol=1e-9)  # one fit
    model.save(tmp_path / "m.npz")
    again = TaskModel.load(tmp_path / "m.npz")
    assert again.orientation_dmp is not None
    a, b = od.rollout(), again.orientation_dmp.rollout()
    np.testing.assert_allclose(a.orientation, b.orientation, atol=1e-12)
    assert n == len(q)
    # a position-only model's file stays as it was: no orientation arrays
    TaskModel.learn(demo, stiffness=K).save(tmp_path / "p.npz")
    with np.load(tmp_path / "p.npz") as z:
        assert not [k for k in z.files if k.startswith("orientation.")]


def _demo_6dof_with_torque(demo):
    from synthetic import with_orientation

    rng = np.random.default_rng(1)
    torque = np.column_stack([0.016 * demo.force[:, 2], -0.01 * demo.force[:, 0],
                              rng.normal(0.0, 0.002, demo.n_samples)])  # fmt: skip
    return with_orientation(demo).replace(torque=torque)


def test_the_feature_set_is_learnt_stored_and_used_to_classify(demo, tmp_path):
    from fake_robot import K
    from tadmp.core.features import angular_velocity, orientation_error
    from tadmp.model.classify import classify_recording

    d6 = _demo_6dof_with_torque(demo)
    model = TaskModel.learn(d6, stiffness=K, features="all")
    assert model.features == ("position", "force", "velocity", "torque", "orientation",
                              "angular_velocity")  # fmt: skip
    assert model.classifier.n_features_in_ == 18
    X = model.features_of(d6)
    np.testing.assert_array_equal(X[:, :9], stage_features(d6.position, d6.force, d6.velocity, d6.goal))
    np.testing.assert_array_equal(X[:, 9:12], d6.torque)
    np.testing.assert_allclose(X[:, 12:15], orientation_error(d6.orientation, d6.orientation[-1]))
    np.testing.assert_allclose(X[:, 15:], angular_velocity(d6.t, d6.orientation))
    model.save(tmp_path / "all.npz")
    with np.load(tmp_path / "all.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert (
        meta["schema_version"] == SCHEMA_VERSION
        and meta["params"]["features"][-1] == "angular_velocity"
    )
    again = TaskModel.load(tmp_path / "all.npz")
    assert again.features == model.features
    res = classify_recording(again, d6)
    assert res.summary()["accuracy"] > 0.95
    # the paper's features: named in the file too
    TaskModel.learn(d6, stiffness=K, phases=1, sustained_s=None).save(tmp_path / "paper.npz")
    with np.load(tmp_path / "paper.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["params"]["features"] == ["position", "force", "velocity"]


def test_a_feature_set_the_recording_cannot_give_is_refused(demo, tmp_path):
    from tadmp import ConfigError, DataError

    with pytest.raises(DataError, match="need a torque"):
        TaskModel.learn(demo, features="paper+torque", measured_positions=True)
    with pytest.raises(ConfigError, match="unknown feature block"):
        TaskModel.learn(demo, features="paper+jerk", measured_positions=True)
    # a file whose classifier does not take its feature set
    model = TaskModel.learn(_demo_6dof_with_torque(demo), features="paper+torque",
                            measured_positions=True)  # fmt: skip
    model.features = ("position", "force", "velocity", "torque", "orientation")
    model.save(tmp_path / "bad.npz")
    with pytest.raises(ModelFileError, match="classifier takes 12 features"):
        TaskModel.load(tmp_path / "bad.npz")


def test_a_detector_on_force_and_torque_is_learnt_stored_and_classifies(demo, tmp_path):
    from fake_robot import K
    from tadmp import ConfigError, DataError
    from tadmp.model.classify import classify_recording

    d6 = _demo_6dof_with_torque(demo)
    model = TaskModel.learn(d6, stiffness=K, detector_features="force+torque")
    assert model.detector.wrench and model.detector_features == ("force", "torque")
    # one set, two spellings
    same = TaskModel.learn(d6, stiffness=K, detector_features=("torque", "force"))
    assert same.detector_features == model.detector_features
    assert model.force_dim == 3 and model.detector.means_.shape[1] == 6
    np.testing.assert_array_equal(model.detector_input_of(d6), np.hstack([d6.force, d6.torque]))
    model.save(tmp_path / "w.npz")
    with np.load(tmp_path / "w.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["schema_version"] == SCHEMA_VERSION
    assert meta["params"]["detector"]["noise_floor_nm"] == 0.05
    again = TaskModel.load(tmp_path / "w.npz")
    assert again.detector.wrench
    res = classify_recording(again, d6).summary()
    assert res["accuracy"] > 0.95 and not res["failure_detected"]
    # the start check judges the wrench (without a torque reading: the demonstrated one)
    assert again.free_space_check(np.zeros(3), np.zeros(3)) is None
    assert again.free_space_check(np.zeros(3)) is None
    assert "16.0 N" in again.free_space_check(np.array([0.0, 0.0, 16.0]), np.zeros(3))
    with pytest.raises(DataError, match="needs the torque"):
        TaskModel.learn(demo, stiffness=K, detector_features="force+torque")
    for wrong in ("torque", "force+velocity", "force+wrench", ()):
        with pytest.raises(ConfigError, match="detector_features must be one of"):
            TaskModel.learn(d6, stiffness=K, detector_features=wrong)
    # a force detector's file holds every parameter too, and loads as a force detector
    TaskModel.learn(d6, stiffness=K, phases=1, sustained_s=None).save(tmp_path / "f.npz")
    with np.load(tmp_path / "f.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert "noise_floor_nm" in meta["params"]["detector"]
    assert not TaskModel.load(tmp_path / "f.npz").detector.wrench


def _read_npz(path):
    with np.load(path) as z:
        return json.loads(z["__meta__"].tobytes()), {k: z[k] for k in z.files if k != "__meta__"}


def test_every_older_schema_has_one_upgrade_step_to_the_next():
    from tadmp.model.file import UPGRADES

    assert sorted(UPGRADES) == list(range(1, SCHEMA_VERSION))


@pytest.mark.parametrize("version", [1, 2, 3])
def test_an_older_file_is_upgraded_to_the_current_schema_and_written_in_it(version, tmp_path):
    """The chain lifts each stored file's parameters to every key of the current schema; saved
    again, the file holds the current schema and loads to the same model."""
    from tadmp.model.file import upgrade

    meta, _ = _read_npz(FILES / f"model_v{version}.npz")
    assert meta["schema_version"] == version
    params = upgrade(meta["params"], version)
    assert params["recovery"]["strategy"] == "spiral" and params["recovery"]["rotational"] == {}
    assert params["features"] == ["position", "force", "velocity"]
    assert params["classifier"]["phases"] == 1 and params["detector"]["sustain"] == 0
    assert params["detector"]["held_out"] == "all"
    assert ("orientation" in params) and "spiral" not in params
    old = TaskModel.load(FILES / f"model_v{version}.npz")
    assert old.detector.sustain_scale_ == 1.0
    old.save(tmp_path / "again.npz")
    again_meta, _ = _read_npz(tmp_path / "again.npz")
    assert again_meta["schema_version"] == SCHEMA_VERSION
    again = TaskModel.load(tmp_path / "again.npz")
    assert again.to_bytes() == old.to_bytes()  # nothing lost on the way
    assert again.recovery_params == old.recovery_params


def test_a_file_that_left_default_keys_out_still_loads(demo, tmp_path):
    """Writers before the chain left out the phases, the sustain, the features and the rotational
    parameters when they held their defaults, whatever the schema number."""
    from fake_robot import K

    model = TaskModel.learn(demo, stiffness=K, phases=1, sustained_s=None)
    model.save(tmp_path / "m.npz")
    meta, arrays = _read_npz(tmp_path / "m.npz")
    p = meta["params"]
    del p["features"], p["classifier"]["phases"], p["detector"]["sustain"], p["recovery"]["rotational"]
    meta["schema_version"] = 5
    blob = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    np.savez(tmp_path / "old.npz", __meta__=blob, **arrays)
    old = TaskModel.load(tmp_path / "old.npz")
    assert old.features == model.features and old.rotational_params == {}
    assert old.classifier.phases == 1 and old.detector.sustain == 0
    assert old.to_bytes() == model.to_bytes()


def test_the_model_classifies_a_recording_as_classify_recording_does(model, demo):
    from tadmp.model.classify import classify_recording

    a, b = model.classify(demo), classify_recording(model, demo)
    np.testing.assert_array_equal(a.posterior, b.posterior)
    assert a.summary() == b.summary() and a.summary()["accuracy"] > 0.9


def test_learn_replays_the_recorded_setpoints_from_the_measured_start(demo):
    """A demonstration that carries its setpoints: the DMP learns them, not the equilibrium,
    starting at the measured start and taking up the setpoints' offset over COMMAND_BLEND_S."""
    from fake_robot import K
    from tadmp.model.learn import COMMAND_BLEND_S

    offset = np.array([8e-4, -2e-4, 7e-4])  # the setpoint above and beside the tool
    sent = demo.position + offset
    u = np.clip(demo.t - demo.t[0] - 12.0, 0.0, 1.0)
    sent[:, 2] -= 3e-3 * u**3 * (10 - 15 * u + 6 * u * u)  # and a press the forces do not tell
    model = TaskModel.learn(demo.replace(command=sent, stiffness=K))
    assert model.info["dmp_learnt_on"] == "command"
    roll = model.dmp.rollout()
    np.testing.assert_allclose(roll.position[0], demo.position[0], atol=1e-9)
    t = demo.t - demo.t[0]
    later = (t > COMMAND_BLEND_S + 0.5) & (t < t[-1] - 0.5)
    i = np.searchsorted(roll.t, t[later]).clip(max=roll.t.shape[0] - 1)
    err = np.abs(roll.position[i] - sent[later]).max(axis=0)
    assert err.max() < 0.3e-3, err  # the setpoints, offset and press, after the blend
    # the equilibrium (the stiffness given) or the measured positions when asked for
    eq = TaskModel.learn(demo.replace(command=sent), stiffness=K)
    assert eq.info["dmp_learnt_on"] == "equilibrium"
    assert TaskModel.learn(demo.replace(command=sent),
                           measured_positions=True).info["dmp_learnt_on"] == "positions"  # fmt: skip
    assert TaskModel.learn(demo.replace(stiffness=K)).info["dmp_learnt_on"] == "equilibrium"
