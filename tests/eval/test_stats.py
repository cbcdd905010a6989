import math

import numpy as np
import pytest
from scipy import stats as sps

from tadmp.eval.stats import bootstrap_ci, summarise, wilson


@pytest.mark.parametrize(("k", "n"), [(0, 10), (1, 20), (8, 10), (51, 51), (13, 40)])
def test_wilson_interval_matches_scipy(k, n):
    ref = sps.binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    lo, hi = wilson(k, n)
    assert lo == pytest.approx(ref.low, abs=2e-4) and hi == pytest.approx(ref.high, abs=2e-4)


def test_wilson_of_no_trials_is_undefined():
    assert all(math.isnan(v) for v in wilson(0, 0))


def test_bootstrap_interval_covers_the_mean_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    small, large = rng.normal(5, 1, 20), rng.normal(5, 1, 2000)
    lo_s, hi_s = bootstrap_ci(small)
    lo_l, hi_l = bootstrap_ci(large)
    assert lo_s < small.mean() < hi_s and lo_l < large.mean() < hi_l
    assert (hi_l - lo_l) < 0.3 * (hi_s - lo_s)
    assert bootstrap_ci(np.array([np.nan]))[0] != bootstrap_ci(np.array([np.nan]))[0]  # NaN


def test_summarise_uses_the_sample_std_and_drops_non_finite():
    s = summarise(np.array([1.0, 2.0, 3.0, np.nan, np.inf]))
    assert s["n"] == 3 and s["mean"] == 2.0 and s["std"] == pytest.approx(1.0)
    assert s["min"] == 1.0 and s["max"] == 3.0
    assert summarise(np.array([]))["n"] == 0


@pytest.mark.parametrize("stat", ["mean", "median"])
def test_bootstrap_interval_matches_scipy(stat):
    """The percentile interval of the mean or the median, against scipy.stats.bootstrap on a skewed
    sample (the two statistics differ there); both resample, so they agree to a few % of the width."""
    v = np.random.default_rng(3).exponential(2.0, 60)
    v_with_gaps = np.append(v, [np.nan, np.inf, -np.inf])  # non-finite values are dropped
    lo, hi = bootstrap_ci(v_with_gaps, stat, n_boot=20000, seed=0)
    ref = sps.bootstrap((v,), np.mean if stat == "mean" else np.median, n_resamples=20000,
                        method="percentile", confidence_level=0.95,
                        random_state=np.random.default_rng(1)).confidence_interval  # fmt: skip
    width = ref.high - ref.low
    assert lo == pytest.approx(ref.low, abs=0.04 * width)
    assert hi == pytest.approx(ref.high, abs=0.04 * width)
    assert bootstrap_ci(v, stat, n_boot=500, seed=4) == bootstrap_ci(v, stat, n_boot=500, seed=4)
    assert bootstrap_ci(v, stat, n_boot=500, seed=4) != bootstrap_ci(v, stat, n_boot=500, seed=5)
    if stat == "mean":
        assert bootstrap_ci(v) == bootstrap_ci(v, "mean", n_boot=2000, seed=0)  # the defaults
    with pytest.raises(ValueError, match="mean' or 'median"):
        bootstrap_ci(v, "mode")


def test_summarise_reports_every_field():
    s = summarise(np.array([4.0, 1.0, 2.0, 3.0, np.nan]))
    assert s == {"n": 4, "mean": 2.5, "std": pytest.approx(np.std([1, 2, 3, 4], ddof=1)),
                 "min": 1.0, "max": 4.0, "ci95": list(bootstrap_ci(np.array([1.0, 2, 3, 4])))}  # fmt: skip
    assert summarise(np.array([1.0, 2.0]))["std"] == pytest.approx(math.sqrt(0.5))
    one = summarise(np.array([7.0]))
    assert one["n"] == 1 and one["std"] == 0.0 and one["ci95"] == [7.0, 7.0]
    empty = summarise(np.array([np.nan]))
    assert empty["n"] == 0 and set(empty) == set(s)
    assert all(math.isnan(empty[k]) for k in ("mean", "std", "min", "max"))
    assert all(math.isnan(x) for x in empty["ci95"])


def test_clopper_pearson_is_the_exact_interval():
    from scipy.stats import beta

    from tadmp.eval.stats import clopper_pearson

    lo, hi = clopper_pearson(3, 20)
    assert lo == pytest.approx(beta.ppf(0.025, 3, 18)) and hi == pytest.approx(beta.ppf(0.975, 4, 17))
    assert clopper_pearson(0, 5)[0] == 0.0 and clopper_pearson(5, 5)[1] == 1.0
    assert all(math.isnan(v) for v in clopper_pearson(0, 0))
