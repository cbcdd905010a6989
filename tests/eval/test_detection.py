import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from synthetic import synthetic_demo
from tadmp.core.anomaly import FailureDetector
from tadmp.core.features import stage_features
from tadmp.eval.detection import (
    ForceThreshold,
    HmmLikelihood,
    Run,
    StageDistance,
    _episodes,
    compare,
    first_flag,
    run_score,
)


def _run(demo, force=None, onset=None):
    f = demo.force if force is None else force
    X = stage_features(demo.position, f, demo.velocity, demo.goal)
    return Run(demo.t - demo.t[0], f, demo.labels, X, onset)


def _jammed(demo, at_s=20.0, push=(0.0, 0.0, 9.0)):
    """The demonstration with an abnormal push from ``at_s`` on."""
    f = demo.force.copy()
    f[demo.t - demo.t[0] >= at_s] += np.asarray(push)
    return _run(demo, f, onset=at_s)


@given(st.lists(st.floats(-5, 5), min_size=1, max_size=40), st.integers(1, 6), st.floats(-5, 5))
@settings(max_examples=200, deadline=None)
def test_a_run_is_flagged_at_a_threshold_iff_its_run_score_is_above_it(scores, m, theta):
    s = np.array(scores)
    assert (first_flag(s, theta, m) >= 0) == (run_score(s, m) > theta)


def test_run_score_is_the_largest_persistent_minimum():
    s = np.array([0.0, 5.0, 4.0, 1.0, 3.0, 3.0, 3.0, 0.0])
    assert run_score(s, 1) == 5.0
    assert run_score(s, 2) == 4.0
    assert run_score(s, 3) == 3.0
    assert run_score(s, 9) == -np.inf
    assert first_flag(s, 2.5, 3) == 6 and first_flag(s, 3.0, 3) == -1
    # separate alarms: rising edges of the persisted flag
    assert _episodes(s > 2.5) == 2 and _episodes(np.array([True, False, True])) == 2
    assert _episodes(np.zeros(4, dtype=bool)) == 0 and _episodes(np.array([False, True, True])) == 1


@pytest.mark.parametrize("rule", ["paper", "tadmp", "sustained"])
def test_the_stage_distance_score_flags_exactly_as_the_detector(demo, rule):
    from tadmp.eval.detection import _first, _score

    kw = {"paper": dict(transition_tolerant=False, persistence=1, force_margin=None),
          "tadmp": dict(persistence=10, force_margin=1.25),
          "sustained": dict(persistence=10, force_margin=1.25, sustain=300)}[rule]  # fmt: skip
    det = FailureDetector(**kw).fit(demo.force, demo.labels, 3)
    score = StageDistance("d", det)
    light = _jammed(demo, push=(3.0, 0.0, 0.0))  # abnormal, under the margin: for the sustain
    runs = [_run(demo), _jammed(demo), _jammed(demo, push=(4.0, 0.0, 0.0)), light]
    for run in runs:
        series = score.series(run)
        for n_sigma in (det.n_sigma, 3.0):  # and at another n_sigma, as the detector refitted
            flags = det.with_params(n_sigma=n_sigma).is_failure(run.force, run.stage)
            assert (_score(series) > n_sigma) == bool(flags.any())
            assert _first(series, n_sigma) == (int(np.argmax(flags)) if flags.any() else -1)
    # the sustain flags the light, lasting push that the margin lets pass
    light_flags = det.is_failure(light.force, light.stage).any()
    assert light_flags == (rule != "tadmp")


def test_deep_samples_are_scored_under_the_last_stage_alone(demo):
    """``Run.deep``: the score there is the last stage's, not the best neighbour's, as the
    executor judges a tool deep in the hole (FailureDetector.update(..., alone=True))."""
    det = FailureDetector(persistence=1, force_margin=None).fit(demo.force, demo.labels, 3)
    score = StageDistance("d", det)
    run = _run(demo)
    z = (det.distances(run.force) - det.mu_d_) / det.sigma_d_
    deep = np.zeros(run.t.shape[0], dtype=bool)
    deep[run.stage == 1] = True  # the alignment's press, as a blocked insertion presses
    got = score.distance_scores(dataclasses.replace(run, deep=deep))
    np.testing.assert_array_equal(got[deep], z[deep, 2])
    np.testing.assert_array_equal(got[~deep], score.distance_scores(run)[~deep])
    assert np.all(score.distance_scores(run)[deep] < z[deep, 2])  # its own stage fits it better


