"""TaskModel.calibrate: thresholds scaled on successful runs, stored, and refused runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from synthetic import synthetic_demo
from tadmp import TaskModel
from tadmp.core.calibration import conformal_scale
from tadmp.errors import ConfigError, DataError
from tadmp.model import SCHEMA_VERSION
from tadmp.model.calibrate import log_is_success, run_scores


def _runs(n: int, noise: float = 1.0):
    """Successful runs of the synthetic task: other seeds, pressing up to 30 % harder or 20 %
    softer and with more force noise than the demonstration (a robot's successes vary more than
    one demonstration does: some of these false-alarm under the fitted thresholds)."""
    out = []
    for seed in range(10, 10 + n):
        d = synthetic_demo(seed=seed)
        rng = np.random.default_rng(seed)
        force = d.force * rng.uniform(0.8, 1.3) + rng.normal(0.0, noise, d.force.shape)
        out.append(d.replace(force=force, labels=None))
    return out


@pytest.fixture(scope="module")
def paper_model(demo):
    """The distance alone (no force margin): the model that a calibration has to hold."""
    from fake_robot import K

    return TaskModel.learn(demo, stiffness=K, force_margin=None)


def test_calibration_sets_the_scale_that_the_runs_scores_give(paper_model):
    runs = _runs(9)
    scores = run_scores(paper_model, runs)
    cal = paper_model.calibrate(runs, alpha=0.1)
    assert cal.calibration is not None
    assert cal.calibration.scale == conformal_scale(scores, 0.1) == max(scores)  # n = 9: the 9th
    assert cal.calibration.n == 9 and cal.calibration.alpha == 0.1
    np.testing.assert_allclose(cal.detector.thresholds_,
                               paper_model.detector.thresholds_ * cal.calibration.scale)  # fmt: skip
    # every calibration run is flagged before, when its score is over 1, and none after
    before = [paper_model.classify(r).summary()["failure_detected"] for r in runs]
    after = [cal.classify(r).summary()["failure_detected"] for r in runs]
    assert before == [s > 1.0 for s in scores] and any(before)
    assert not any(after)
    # a recalibration replaces the scale (the scores are of the fitted thresholds)
    again = cal.calibrate(runs, alpha=0.1)
    assert again.calibration.scale == pytest.approx(cal.calibration.scale, rel=1e-9)
    assert again.calibration.scores == pytest.approx(cal.calibration.scores, rel=1e-9)
    # and the unscaled model is untouched
    assert paper_model.detector.threshold_scale == 1.0 and paper_model.calibration is None


def test_quiet_runs_keep_the_fitted_thresholds_unless_told_to_lower_them(paper_model):
    quiet = [synthetic_demo(seed=s).replace(labels=None) for s in (30, 31, 32, 33)]
    scores = run_scores(paper_model, quiet)
    assert max(scores) < 1.0  # the demonstration's own noise: no false alarm
    kept = paper_model.calibrate(quiet, alpha=0.2)
    assert kept.calibration.quantile == max(scores) and kept.calibration.scale == 1.0
    np.testing.assert_array_equal(kept.detector.thresholds_, paper_model.detector.thresholds_)
    lowered = paper_model.calibrate(quiet, alpha=0.2, lower=True)
    assert lowered.calibration.scale == lowered.calibration.quantile == max(scores)
    assert lowered.calibration.lowered and not kept.calibration.lowered


def test_a_calibrated_model_file_keeps_its_record(paper_model, tmp_path):
    cal = paper_model.calibrate(_runs(4), alpha=0.2, names=["a", "b", "c", "d"])
    cal.save(tmp_path / "cal.npz")
    back = TaskModel.load(tmp_path / "cal.npz")
    assert back.calibration == cal.calibration and back.calibration.runs == ("a", "b", "c", "d")
    np.testing.assert_array_equal(back.detector.thresholds_, cal.detector.thresholds_)
    assert back.thresholds() == cal.thresholds() == cal.info["thresholds"]
    with np.load(tmp_path / "cal.npz") as z:
        meta = json.loads(z["__meta__"].tobytes())
    assert meta["schema_version"] == SCHEMA_VERSION >= 7
    assert meta["params"]["calibration"]["scores"] == list(cal.calibration.scores)


def test_too_few_runs_for_alpha_say_so(paper_model):
    with pytest.raises(ConfigError, match="smallest they allow is 1/\\(n\\+1\\) = 0.25"):
        paper_model.calibrate(_runs(3), alpha=0.05)
    with pytest.raises(ConfigError, match="one goal per run"):
        run_scores(paper_model, _runs(2), goals=[None])


def test_execution_logs_calibrate_only_when_they_succeeded_with_this_model(teleop_model, tmp_path):
    pytest.importorskip("mujoco")
    from tadmp.sim.case import SimCase, run_case

    ok = run_case(teleop_model, SimCase(seed=5)).log
    assert log_is_success(ok) is None
    cal = teleop_model.calibrate([ok], alpha=0.5, lower=True)  # a quiet success: lowered
    # the score of a log is its logged judgement's: the same as the detector's own, offline
    logged = teleop_model.detector.run_score(ok["distance"].ravel(), ok["threshold"].ravel(),
                                             ok["force"])  # fmt: skip
    assert cal.calibration.scores == (logged,)
    # a log's CSV (tadmp run --out, the node's log) is read back as a log, not as a recording
    from tadmp.data.io import load_run
    from tadmp.data.log import ExecutionLog

    ok.to_csv(tmp_path / "log.csv")
    back = load_run(tmp_path / "log.csv")
    assert isinstance(back, ExecutionLog)
    again = teleop_model.calibrate([back], alpha=0.5).calibration
    assert again.quantile == pytest.approx(logged, rel=1e-6) and again.scale == 1.0
    with pytest.raises(DataError, match="as logged"):
        load_run(tmp_path / "log.csv", goal=np.zeros(3))
    searched = run_case(teleop_model, SimCase(offset_m=0.003, seed=5)).log
    assert "entered the recovery" in log_is_success(searched)
    with pytest.raises(DataError, match="not a successful run: it entered the recovery"):
        teleop_model.calibrate([searched], alpha=0.5)
    # a log run with other thresholds is not this model's judgement
    with pytest.raises(DataError, match="not this model's"):
        cal.calibrate([ok], alpha=0.5)


def test_learn_can_hold_demonstrations_out_to_calibrate_on():
    from fake_robot import K

    demos = [synthetic_demo(seed=0), *[d.replace(labels=synthetic_demo(seed=0).labels)
                                       for d in _runs(3)]]  # fmt: skip
    held = TaskModel.learn(demos, stiffness=K, force_margin=None, hold_out=3,
                           calibration_alpha=0.25)  # fmt: skip
    by_hand = TaskModel.learn(demos[:1], stiffness=K, force_margin=None).calibrate(
        demos[1:], alpha=0.25, goals=[d.goal for d in demos[1:]])
    assert held.calibration.scores == by_hand.calibration.scores
    assert held.calibration.n == 3 and held.info["n_demonstrations"] == 1
    # alpha stays the DMP's gain
    assert TaskModel.learn(demos[:1], stiffness=K, alpha=40.0).dmp.alpha == 40.0
    for bad in (dict(hold_out=3), dict(calibration_alpha=0.2),
                dict(hold_out=4, calibration_alpha=0.5)):  # fmt: skip
        with pytest.raises(ConfigError):
            TaskModel.learn(demos, stiffness=K, **bad)
