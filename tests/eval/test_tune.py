"""`tadmp tune`: what it tunes, how it scores a candidate, and one short study end to end."""

import json

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("optuna")

from tadmp import TaskModel
from tadmp.cli import main
from tadmp.eval.tune import FAILED_S, SPACE, _apply, _current, _score, tune_cases


def _summary(success, detected, recovered, duration):
    return {"summary": {"success": success, "failure_detected": detected,
                        "recovery": {"succeeded": recovered, "duration_s": duration}}}  # fmt: skip


def test_a_candidate_is_scored_by_recovery_time_with_failures_at_the_penalty():
    specs = tune_cases(quick=True)
    mis = [s for s in specs if s.experiment == "recovery"]
    rot = [s for s in specs if s.experiment == "rotational"]
    nom = [s for s in specs if s.experiment == "nominal"]
    assert len(mis) == 2 and len(rot) == 2 and len(nom) == 2 and len(specs) == 6
    assert all(s.case.strategy == "spiral" for s in mis + nom) and all(s.case.yaw_deg == 0 for s in mis)
    assert all(s.case.strategy == "auto" and abs(s.case.yaw_deg) >= 4 for s in rot)  # jams from ~4 deg
    assert tune_cases(quick=True) == specs  # the same cases every time
    records = {
        mis[0].key: _summary(True, True, True, 4.0),  # searched and went in
        mis[1].key: _summary(False, True, False, 30.0),  # searched, never went in
        rot[0].key: _summary(True, True, True, 1.0),
        rot[1].key: _summary(True, True, True, 3.0),
        nom[0].key: _summary(True, True, True, 0.7),  # a false alarm that recovered
        nom[1].key: _summary(True, False, False, 0.0),
    }
    res = _score(records, specs)
    assert res["objective_s"] == pytest.approx((4.0 + FAILED_S + 1.0 + 3.0) / 4)
    assert res["objective_by_kind_s"] == pytest.approx({"recovery": (4.0 + FAILED_S) / 2,
                                                        "rotational": 2.0})  # fmt: skip
    assert res["successes"] == 3 and res["n_misaligned"] == 4
    assert res["false_alarms"] == 1 and res["n_nominal"] == 2
    # a misaligned case that slid in without a search costs nothing
    records[mis[1].key] = _summary(True, False, False, 0.0)
    assert _score(records, specs)["objective_s"] == pytest.approx(2.0)


def test_the_tuned_values_reach_the_spiral_and_the_detector(teleop_model):
    base = _current(teleop_model)
    assert set(base) == set(SPACE)
    assert base["spiral.k"] == pytest.approx(2e-4) and base["detector.n_sigma"] == 6.0
    values = {**base, "spiral.k": 5e-4, "detector.persistence": 3, "detector.force_margin": 1.4}
    tuned = _apply(teleop_model, values)
    assert tuned.recovery_params["k"] == 5e-4 and tuned.recovery_strategy == "spiral"
    assert tuned.detector.persistence == 3 and tuned.detector.force_margin == 1.4
    assert tuned.detector.min_failure_force_n_ == pytest.approx(1.4 * teleop_model.detector.max_force_n_)
    assert teleop_model.detector.persistence == 10  # the model itself is unchanged
    assert _current(tuned) == pytest.approx(values)
    # the rotational search's values go to its own parameters, not the spiral's
    assert base["rotational.yaw_period_s"] == 1.5 and teleop_model.rotational_params == {}
    tuned = _apply(teleop_model, {**base, "rotational.yaw_period_s": 0.7,
                                  "rotational.contact_force_n": 9.0})  # fmt: skip
    assert tuned.rotational_params["yaw_period_s"] == 0.7
    assert tuned.rotational_params["contact_force_n"] == 9.0
    assert "yaw_period_s" not in tuned.recovery_params
    assert tuned.recovery_params["contact_force_n"] == base["spiral.contact_force_n"]


def test_a_short_study_writes_a_tuned_model_no_worse_than_the_given_one(teleop_model, tmp_path):
    from tadmp.eval.tune import tune

    teleop_model.save(tmp_path / "m.npz")
    quick = tune_cases(quick=True)
    cases = [quick[0], quick[-1]]  # one misaligned case, one nominal run: a short test
    held = [s for s in tune_cases(quick=True, validation=True) if s.case.offset_mm in (3.0, 0.0)][:2]
    report = tune(tmp_path / "m.npz", tmp_path / "t.npz", trials=2, jobs=2, cases=cases,
                  held_out=held)  # fmt: skip
    stored = json.loads((tmp_path / "t.npz.tune.json").read_text())
    assert stored["after"] == report["after"] and stored["validation"] == report["validation"]
    assert (tmp_path / "t.npz.tune.md").read_text().startswith("# tadmp tune")
    b, a = report["before"], report["after"]
    assert b["values"] == pytest.approx(_current(teleop_model))  # candidate 0: the model's own
    assert report["history"][0]["values"] == pytest.approx(b["values"])
    assert a["objective_s"] <= b["objective_s"]
    assert a["successes"] >= b["successes"] and a["false_alarms"] <= b["false_alarms"]
    tuned = TaskModel.load(tmp_path / "t.npz")
    assert _current(tuned) == pytest.approx(a["values"])
    assert tuned.info["tuned"]["objective_s"] == pytest.approx(a["objective_s"])
    # beside its cases, both parameter sets ran on held-out ones (other offsets and seeds)
    v = report["validation"]
    assert set(v["before"]["cases"]) == set(v["after"]["cases"]) == {s.name for s in held}
    assert "## Held-out cases" in (tmp_path / "t.npz.tune.md").read_text()


def test_the_default_held_out_cases_are_not_the_tuned_ones():
    for quick in (True, False):
        tuned = {(s.case.offset_mm, s.case.direction_deg, s.case.seed) for s in tune_cases(quick)}
        held = {(s.case.offset_mm, s.case.direction_deg, s.case.seed) for s in tune_cases(quick, validation=True)}
        assert not tuned & held and len(held) >= 8


def test_tune_refuses_bad_input_before_writing_anything(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["tune", "m.npz", "--out", str(tmp_path / "x.npz"), "--trials", "x"])
    assert main(["tune", str(tmp_path / "missing.npz"), "--out", str(tmp_path / "x.npz")]) == 2
    assert "missing.npz" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()
