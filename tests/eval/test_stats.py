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
