import numpy as np
import pytest

from tadmp import StageClassifier
from tadmp.core.features import stage_features
from tadmp.core.segments import accuracy
from tadmp.core.stages import phase_classes, phases_that_fit
from tadmp.errors import ConfigError, DataError, NotFittedError


@pytest.fixture(scope="module")
def xy(demo):
    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    return X, demo.labels


@pytest.fixture(scope="module")
def clf(xy):
    return StageClassifier(reg_param=0.01).fit(*xy)


@pytest.mark.parametrize("phases", [1, 3])
def test_fast_posterior_equals_sklearn_predict_proba(xy, demo, phases):
    """A stage's posterior is the sum of its phases' posteriors under scikit-learn's QDA fitted
    on the phase classes."""
    clf = StageClassifier(reg_param=0.01, phases=phases).fit(*xy)
    X = stage_features(demo.position, demo.force + 0.3, demo.velocity, demo.goal)  # off the training set
    per_class = clf.qda_.predict_proba((X - clf.scaler_mean_) / clf.scaler_scale_)
    assert per_class.shape == (X.shape[0], 3 * phases)
    ref = per_class.reshape(-1, 3, phases).sum(axis=2)
    fast = clf.predict_proba(X)
    assert np.max(np.abs(fast - ref)) < 1e-9
    online = np.array([clf.update(x) for x in X[::97]])
    assert np.max(np.abs(online - ref[::97])) < 1e-9


def test_phases_split_each_run_of_a_stage_by_time():
    y = np.r_[[0] * 6, [1] * 3, [2] * 7]
    np.testing.assert_array_equal(
        phase_classes(y, 3), np.r_[0, 0, 1, 1, 2, 2, 3, 4, 5, 6, 6, 6, 7, 7, 8, 8]
    )
    np.testing.assert_array_equal(phase_classes(y, 1), y)
    # two recordings: a stage that ends one and starts the next is two runs
    two = np.r_[[0] * 4, [0] * 4]
    np.testing.assert_array_equal(phase_classes(two, 2, lengths=[4, 4]), np.tile([0, 0, 1, 1], 2))
    np.testing.assert_array_equal(phase_classes(two, 2), np.r_[0, 0, 0, 0, 1, 1, 1, 1])
    with pytest.raises(DataError, match="lengths"):
        phase_classes(two, 2, lengths=[4, 3])


def test_phases_follow_a_stage_that_one_gaussian_stretches_over(xy):
    """Stage 0 travels far (x = 10) and ends in a hover (x = 2) next to stage 1 (x = 0): one
    Gaussian spreads over both and gives a hover a little lower than the demonstrated one to
    stage 1; a Gaussian per third of the stage keeps it in stage 0."""
    rng = np.random.default_rng(0)
    far, hover, other = rng.normal(10, 1, 400), rng.normal(2, 0.3, 200), rng.normal(0, 1, 300)
    X = np.r_[far, hover, other][:, None]
    y = np.r_[np.zeros(600), np.ones(300)].astype(int)
    lower_hover = np.array([[1.6], [1.8]])
    one = StageClassifier(phases=1).fit(X, y)
    three = StageClassifier(phases=3).fit(X, y)
    np.testing.assert_array_equal(one.predict(lower_hover), [1, 1])
    np.testing.assert_array_equal(three.predict(lower_hover), [0, 0])
    assert three.n_classes_ == 6 and three.means_.shape == (6, 1)
    # the phases' dwell times add up to the stage's
    Xd, yd = xy
    a, b = StageClassifier(phases=1).fit(Xd, yd), StageClassifier(phases=3).fit(Xd, yd)
    np.testing.assert_allclose(b.dwell_s_.reshape(3, 3).sum(axis=1), a.dwell_s_)


def test_the_phases_that_fit_short_stages():
    """Every phase needs 2 samples: a stage of one sample in the only recording allows one phase;
    beside a recording where it lasts longer, its phases come from that one."""
    short = np.r_[[0] * 10, [1], [2] * 10]
    assert phases_that_fit(short, 3) == 1
    assert phases_that_fit(np.r_[[0] * 10, [1] * 4, [2] * 10], 3) == 2
    both = np.r_[short, [0] * 10, [1] * 6, [2] * 10]
    assert phases_that_fit(both, 3, [21, 26]) == 3
    assert phases_that_fit(both, 1, [21, 26]) == 1
    assert phases_that_fit(both, 3, [21, 26], min_samples=5) == 1


def test_phase_errors(xy):
    X, y = xy
    for bad in (0, 21, 2.5, True):
        with pytest.raises(ConfigError, match="phases"):
            StageClassifier(phases=bad).fit(X, y)
    # a stage whose label flickers in runs of one sample cannot be split into phases
    flicker = np.r_[np.zeros(20), np.tile([1, 2], 10)].astype(int)
    Xf = np.random.default_rng(0).normal(size=(40, 9))
    StageClassifier(phases=1).fit(Xf, flicker)
    with pytest.raises(DataError, match="too short"):
        StageClassifier(phases=3).fit(Xf, flicker)


def test_classifies_the_training_demo(clf, xy):
    X, y = xy
    assert accuracy(y, clf.predict(X)) > 0.97


