import numpy as np
import pytest

from tadmp import StageClassifier
from tadmp.core.features import stage_features
from tadmp.core.segments import accuracy
from tadmp.errors import ConfigError, DataError, NotFittedError


@pytest.fixture(scope="module")
def xy(demo):
    X = stage_features(demo.position, demo.force, demo.v, demo.goal)
    return X, demo.labels


@pytest.fixture(scope="module")
def clf(xy):
    return StageClassifier(reg_param=0.01).fit(*xy)


def test_fast_posterior_equals_sklearn_predict_proba(clf, xy, demo):
    X = stage_features(demo.position, demo.force + 0.3, demo.v, demo.goal)  # off the training set
    ref = clf.qda_.predict_proba((X - clf.scaler_mean_) / clf.scaler_scale_)
    fast = clf.predict_proba(X)
    assert np.max(np.abs(fast - ref)) < 1e-9
    online = np.array([clf.update(x) for x in X[::97]])
    assert np.max(np.abs(online - ref[::97])) < 1e-9


def test_classifies_the_training_demo(clf, xy):
    X, y = xy
    assert accuracy(y, clf.predict(X)) > 0.97


def test_goal_relative_features_need_no_retraining(clf, demo):
    shift = np.array([0.0, -0.1, 0.0])
    X = stage_features(demo.position + shift, demo.force, demo.v, demo.goal + shift)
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
        StageClassifier().fit(
            np.random.default_rng(0).normal(size=(10, 9)), np.r_[np.zeros(9), 1].astype(int)
        )


def test_uniform_priors_equal_sklearn_with_uniform_priors(xy):
    from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis

    X, y = xy
    clf = StageClassifier(priors="uniform").fit(X, y)
    np.testing.assert_allclose(clf.log_priors_, np.log(np.full(3, 1 / 3)), rtol=1e-12)
    Z = (X - clf.scaler_mean_) / clf.scaler_scale_
    ref = QuadraticDiscriminantAnalysis(reg_param=0.01, priors=np.full(3, 1 / 3)).fit(Z, y)
    np.testing.assert_allclose(clf.predict_proba(X[::50]), ref.predict_proba(Z[::50]), atol=1e-9)
    empirical = StageClassifier().fit(X, y)
    assert np.max(np.abs(empirical.predict_proba(X[::50]) - clf.predict_proba(X[::50]))) > 1e-6


def test_dwell_scale_sets_the_filter_transition_probability(xy):
    """Leaving stage k has probability dt / (dwell_k * dwell_scale) per sample."""
    X, y = xy
    slow = StageClassifier(temporal_filter=True, dwell_scale=4.0).fit(X, y, dt=1e-3)
    stay, move = slow._log_transitions(1e-3)
    dwell = np.bincount(y) * 1e-3 * 4.0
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