def test_the_hmm_filter_adds_up_to_hmmlearns_log_likelihood(demo):
    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    hmm = HmmLikelihood(n_iter=2).fit([X], [demo.labels])
    Z = hmm._standardised(X[::10])[:2000]
    cond = hmm.conditional_log_likelihood(Z)
    assert cond.sum() == pytest.approx(hmm.hmm_.score(Z), rel=1e-9)
    # its score: near 0 on the demonstration, far above on a push it never saw
    [(own, m)] = hmm.series(_run(demo))
    assert m == 1 and abs(float(np.median(own))) < 1.0
    assert run_score(hmm.series(_jammed(demo))[0][0], 1) > 6.0


def test_comparison_ranks_a_detector_by_how_it_separates_failures(demo):
    runs = [synthetic_demo(seed=s) for s in (1, 2, 3)]
    nominal = [_run(d) for d in runs]
    jams = [_jammed(d, at_s=t) for d, t in zip(runs, (18.0, 22.0, 25.0), strict=True)]
    det = FailureDetector(persistence=10, force_margin=1.25).fit(demo.force, demo.labels, 3)
    fmax = float(np.linalg.norm(demo.force, axis=1).max())
    res = compare([StageDistance("tadmp", det), ForceThreshold(fmax)], nominal, {"push": jams})
    for name in ("tadmp", "force threshold"):
        assert res["roc"][name]["auc"] == pytest.approx(1.0)
        assert res["roc"][name]["by_cause"]["push"]["auc"] == pytest.approx(1.0)
        fa = res["false_alarms"][name]
        assert fa["runs_flagged"] == 0 and fa["alarms_per_nominal_run"] == 0 and fa["n_nominal"] == 3
        d = res["delay"][name]["default"]
        assert d["detected"] == 3 and 0.0 <= d["median_s"] < 0.5
        assert res["delay"][name]["zero_false_alarms"]["detected"] == 3
    # a detector that scores nominal runs higher has an AUC of 0
    flipped = compare([StageDistance("tadmp", det)], jams, {"push": nominal})
    assert flipped["roc"]["tadmp"]["auc"] == pytest.approx(0.0)
    # delays are measured from each failure's onset
    d = res["delay"]["force threshold"]["default"]["values_s"]
    assert max(d) - min(d) < 0.05


def test_a_flag_before_the_failure_is_a_false_alarm_within_the_run_not_its_detection(demo):
    """A failure run is judged from EARLY_S before its onset on: an early push counts as a
    false alarm within the run; the delay is that of the flag at the real failure."""
    from tadmp.eval.detection import EARLY_S

    fmax = float(np.linalg.norm(demo.force, axis=1).max())
    jam = _jammed(demo, at_s=25.0)
    f = jam.force.copy()
    t = jam.t
    f[(t >= 5.0) & (t < 5.1)] += (0.0, 0.0, 20.0)  # 100 ms of a push long before the failure
    early = Run(t, f, jam.stage, jam.features, jam.onset_s)
    res = compare([ForceThreshold(fmax)], [_run(demo)], {"push": [early]})
    assert res["false_alarms"]["force threshold"]["failure_runs_flagged_early"] == 1
    d = res["delay"]["force threshold"]["default"]
    assert d["detected"] == 1 and -EARLY_S <= d["median_s"] < 0.5
    plain = compare([ForceThreshold(fmax)], [_run(demo)], {"push": [jam]})
    assert plain["false_alarms"]["force threshold"]["failure_runs_flagged_early"] == 0
