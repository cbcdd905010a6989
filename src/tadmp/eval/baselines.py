"""Stage classifiers compared on the same trials: the paper's QDA, tadmp's QDA with phases, the
paper's QDA with tadmp's temporal filter, and the obvious alternatives (LDA, Gaussian naive Bayes,
a left-to-right Gaussian HMM)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from tadmp.config import LEARN
from tadmp.core.features import stage_features
from tadmp.core.stages import StageClassifier
from tadmp.data.demonstration import Demonstration

__all__ = ["PHASED", "fit_baselines"]

PHASED = f"QDA, {LEARN.phases} phases per stage (tadmp)"
"""The name of tadmp's default classifier among the baselines."""

Predictor = Callable[[NDArray[np.float64], float], NDArray[np.int64]]


def fit_baselines(demo: Demonstration, reg_param: float = 0.01) -> dict[str, Predictor]:
    """Fit every classifier on one labelled demonstration; each predicts stages from features
    ``X`` (n, 9) (goal-relative, as eq. 4) sampled every ``dt`` seconds."""
    from sklearn.discriminant_analysis import LinearDiscriminantAnalysis
    from sklearn.naive_bayes import GaussianNB

    X = stage_features(demo.position, demo.force, demo.v, demo.p_goal)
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
        "QDA (paper, per sample)": lambda X_, dt_: qda.predict(X_, dt=dt_),
        PHASED: lambda X_, dt_: phased.predict(X_, dt=dt_),
        "QDA + left-to-right filter (tadmp)": lambda X_, dt_: filt.predict(X_, dt=dt_),
        "LDA": lambda X_, dt_: lda.predict((X_ - mean) / scale).astype(np.int64),
        "Gaussian naive Bayes": lambda X_, dt_: gnb.predict((X_ - mean) / scale).astype(np.int64),
    }
    try:
        from hmmlearn.hmm import GaussianHMM
    except ImportError:  # pragma: no cover - the eval extra brings it
        return out
    K = len(demo.stage_names)
    hmm = GaussianHMM(n_components=K, covariance_type="full", init_params="", params="")
    hmm.startprob_ = np.r_[1.0, np.zeros(K - 1)]
    counts = np.bincount(y, minlength=K).astype(float)
    trans = np.zeros((K, K))
    for k in range(K):
        stay = 1.0 - 1.0 / max(counts[k], 2.0) if k < K - 1 else 1.0
        trans[k, k] = stay
        if k < K - 1:
            trans[k, k + 1] = 1.0 - stay
    hmm.transmat_ = trans
    hmm.means_ = np.array([Z[y == k].mean(axis=0) for k in range(K)])
    hmm.covars_ = np.array(
        [np.cov(Z[y == k], rowvar=False) + reg_param * np.eye(Z.shape[1]) for k in range(K)]
    )
    out["left-to-right HMM (hmmlearn, Viterbi, offline)"] = lambda X_, dt_: hmm.predict(
        (X_ - mean) / scale
    ).astype(np.int64)
    return out
