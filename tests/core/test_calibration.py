"""Split conformal calibration: the score decides the flag, the quantile holds its rate."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tadmp.core.calibration import conformal_scale, persisted, run_score, smallest_alpha
from tadmp.errors import ConfigError


@given(st.lists(st.floats(0, 10, allow_nan=False), min_size=0, max_size=40), st.integers(1, 8))
@settings(max_examples=200, deadline=None)
def test_persisted_is_the_largest_level_exceeded_on_n_consecutive_samples(values, n):
    r = np.array(values)
    brute = max((min(values[i - n + 1 : i + 1]) for i in range(n - 1, len(values))), default=0.0)
    assert persisted(r, n) == brute


def _flagged(det, d, thr, force, scale):
    """The detector's own rule (persistence, margin, sustain) at thresholds scaled by ``scale``."""
    return bool(det.failures(d, thr * scale, force=force).any())


@pytest.mark.parametrize(("margin", "sustain", "sustain_scale"),
                         [(None, 0, 1.0), (1.25, 0, 1.0), (1.25, 40, 1.0), (None, 25, 1.0),
                          (1.25, 40, 2.5)])  # fmt: skip
def test_a_run_is_flagged_exactly_when_its_score_exceeds_the_scale(model, demo, margin, sustain,
                                                                   sustain_scale):  # fmt: skip
    """The score is the scale at which the run stops being flagged: just below it the detector
    flags the run, just above it not, with every rule the detector has, the sustained rule's
    scale too (at the score itself the two sides round ``d > c thr`` and ``d / thr > c``
    apart)."""
    from tadmp import FailureDetector

    det = model.detector.with_params(force_margin=margin, sustain=sustain)
    det = FailureDetector.from_arrays(
        det.get_params(), {**det.fitted_arrays(), "sustain_scale": np.array([sustain_scale])})
    assert det.sustain_scale_ == sustain_scale
    rng = np.random.default_rng(4)
    for trial in range(4):
        force = demo.force + rng.normal(0.0, 1.5 + trial, demo.force.shape)
        force[12000:12400, 2] += 6.0 * (trial + 2)  # a push over the margin
        stage = demo.labels
        d, thr = det.evaluate(force, stage)
        s = det.run_score(d, thr, force)
        assert s > 0
        assert _flagged(det, d, thr, force, s * (1 - 1e-9))
        assert not _flagged(det, d, thr, force, s * (1 + 1e-9))
        assert not _flagged(det, d, thr, force, s * 1.5)


def test_the_sustained_rule_s_scale_divides_its_series():
    d = np.array([0.0, 3.0, 3.0, 3.0, 1.0])
    thr = np.ones(5)
    weak = np.zeros((5, 3))  # under the margin: the sustained rule alone can flag
    kw = {"persistence": 1, "min_failure_force_n": 1.0, "sustain": 2}
    assert run_score(d, thr, weak, **kw) == 3.0
    assert run_score(d, thr, weak, sustain_scale=1.5, **kw) == pytest.approx(2.0)


def test_without_a_margin_the_score_ignores_the_force():
    d = np.array([0.0, 3.0, 3.0, 3.0, 1.0])
    thr = np.ones(5)
    weak = np.zeros((5, 3))
    assert run_score(d, thr, weak, persistence=3) == 3.0
    assert run_score(d, thr, weak, persistence=3, min_failure_force_n=1.0) == 0.0  # all too weak
    assert run_score(d, thr, weak, persistence=3, min_failure_force_n=1.0, sustain=2) == 3.0
    assert run_score(d, thr, weak, persistence=6) == 0.0  # shorter than the persistence
    with pytest.raises(ConfigError):
        run_score(d, np.zeros(5), weak, persistence=1)


@pytest.mark.parametrize("n", [1, 4, 9, 10, 19, 20, 57, 200])
@pytest.mark.parametrize("alpha", [0.013, 0.047, 0.093, 0.21, 0.49])  # (n+1) alpha not whole:
def test_the_scale_is_crepes_conformal_quantile(n, alpha):
    """The same order statistic as crepes' split conformal regressor (the reference), and the
    same refusal where it gives an unbounded interval. (Where ``(n + 1) alpha`` is whole,
    crepes' ``int((1 - confidence)(n + 1))`` can round one rank down.)"""
    crepes = pytest.importorskip("crepes")
    scores = np.random.default_rng(n).gamma(2.0, 1.0, n)
    ref = crepes.ConformalRegressor().fit(residuals=scores)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        interval = ref.predict_int(y_hat=np.zeros(1), confidence=1 - alpha)
    if np.isinf(interval[0, 1]):
        with pytest.raises(ConfigError, match="smallest they allow is 1/\\(n\\+1\\)"):
            conformal_scale(scores, alpha)
        assert alpha < smallest_alpha(n)
    else:
        assert conformal_scale(scores, alpha) == pytest.approx(interval[0, 1], rel=1e-12)


def test_too_few_runs_name_the_smallest_alpha_and_the_runs_needed():
    with pytest.raises(ConfigError, match=r"smallest they allow is 1/\(n\+1\) = 0.167; give at "
                                          r"least 19 successful runs for alpha = 0.05"):
        conformal_scale([1.0] * 5, 0.05)
    assert conformal_scale([3.0, 1.0, 2.0, 5.0, 4.0], 1 / 6) == 5.0  # the largest: 1/(n+1)
    for bad in (0.0, 1.0, -0.1, float("nan")):
        with pytest.raises(ConfigError):
            conformal_scale([1.0, 2.0], bad)
    with pytest.raises(ConfigError):
        conformal_scale([], 0.5)


@pytest.mark.parametrize(("n", "alpha"), [(10, 0.1), (19, 0.05), (40, 0.05), (9, 0.2)])
def test_the_stated_rate_holds_on_exchangeable_runs(n, alpha):
    """Over many calibration/test splits of exchangeable scores, the false-alarm rate of a new
    run is at most alpha (within its binomial interval) and at least alpha - 1/(n+1)."""
    from scipy.stats import binomtest

    rng = np.random.default_rng(17)
    splits = 4000
    alarms = 0
    for _ in range(splits):
        s = rng.lognormal(0.0, 0.5, n + 1)  # any continuous distribution
        alarms += int(s[-1] > conformal_scale(s[:-1], alpha))
    ci = binomtest(alarms, splits).proportion_ci(0.999, method="exact")
    k = math.ceil((n + 1) * (1 - alpha) - 1e-12)
    exact = 1 - k / (n + 1)  # the rate of a continuous distribution, by exchangeability
    assert exact <= alpha + 1e-12
    assert ci.low <= exact <= ci.high
    assert exact >= alpha - smallest_alpha(n) - 1e-12
