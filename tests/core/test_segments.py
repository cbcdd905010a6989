import numpy as np

from tadmp.core.segments import (
    confusion_matrix,
    monotone_fit,
    monotone_intervals,
    transition_errors,
)


def test_monotone_fit_ignores_isolated_errors():
    y = np.array([0] * 10 + [2] + [0] * 5 + [1] * 10 + [0] + [1] * 3 + [2] * 6)
    fit = monotone_fit(y, 3)
    assert np.all(np.diff(fit) >= 0)
    assert fit.tolist() == [0] * 16 + [1] * 14 + [2] * 6


def test_intervals_and_transition_errors():
    t = np.arange(40) * 0.5
    true = np.array([0] * 15 + [1] * 15 + [2] * 10)
    pred = np.array([0] * 13 + [1] * 18 + [2] * 9)
    ivs = monotone_intervals(t, pred, ["a", "b", "c"])
    assert [(iv.name, iv.start) for iv in ivs] == [("a", 0.0), ("b", 6.5), ("c", 15.5)]
    np.testing.assert_allclose(transition_errors(t, true, pred, 3), [-1.0, 0.5])


def test_confusion_matrix_counts():
    c = confusion_matrix(np.array([0, 0, 1, 2]), np.array([0, 1, 1, 2]), 3)
    assert c.tolist() == [[1, 1, 0], [0, 1, 0], [0, 0, 1]]
