"""Stage classifiers compared on the same trials: the paper's QDA, tadmp's QDA with phases, the
paper's QDA with tadmp's temporal filter, and the obvious alternatives (LDA, Gaussian naive Bayes,
a left-to-right Gaussian HMM)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.core.features import stage_features
from tadmp.core.stages import StageClassifier
from tadmp.data.demonstration import Demonstration

__all__ = ["PHASED", "fit_baselines", "labelled_hmm"]

PHASED = "qda_phases"
"""The identifier of tadmp's default classifier among the baselines
(:data:`tadmp.eval.names.CLASSIFIERS`)."""

Predictor = Callable[[NDArray[np.float64], float], NDArray[np.int64]]


def fit_baselines(demo: Demonstration, reg_param: float = 0.01) -> dict[str, Predictor]:
    """Fit every classifier on one labelled demonstration, keyed by its identifier
    (:data:`tadmp.eval.names.CLASSIFIERS`); each predicts stages from features
    ``X`` (n, 9) (goal-relative, as eq. 4) sampled every ``dt`` seconds."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.naive_bayes import GaussianNB

    X = stage_features(demo.position, demo.force, demo.velocity, demo.goal)
    y = demo.require_labels()
    dt = demo.sample_period
    qda = StageClassifier(reg_param=reg_param, phases=1).fit(X, y, dt=dt)
    phased = StageClassifier(reg_param=reg_param).fit(X, y, dt=dt)
    filt = StageClassifier(reg_param=reg_param, temporal_filter=True, phases=1).fit(X, y, dt=dt)
    mean, scale = qda.scaler_mean_, qda.scaler_scale_
    Z = (X - mean) / scale
    lda = LinearDiscriminantAnalysis(solver="lsqr", shrinkage="auto").fit(Z, y)
    gnb = GaussianNB().fit(Z, y)
    out: dict[str, Predictor] = {
        "qda_paper": lambda X_, dt_: qda.predict(X_, dt=dt_),
        "qda_phases": lambda X_, dt_: phased.predict(X_, dt=dt_),
        "qda_filter": lambda X_, dt_: filt.predict(X_, dt=dt_),
        "lda": lambda X_, dt_: lda.predict((X_ - mean) / scale).astype(np.int64),
        "naive_bayes": lambda X_, dt_: gnb.predict((X_ - mean) / scale).astype(np.int64),
    }
    import importlib.util

    if importlib.util.find_spec("hmmlearn") is None:  # pragma: no cover - the eval extra has it
        return out
    K = len(demo.stage_names)
    hmm = labelled_hmm(Z, y, K, np.bincount(y, minlength=K).astype(float), reg_param)
    out["hmm_viterbi"] = lambda X_, dt_: hmm.predict((X_ - mean) / scale).astype(np.int64)
    return out


def labelled_hmm(
    Z: NDArray[np.float64],
    states: NDArray[np.int64],
    n_states: int,
    dwell: NDArray[np.float64],
    reg: float,
    *,
    n_iter: int = 0,
    lengths: list[int] | None = None,
) -> Any:
    """A left-to-right Gaussian HMM (hmmlearn's ``GaussianHMM``, full covariances) from labelled
    samples ``Z`` (n, d) in ``states`` (n,): it starts in state 0; state ``s`` moves to ``s + 1``
    with probability ``1 / dwell_s`` (samples, at least 2) per sample; each state's Gaussian is its
    samples' mean and covariance plus ``reg`` on the diagonal. ``n_iter > 0``: that many EM steps
    on the transitions, means and covariances (``lengths``: the samples of each sequence; zero
    transitions stay zero, so the chain stays left to right), then ``reg`` on the diagonal again.
    """
    from hmmlearn.hmm import GaussianHMM

    S, d = int(n_states), Z.shape[1]
    hmm = GaussianHMM(n_components=S, covariance_type="full", n_iter=int(n_iter), init_params="",
                      params="tmc" if n_iter else "", min_covar=reg, random_state=0)  # fmt: skip
    hmm.n_features = d
    hmm.startprob_ = np.r_[1.0, np.zeros(S - 1)]
    trans = np.zeros((S, S))
    for s in range(S):
        stay = 1.0 - 1.0 / max(float(dwell[s]), 2.0) if s < S - 1 else 1.0
        trans[s, s] = stay
        if s < S - 1:
            trans[s, s + 1] = 1.0 - stay
    hmm.transmat_ = trans
    hmm.means_ = np.array([Z[states == s].mean(axis=0) for s in range(S)])
    hmm.covars_ = np.array([np.cov(Z[states == s], rowvar=False) + reg * np.eye(d)
                            for s in range(S)])  # fmt: skip
    if n_iter > 0:
        hmm.fit(Z, lengths)
        hmm.covars_ = hmm.covars_ + reg * np.eye(d)  # a constant feature: not singular
    return hmm