def test_goal_relative_features_need_no_retraining(clf, demo):
    shift = np.array([0.0, -0.1, 0.0])
    X = stage_features(demo.position + shift, demo.force, demo.velocity, demo.goal + shift)
    assert accuracy(demo.labels, clf.predict(X)) > 0.97


def test_temporal_filter_removes_flicker(xy):
    X, y = xy
    filt = StageClassifier(temporal_filter=True).fit(X, y, dt=1e-3)
    rng = np.random.default_rng(1)
    Xn = X + rng.normal(0, 0.5, X.shape) * X.std(axis=0)  # a noisy execution
    pred = filt.predict(Xn)
    plain = StageClassifier().fit(X, y).predict(Xn)
    switches = lambda p: int(np.count_nonzero(np.diff(p)))
    assert switches(pred) < switches(plain) / 3
    # on this heavy noise the filter trades no accuracy for the smoother sequence
    assert accuracy(y, pred) > accuracy(y, plain) - 0.01
    # online update gives the batch filtered posterior
    filt.reset()
    online = np.array([filt.update(x) for x in Xn[:3000]])
    np.testing.assert_allclose(online, filt.predict_proba(Xn[:3000]), atol=1e-12)


def test_round_trip_through_arrays(clf, xy):
    X, _ = xy
    again = StageClassifier.from_arrays(clf.get_params(), clf.fitted_arrays())
    np.testing.assert_allclose(again.predict_proba(X[::50]), clf.predict_proba(X[::50]), atol=1e-14)
    bad = dict(clf.fitted_arrays(), whiteners=np.zeros((2, 9, 9)))
    with pytest.raises(DataError, match="whiteners"):
        StageClassifier.from_arrays(clf.get_params(), bad)
    with pytest.raises(DataError, match="phases"):
        StageClassifier.from_arrays({**clf.get_params(), "phases": 2}, clf.fitted_arrays())
    # parameters without phases (files before them) are one phase per stage
    one = StageClassifier(phases=1).fit(*xy)
    params = {k: v for k, v in one.get_params().items() if k != "phases"}
    again = StageClassifier.from_arrays(params, one.fitted_arrays())
    assert again.n_stages_ == again.n_classes_ == 3
    np.testing.assert_allclose(again.predict_proba(X[::50]), one.predict_proba(X[::50]), atol=1e-14)


def test_any_number_of_stages(xy):
    X, y = xy
    four = np.where(np.arange(y.size) > 36000, 3, y)
    clf = StageClassifier().fit(X, four)
    assert clf.n_stages_ == 4
    assert clf.predict_proba(X[:10]).shape == (10, 4)


def test_errors():
    with pytest.raises(NotFittedError):
        StageClassifier().predict(np.zeros((1, 9)))
    with pytest.raises(DataError, match="at least 2"):
        StageClassifier(phases=1).fit(
            np.random.default_rng(0).normal(size=(10, 9)), np.r_[np.zeros(9), 1].astype(int)
        )


def test_uniform_priors_equal_sklearn_with_uniform_priors(xy):
    from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis

    X, y = xy
    clf = StageClassifier(priors="uniform", phases=1).fit(X, y)
    np.testing.assert_allclose(clf.log_priors_, np.log(np.full(3, 1 / 3)), rtol=1e-12)
    Z = (X - clf.scaler_mean_) / clf.scaler_scale_
    ref = QuadraticDiscriminantAnalysis(reg_param=0.01, priors=np.full(3, 1 / 3)).fit(Z, y)
    np.testing.assert_allclose(clf.predict_proba(X[::50]), ref.predict_proba(Z[::50]), atol=1e-9)
    empirical = StageClassifier(phases=1).fit(X, y)
    assert np.max(np.abs(empirical.predict_proba(X[::50]) - clf.predict_proba(X[::50]))) > 1e-6


def test_dwell_scale_sets_the_filter_transition_probability(xy):
    """Leaving phase c has probability dt / (dwell_c * dwell_scale) per sample."""
    X, y = xy
    slow = StageClassifier(temporal_filter=True, dwell_scale=4.0).fit(X, y, dt=1e-3)
    stay, move = slow._log_transitions(1e-3)
    dwell = np.bincount(phase_classes(y, slow.phases)) * 1e-3 * 4.0
    np.testing.assert_allclose(np.exp(move[:-1]), 1e-3 / dwell[:-1], rtol=1e-12)
    assert stay[-1] == 0.0
    plain = StageClassifier(temporal_filter=True).fit(X, y, dt=1e-3)
    # a slower chain stays longer in a stage: it enters alignment later than the plain one
    first = [np.argmax(c.predict(X) == 1) for c in (plain, slow)]
    assert first[1] >= first[0]
    assert np.max(np.abs(plain.predict_proba(X[::10]) - slow.predict_proba(X[::10]))) > 1e-6


def test_filter_dwell_times_follow_the_sample_period(xy):
    """Dwell times are samples x the given period: 200 Hz data dwells 5x longer than 1 kHz."""
    X, y = xy
    a = StageClassifier(temporal_filter=True).fit(X, y, dt=1e-3)
    b = StageClassifier(temporal_filter=True).fit(X, y, dt=5e-3)
    np.testing.assert_allclose(b.dwell_s_, 5 * a.dwell_s_)


def test_filter_without_a_sample_period_is_refused(xy):
    with pytest.raises(ConfigError, match="sample period"):
        StageClassifier(temporal_filter=True).fit(*xy)
