"""QDA stage classifier (paper §II-D) with a fast posterior and an optional temporal filter."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.special import logsumexp

from tadmp._validation import check_positive, check_range
from tadmp.config import LEARN
from tadmp.errors import ConfigError, DataError, NotFittedError

__all__ = ["StageClassifier", "phase_classes", "phases_that_fit"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class StageClassifier:
    r"""Stage of the task from the goal-relative features ``u`` (paper eqs. 4-8).

    Each stage ``k`` is a Gaussian ``p(u | k) = N(mu_k, Sigma_k)`` (eq. 7) fitted by scikit-learn's
    ``QuadraticDiscriminantAnalysis`` on standardised features with ``reg_param`` (the approach stage
    has almost no force variance, so a raw covariance is singular). The stage is
    ``L = argmax_k p(k | u)`` (eq. 8).

    Inference never calls scikit-learn: the per-class whitening matrices
    ``W_k = R_k S_k^{-1/2}`` are stacked so that one ``(9, 9 K)`` product gives every class's
    Mahalanobis norm; the result equals ``predict_proba`` of the fitted QDA to 1e-9.

    ``phases=M > 1`` goes beyond the paper: each stage is ``M`` Gaussians, one per ``1/M`` of the
    stage's demonstrated duration (its phases, as the three states of a left-to-right speech
    model's phoneme), fitted as ``K M`` QDA classes; ``p(k | u)`` is the sum of its phases'
    posteriors. One Gaussian must stretch over a whole stage: the approach from far above to a
    slow hover over the hole, whose tail a second demonstration's hover misses (a model from three
    demonstrations then calls another's hover ``insertion``). Phases follow the stage's course.
    ``M = 1`` is the paper.

    ``temporal_filter=True`` goes beyond the paper: forward filtering of a left-to-right hidden
    Markov chain over the QDA likelihoods of the phases. A phase only moves to the next one (the
    last phase of a stage to the next stage's first), with a per-tick switch probability
    ``dt / dwell_c`` from the demonstrated phase durations (times ``dwell_scale``). It removes
    most of the flicker at stage transitions.

    Parameters
    ----------
    reg_param : float
        QDA covariance regularisation in standardised units, in [0, 1].
    temporal_filter : bool
        Forward-filter the posteriors (see above).
    dwell_scale : float
        Multiplies the demonstrated dwell times in the filter's switch probability.
    priors : "empirical" or "uniform"
        Class priors: sample fractions (scikit-learn's default, the paper) or equal.
    phases : int
        Gaussians per stage (see above; 1: the paper).

    Attributes
    ----------
    n_stages_ : int
    n_classes_ : int
        ``n_stages_ * phases``: class ``c`` is phase ``c % phases`` of stage ``c // phases``.
    scaler_mean_, scaler_scale_ : ndarray, shape (n_features,)
    means_ : ndarray, shape (n_classes, n_features)
        Class means in standardised units.
    whiteners_ : ndarray, shape (n_classes, n_features, n_features)
    log_det_ : ndarray, shape (n_classes,)
        ``sum(log S_c)``.
    log_priors_ : ndarray, shape (n_classes,)
    dwell_s_ : ndarray, shape (n_classes,)
        Demonstrated duration of each class (s): a stage's duration over its phases.
    dt_ : float
        Sample period of the training data (s).
    """

    def __init__(
        self,
        *,
        reg_param: float = LEARN.reg_param,
        temporal_filter: bool = LEARN.temporal_filter,
        dwell_scale: float = 1.0,
        priors: str = "empirical",
        phases: int = LEARN.phases,
    ) -> None:
        self.reg_param = reg_param
        self.phases = phases
        self.temporal_filter = temporal_filter
        self.dwell_scale = dwell_scale
        self.priors = priors
        self.fast_batch = (
            True  # compiled batch kernels (log-likelihood, filter) when numba is there
        )
        self._belief: FloatArray | None = None

    # ------------------------------------------------------------------ fit
    def fit(
        self,
        X: FloatArray,
        y: IntArray,
        *,
        dt: float | None = None,
        n_recordings: int = 1,
        lengths: Sequence[int] | None = None,
    ) -> StageClassifier:
        """Fit on features ``X`` (n, n_features) and stage indices ``y`` (n,) in 0..K-1.

        ``dt`` (s) is the sample period, for the filter's dwell times: the temporal filter needs
        it (a 200 Hz recording taken for 1 kHz would dwell 5 times too briefly). ``n_recordings``:
        how many recordings ``X`` joins; a class's dwell time is its mean over them. ``lengths``:
        the samples of each recording, in order (default: the number of recordings is taken from
        ``n_recordings`` and a stage's phases follow each run of its label), so that the phases of
        a stage that ends one recording and starts the next are not one run.
        """
        from sklearn.discriminant_analysis import QuadraticDiscriminantAnalysis

        check_range(self.reg_param, "reg_param", 0.0, 1.0)
        check_phases(self.phases)
        if dt is None and self.temporal_filter:
            raise ConfigError(
                "the temporal filter needs the sample period: fit(X, y, dt=seconds_per_sample)"
            )
        if dt is not None:
            check_positive(dt, "dt")
        if self.priors not in ("empirical", "uniform"):
            raise ConfigError(f"priors must be 'empirical' or 'uniform', got {self.priors!r}")
        X = np.asarray(X, dtype=np.float64)
        y = np.asarray(y, dtype=np.int64)
        if X.ndim != 2 or y.shape != (X.shape[0],):
            raise DataError(f"X must be (n, d) and y (n,), got {X.shape} and {y.shape}")
        if int(n_recordings) < 1:
            raise ConfigError(f"n_recordings must be >= 1, got {n_recordings!r}")
        M = int(self.phases)
        n_stages = int(y.max()) + 1
        counts = np.bincount(y, minlength=n_stages)
        if np.any(counts < 2 * M):
            missing = [k for k in range(n_stages) if counts[k] < 2 * M]
            raise DataError(
                f"every stage needs at least {2 * M} labelled samples (2 per phase, {M} phases); "
                f"stage(s) {missing} have fewer"
            )
        classes = phase_classes(y, M, lengths)
        n_classes = n_stages * M
        per_class = np.bincount(classes, minlength=n_classes)
        if np.any(per_class < 2):
            c = int(np.argmin(per_class))
            raise DataError(
                f"phase {c % M} of stage {c // M} has {per_class[c]} samples: its label runs are "
                f"too short for {M} phases; use fewer phases"
            )
        self.n_stages_ = n_stages
        self.n_classes_ = n_classes
        self.n_features_in_ = X.shape[1]
        self.scaler_mean_ = X.mean(axis=0)
        scale = X.std(axis=0)
        self.scaler_scale_ = np.where(scale > 1e-12, scale, 1.0)
        Z = (X - self.scaler_mean_) / self.scaler_scale_
        priors = None if self.priors == "empirical" else np.full(n_classes, 1.0 / n_classes)
        qda = QuadraticDiscriminantAnalysis(reg_param=self.reg_param, priors=priors)
        qda.fit(Z, classes)
        self.qda_ = qda
        self.means_ = np.asarray(qda.means_, dtype=np.float64)
        self.whiteners_ = np.stack(
            [r * s**-0.5 for r, s in zip(qda.rotations_, qda.scalings_, strict=True)]
        )
        self.log_det_ = np.array([np.sum(np.log(s)) for s in qda.scalings_])
        self.log_priors_ = np.log(np.asarray(qda.priors_, dtype=np.float64))
        self.dt_ = 1e-3 if dt is None else float(dt)
        self.dwell_s_ = np.bincount(classes, minlength=n_classes) * self.dt_ / int(n_recordings)
        self._prepare()
        return self

    def _prepare(self) -> None:
        """Stack the per-class factors for the fast path."""
        K, d = self.means_.shape  # K: the classes (stage phases)
        # y_k = z W_k - mu_k W_k  for all k in one product: (d,) @ (d, K d)
        self._w_all = np.concatenate(list(self.whiteners_), axis=1)  # (d, K d)
        self._b_all = np.concatenate(
            [self.means_[k] @ self.whiteners_[k] for k in range(K)]
        )  # (K d,)
        self._const = -0.5 * self.log_det_  # (K,)
        self._inv_scale = 1.0 / self.scaler_scale_
        self._w_folded = self._w_all * self._inv_scale[:, None]  # (d, K d)
        self._b_folded = self._b_all + (self.scaler_mean_ * self._inv_scale) @ self._w_all
        self._block_sum = np.kron(np.eye(K), np.ones((d, 1)))  # (K d, K)
        self._belief = None

    def _check_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise NotFittedError("this StageClassifier is not fitted; call fit(X, y) first")

    # ------------------------------------------------------------ inference
    def log_likelihood(self, X: FloatArray) -> FloatArray:
        """``log p(u | c)`` of every class (stage phase) up to a shared constant, shape
        (n, n_classes); with one phase per stage the classes are the stages."""
        self._check_fitted()
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        if X.shape[1] != self.n_features_in_:
            raise DataError(f"expected {self.n_features_in_} features, got {X.shape[1]}")
        from tadmp.core import kernels

        if kernels.AVAILABLE and self.fast_batch:
            out = np.empty((X.shape[0], self.n_classes_))
            kernels.log_likelihood_batch(np.ascontiguousarray(X), self._w_folded, self._b_folded,
                                         self._block_sum, self._const, False, out)  # fmt: skip
            return out
        Y = X @ self._w_folded  # (n, K d): standardisation folded into the whiteners
        Y -= self._b_folded
        Y *= Y
        norm2 = Y @ self._block_sum  # (n, K): sum of squares per class, as one product
        return -0.5 * norm2 + self._const

    def predict_proba(self, X: FloatArray, *, dt: float | None = None) -> FloatArray:
        """Posterior ``p(k | u)`` per sample, shape (n, n_stages).

        Per sample (the paper) unless ``temporal_filter``; then the filtered posterior of the
        sequence ``X`` (in time order, sample period ``dt``, default the training one).
        """
        from tadmp.core import kernels

        if kernels.AVAILABLE and self.fast_batch and not self.temporal_filter:
            self._check_fitted()
            X = np.ascontiguousarray(np.atleast_2d(np.asarray(X, dtype=np.float64)))
            if X.shape[1] != self.n_features_in_:
                raise DataError(f"expected {self.n_features_in_} features, got {X.shape[1]}")
            post = np.empty((X.shape[0], self.n_classes_))
            kernels.log_likelihood_batch(X, self._w_folded, self._b_folded, self._block_sum,
                                         self._const + self.log_priors_, True, post)  # fmt: skip
            return self._stage_sum(post)
        ll = self.log_likelihood(X)
        if not self.temporal_filter:
            lp = ll + self.log_priors_
            lp -= lp.max(axis=1, keepdims=True)
            p = np.exp(lp)
            p /= p.sum(axis=1, keepdims=True)
            return self._stage_sum(p)
        log_a = self._log_transitions(self._train_dt() if dt is None else dt)
        out = np.empty_like(ll)
        belief = self._initial_belief()
        if kernels.AVAILABLE and self.fast_batch:  # the same recursion, compiled
            kernels.filter_sequence(ll, log_a[0], log_a[1], belief, out)
            return self._stage_sum(out)
        for i in range(ll.shape[0]):
            belief = self._filter_step(belief, ll[i], log_a)
            out[i] = np.exp(belief)
        return self._stage_sum(out)

    def _stage_sum(self, p: FloatArray) -> FloatArray:
        """Class posteriors (n, n_classes) -> stage posteriors (n, n_stages)."""
        M = self.n_classes_ // self.n_stages_
        if M == 1:
            return p
        return p.reshape(p.shape[0], self.n_stages_, M).sum(axis=2)

    def predict(self, X: FloatArray, *, dt: float | None = None) -> IntArray:
        """Stage index per sample, shape (n,)."""
        return np.argmax(self.predict_proba(X, dt=dt), axis=1).astype(np.int64)

    # ---------------------------------------------------------------- online
    def reset(self) -> None:
        """Forget the filter state (start of a new execution)."""
        self._belief = None

    def update(self, u: FloatArray, dt: float | None = None) -> FloatArray:
        """Posterior for one new sample ``u`` (n_features,), shape (n_stages,).

        The fast path of :meth:`predict_proba`: a few small numpy operations, no scikit-learn.
        """
        z = (u - self.scaler_mean_) * self._inv_scale
        y = z @ self._w_all - self._b_all
        ll = self._const - 0.5 * (y * y).reshape(self.n_classes_, -1).sum(axis=1)
        if not self.temporal_filter:
            lp = ll + self.log_priors_
            p = np.exp(lp - lp.max())
            p /= p.sum()
        else:
            if self._belief is None:
                self._belief = self._initial_belief()
            log_a = self._log_transitions(self._train_dt() if dt is None else dt)
            self._belief = self._filter_step(self._belief, ll, log_a)
            p = np.exp(self._belief)
        return p if self.n_classes_ == self.n_stages_ else self._stage_sum(p[None, :])[0]

    def get_online_state(self) -> dict[str, FloatArray]:
        """The online state by name: ``belief`` (n_classes_,), the filter's log probabilities
        (its initial value before the first :meth:`update`)."""
        belief = self._belief if self._belief is not None else self._initial_belief()
        return {"belief": belief}

    def set_online_state(self, state: dict[str, FloatArray]) -> None:
        """Continue from a state :meth:`get_online_state` gave (the filter's belief; nothing
        without the temporal filter, which keeps none)."""
        if self.temporal_filter:
            self._belief = np.array(state["belief"], dtype=np.float64)

    def compiled_constants(self) -> dict[str, Any]:
        """What a compiled :meth:`update` needs, by name: the filter switch, the phases, the
        whiteners with the standardisation folded in (``w`` (d, C d), ``b`` (C d,), ``const``
        (C,)), the log priors and the dwell times (s) of the C classes."""
        self._check_fitted()
        return {"filter": float(self.temporal_filter), "phases": float(self.phases),
                "w": self._w_folded, "b": self._b_folded, "const": self._const,
                "prior": self.log_priors_, "dwell": self.dwell_s_ * self.dwell_scale}  # fmt: skip

    # ---------------------------------------------------------------- filter
    def _train_dt(self) -> float:
        return float(self.dt_)

    def _initial_belief(self) -> FloatArray:
        b = np.full(self.n_classes_, -np.inf)
        b[0] = 0.0
        return b

    def _log_transitions(self, dt: float) -> tuple[FloatArray, FloatArray]:
        dwell = np.maximum(self.dwell_s_ * self.dwell_scale, dt)
        p_switch = np.clip(dt / dwell, 1e-12, 0.5)
        p_switch[-1] = 0.0
        with np.errstate(divide="ignore"):
            return np.log1p(-p_switch), np.log(p_switch)

    @staticmethod
    def _filter_step(
        belief: FloatArray, ll: FloatArray, log_a: tuple[FloatArray, FloatArray]
    ) -> FloatArray:
        stay, move = log_a
        prior = belief + stay
        prior[1:] = np.logaddexp(prior[1:], belief[:-1] + move[:-1])
        post = prior + ll
        return post - logsumexp(post)

    # ---------------------------------------------------------- persistence
    def get_params(self) -> dict[str, object]:
        return {
            "reg_param": float(self.reg_param),
            "temporal_filter": bool(self.temporal_filter),
            "dwell_scale": float(self.dwell_scale),
            "priors": str(self.priors),
            "phases": int(self.phases),
        }

    def fitted_arrays(self) -> dict[str, FloatArray]:
        self._check_fitted()
        return {
            "scaler_mean": self.scaler_mean_,
            "scaler_scale": self.scaler_scale_,
            "means": self.means_,
            "whiteners": self.whiteners_,
            "log_det": self.log_det_,
            "log_priors": self.log_priors_,
            "dwell_s": self.dwell_s_,
            "dt": np.array([self.dt_]),
        }

    @classmethod
    def from_arrays(
        cls, params: dict[str, object], arrays: dict[str, FloatArray]
    ) -> StageClassifier:
        """Rebuild a fitted classifier (no scikit-learn object is restored). ``params`` without
        ``phases`` (files before phases): one per stage."""
        clf = cls(**{"phases": 1, **params})  # type: ignore[arg-type]
        means = np.asarray(arrays["means"], dtype=np.float64)
        K, d = means.shape  # K: the classes
        M = int(clf.phases)
        if M < 1 or K % M:
            raise DataError(f"{K} classifier classes do not split into {M} phases per stage")
        shapes = {
            "scaler_mean": (d,),
            "scaler_scale": (d,),
            "whiteners": (K, d, d),
            "log_det": (K,),
            "log_priors": (K,),
            "dwell_s": (K,),
            "dt": (1,),
        }
        for name, shape in shapes.items():
            if np.shape(arrays[name]) != shape:
                raise DataError(
                    f"classifier array {name!r} has shape {np.shape(arrays[name])}, "
                    f"expected {shape}"
                )
        clf.n_stages_, clf.n_classes_, clf.n_features_in_ = K // M, K, d
        clf.means_ = means
        clf.scaler_mean_ = np.asarray(arrays["scaler_mean"], dtype=np.float64)
        clf.scaler_scale_ = np.asarray(arrays["scaler_scale"], dtype=np.float64)
        clf.whiteners_ = np.asarray(arrays["whiteners"], dtype=np.float64)
        clf.log_det_ = np.asarray(arrays["log_det"], dtype=np.float64)
        clf.log_priors_ = np.asarray(arrays["log_priors"], dtype=np.float64)
        clf.dwell_s_ = np.asarray(arrays["dwell_s"], dtype=np.float64)
        clf.dt_ = float(arrays["dt"][0])
        clf._prepare()
        return clf


def check_phases(phases: object) -> int:
    """``phases`` as an int in 1..20, or a :class:`ConfigError`."""
    if isinstance(phases, bool) or not isinstance(phases, (int, np.integer)):
        raise ConfigError(f"phases must be an integer in 1..20, got {phases!r}")
    if not 1 <= int(phases) <= 20:
        raise ConfigError(f"phases must be in 1..20, got {phases!r}")
    return int(phases)


def phase_classes(labels: IntArray, phases: int, lengths: Sequence[int] | None = None) -> IntArray:
    """The class of each sample (n,): ``stage * phases + phase``, where the phase is which
    ``1/phases`` of its run of equal labels (within its recording, ``lengths`` (n_recordings,)
    samples each, in order) the sample lies in."""
    y = np.asarray(labels, dtype=np.int64)
    M = int(phases)
    if lengths is None:
        lengths = [y.shape[0]]
    if sum(int(n) for n in lengths) != y.shape[0]:
        raise DataError(f"lengths add up to {sum(lengths)} samples, the labels are {y.shape[0]}")
    phase = np.zeros_like(y)
    start = 0
    for n in lengths:
        seg = y[start : start + int(n)]
        cuts = np.flatnonzero(np.diff(seg)) + 1
        for a, b in zip(np.r_[0, cuts], np.r_[cuts, seg.shape[0]], strict=True):
            phase[start + a : start + b] = np.minimum(np.arange(b - a) * M // (b - a), M - 1)
        start += int(n)
    return y * M + phase


def phases_that_fit(
    labels: IntArray, phases: int, lengths: Sequence[int] | None = None, min_samples: int = 2
) -> int:
    """The largest number of phases up to ``phases`` for which every class of
    :func:`phase_classes` has at least ``min_samples`` samples (scikit-learn's QDA wants more
    samples than features in each class). 1 when not even two phases per stage fit."""
    y = np.asarray(labels, dtype=np.int64)
    K = int(y.max()) + 1 if y.size else 1
    for m in range(int(phases), 1, -1):
        if np.all(np.bincount(phase_classes(y, m, lengths), minlength=K * m) >= min_samples):
            return m
    return 1
