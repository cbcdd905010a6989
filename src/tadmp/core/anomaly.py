"""Force-based failure detector (paper §II-D.1, eqs. 9-10)."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive, check_range
from tadmp.config import LEARN
from tadmp.core.calibration import run_score
from tadmp.errors import ConfigError, DataError, NotFittedError

__all__ = ["FailureDetector", "run_length"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class FailureDetector:
    r"""Mahalanobis distance of the contact force to the predicted stage's force Gaussian.

    .. math::

        d(F) = (F - \mu_k)^T \Sigma_k^{-1} (F - \mu_k)          \quad (9)

        \text{failure} \iff d(F) > \mu_d + n_\sigma \sigma_d     \quad (10)

    ``mu_k``, ``Sigma_k`` are the mean and covariance of the demonstration's force in stage ``k``
    (the force block of that stage's Gaussian). ``mu_d`` and ``sigma_d`` are the mean and standard
    deviation of ``d`` over the demonstration's samples: per stage by default (each stage's own
    samples), or pooled over all samples (``statistics="pooled"``).

    Floors keep the detector usable: ``noise_floor_n**2`` is added to the diagonal of ``Sigma_k``
    (a stage without contact has almost no force variance, so without a floor every free-space sample
    would be an anomaly), and ``sigma_d`` is at least ``min_sigma_d``. ``shrinkage`` in [0, 1] pulls
    ``Sigma_k`` towards its mean variance (covariance shrinkage). A failure is declared once the
    threshold is exceeded on ``persistence`` consecutive samples (1 = the paper).

    ``transition_tolerant=True`` (beyond the paper) judges the force against the predicted stage
    and its neighbours ``k - 1`` and ``k + 1`` and keeps the best fit (smallest ``d / threshold``):
    the classifier's errors sit at stage transitions, where the force of first contact is normal
    for the next stage but anomalous for the one still predicted. ``False`` is the paper's rule.

    Parameters
    ----------
    n_sigma : float
        Threshold factor (the paper: 6).
    noise_floor_n : float
        Force standard deviation added to each covariance (N). The default 1 N covers more than the
        sensor noise: forces vary more between executions than within one, and the light first
        contact (0.5-1 N, before the demonstrated press) is neither free space nor pressing.
    min_sigma_d : float
        Smallest ``sigma_d`` allowed.
    statistics : "per_stage" or "pooled"
    persistence : int
        Consecutive samples over the threshold that make a failure.
    shrinkage : float
        Covariance shrinkage towards ``trace(Sigma)/3 I``.
    transition_tolerant : bool
        Also accept the force under the neighbouring stages (see above).
    force_margin : float or None
        Beyond the paper, for real data: a sample counts as over the threshold only if, besides,
        ``|F|`` exceeds ``force_margin`` times the largest ``|F|`` of the demonstration ("abnormal
        and harder than anything demonstrated"). Real successes vary more between trials than one
        demonstration's 6-sigma envelope, but do not push harder than it did; jams do. ``None``
        (default): the distance alone.
    noise_floor_nm : float
        With the torque (a detector fitted on the wrench, (n, 6)): the torque's standard deviation
        added to each covariance (N m), as ``noise_floor_n`` for the force.
    sustain : int
        Beyond the paper, with the force margin: consecutive samples over the threshold that make
        a failure whatever ``|F|`` (0: off). A light contact that stays abnormal is a failure too:
        a peg wedged in the hole's mouth presses 4 N sideways, under the margin, for 5-7 s. Brief
        abnormal forces are the margin's: on real successes they last up to 1.4 s.
    threshold_scale : float
        Every stage's threshold is ``(mu_d + n_sigma sigma_d) * threshold_scale``: 1 as fitted,
        else the scale calibrated on successful runs (:mod:`tadmp.core.calibration`).
    held_out : "all" or "sustained"
        What the held-out statistics of a fit on several demonstrations (``groups``) set:
        every stage's threshold (``"all"``), or, with the thresholds in-sample, the sustained
        rule's alone (``"sustained"``): that rule then counts samples whose distance exceeds
        ``sustain_scale_`` times the threshold, ``sustain_scale_`` the largest ratio over the
        stages of the held-out threshold to the in-sample one (1 without groups). The margin
        rule keeps another success's pushes quiet by the force; the sustained rule has no such
        guard, so it takes the variation between the demonstrations from the held-out ones.

    Fitted on ``(n, 3)`` forces the detector judges the force (the paper); on ``(n, 6)`` wrenches
    (force, then the torque about the TCP) it judges both in one distance: ``F`` in eqs. (9-10)
    is then the wrench. The force margin always reads the force part.
    """

    def __init__(
        self,
        *,
        n_sigma: float = LEARN.n_sigma,
        noise_floor_n: float = LEARN.noise_floor_n,
        min_sigma_d: float = LEARN.min_sigma_d,
        statistics: str = LEARN.statistics,
        persistence: int = 1,  # the paper's rule; TaskModel.learn uses LEARN's
        shrinkage: float = LEARN.shrinkage,
        transition_tolerant: bool = LEARN.transition_tolerant,
        force_margin: float | None = None,  # the paper's detector; TaskModel.learn uses LEARN's
        noise_floor_nm: float = LEARN.noise_floor_nm,
        sustain: int = 0,  # off (the paper); TaskModel.learn sets LEARN.sustained_s
        threshold_scale: float = 1.0,
        held_out: str = "all",
    ) -> None:
        self.n_sigma = n_sigma
        self.noise_floor_n = noise_floor_n
        self.min_sigma_d = min_sigma_d
        self.statistics = statistics
        self.persistence = persistence
        self.shrinkage = shrinkage
        self.transition_tolerant = transition_tolerant
        self.force_margin = force_margin
        self.noise_floor_nm = noise_floor_nm
        self.sustain = sustain
        self.threshold_scale = threshold_scale
        self.held_out = held_out
        self.fast_batch = True  # compiled evaluate() when numba is there
        self._count = 0
        self._long = 0

    def fit(
        self,
        force: FloatArray,
        labels: IntArray,
        n_stages: int | None = None,
        groups: NDArray[np.generic] | None = None,
    ) -> FailureDetector:
        """Fit on the demonstration's force (n, 3) (N), or its wrench (n, 6) (N, then N m about
        the TCP), and stage indices (n,).

        ``groups`` (n,): which demonstration each sample comes from, for a fit on several. Then
        ``mu_d`` and ``sigma_d`` are also taken from the distances of each demonstration under
        the Gaussians of the others (leave one demonstration out), and each is the larger of
        that and the in-sample value: the threshold is set on distances of a demonstration the
        Gaussians have not seen, so that the variation between demonstrations is not an alarm
        (in-sample distances are smaller than a new demonstration's;
        ``benchmarks/hiro_several.py`` compares both).
        """
        check_positive(self.n_sigma, "n_sigma")
        check_range(self.noise_floor_n, "noise_floor_n", 0.0, 1e6)
        check_range(self.noise_floor_nm, "noise_floor_nm", 0.0, 1e6)
        check_range(self.min_sigma_d, "min_sigma_d", 0.0, 1e12)
        check_range(self.shrinkage, "shrinkage", 0.0, 1.0)
        if self.statistics not in ("per_stage", "pooled"):
            raise ConfigError(
                f"statistics must be 'per_stage' or 'pooled', got {self.statistics!r}"
            )
        if int(self.persistence) < 1:
            raise ConfigError(f"persistence must be >= 1 sample, got {self.persistence!r}")
        if self.held_out not in ("all", "sustained"):
            raise ConfigError(f"held_out must be 'all' or 'sustained', got {self.held_out!r}")
        if self.force_margin is not None:
            check_positive(self.force_margin, "force_margin")
        force = np.asarray(force, dtype=np.float64)
        labels = np.asarray(labels, dtype=np.int64)
        if force.ndim != 2 or force.shape[1] not in (3, 6) or labels.shape != (force.shape[0],):
            raise DataError(
                f"force must be (n, 3) (or a wrench, (n, 6)) and labels (n,), got {force.shape}, "
                f"{labels.shape}"
            )
        if groups is not None:
            groups = np.asarray(groups)
            if groups.shape != labels.shape:
                raise DataError(f"groups must be (n,) as the labels, got {groups.shape}")
        K = int(labels.max()) + 1 if n_stages is None else int(n_stages)
        self.means_, self.covariances_ = self._gaussians(force, labels, K)
        self.precisions_ = np.linalg.inv(self.covariances_)
        mu, sd = self._statistics(self.distance(force, labels), labels, K)
        self.sustain_scale_ = 1.0
        if groups is not None:
            cv = self._held_out_distances(force, labels, groups, K)
            if cv is not None:  # never below the in-sample statistics
                mu_cv, sd_cv = self._statistics(*cv, K)
                mu_h, sd_h = np.fmax(mu, mu_cv), np.fmax(sd, sd_cv)
                if self.held_out == "all":
                    mu, sd = mu_h, sd_h
                else:
                    floor = self.min_sigma_d
                    held = self._eq10(mu_h, np.maximum(sd_h, floor))
                    own = self._eq10(mu, np.maximum(sd, floor))
                    self.sustain_scale_ = float(np.max(held / own))
        self.mu_d_ = mu
        self.sigma_d_ = np.maximum(sd, self.min_sigma_d)
        f3 = force[:, :3]
        self.max_force_n_ = float(np.sqrt(np.einsum("ij,ij->i", f3, f3)).max())
        self._finish()
        return self

    def _gaussians(
        self, force: FloatArray, labels: IntArray, K: int
    ) -> tuple[FloatArray, FloatArray]:
        """Each stage's force mean (K, D) and covariance (K, D, D): shrunk, plus the floor."""
        D = force.shape[1]
        floor = np.diag([self.noise_floor_n**2] * 3 + [self.noise_floor_nm**2] * (D - 3))
        means = np.zeros((K, D))
        covariances = np.zeros((K, D, D))
        for k in range(K):
            fk = force[labels == k]
            if fk.shape[0] < 2:
                raise DataError(f"stage {k} has {fk.shape[0]} force samples; need at least 2")
            cov = np.cov(fk, rowvar=False)
            if D == 3:
                cov = (1 - self.shrinkage) * cov + self.shrinkage * np.trace(cov) / 3 * np.eye(3)
            else:  # the force and the torque block each towards its own mean variance
                target = np.zeros((6, 6))
                for b in (0, 3):
                    target[b : b + 3, b : b + 3] = (
                        np.trace(cov[b : b + 3, b : b + 3]) / 3 * np.eye(3)
                    )
                cov = (1 - self.shrinkage) * cov + self.shrinkage * target
            means[k] = fk.mean(axis=0)
            covariances[k] = cov + floor
        return means, covariances

    def _statistics(self, d: FloatArray, labels: IntArray, K: int) -> tuple[FloatArray, FloatArray]:
        """``mu_d`` and the (unfloored) ``sigma_d`` (K,) of distances ``d`` with their stages;
        a stage without a distance gets NaN (``np.fmax`` then keeps the other value)."""
        if self.statistics == "pooled":
            return np.full(K, d.mean()), np.full(K, d.std())
        mu, sd = np.full(K, np.nan), np.full(K, np.nan)
        for k in range(K):
            dk = d[labels == k]
            if dk.size:
                mu[k], sd[k] = dk.mean(), dk.std()
        return mu, sd

    def _held_out_distances(
        self, force: FloatArray, labels: IntArray, groups: NDArray[np.generic], K: int
    ) -> tuple[FloatArray, IntArray] | None:
        """Eq. (9) of each group's samples (a demonstration's) under the stage Gaussians of the
        other groups, with their stages; ``None`` with fewer than two groups. A group is left
        out only where the others show every stage (two samples or more each)."""
        names = np.unique(groups)
        if names.size < 2:
            return None
        ds, ks = [], []
        for g in names:
            held = groups == g
            rest = labels[~held]
            if np.any(np.bincount(rest, minlength=K)[:K] < 2):
                continue
            means, covariances = self._gaussians(force[~held], rest, K)
            k = labels[held]
            d = _stage_distances(force[held], means, np.linalg.inv(covariances))
            ds.append(d[np.arange(k.size), k])
            ks.append(k)
        if not ds:
            return None
        return np.concatenate(ds), np.concatenate(ks)

    def _finish(self) -> None:
        if isinstance(self.sustain, bool) or int(self.sustain) != self.sustain or self.sustain < 0:
            raise ConfigError(
                f"sustain must be a whole number of samples >= 0, got {self.sustain!r}"
            )
        self.sustain = int(self.sustain)
        check_positive(self.threshold_scale, "threshold_scale")
        self.thresholds_ = self._eq10(self.mu_d_, self.sigma_d_) * float(self.threshold_scale)
        self._mu_list = [tuple(float(v) for v in m) for m in self.means_]
        self._prec_list = [tuple(float(v) for v in p.ravel()) for p in self.precisions_]
        self._thr_list = [float(v) for v in self.thresholds_]
        self.wrench = self.means_.shape[1] == 6  # judges the torque too (numpy online path)
        self.min_failure_force_n_ = (
            0.0 if self.force_margin is None else float(self.force_margin) * self.max_force_n_
        )
        self._count = 0
        self._long = 0

    def _eq10(self, mu: FloatArray, sd: FloatArray) -> FloatArray:
        """Eq. (10)'s right-hand side (K,) before any calibration: ``mu + n_sigma sd``."""
        return mu + self.n_sigma * sd

    def _check_fitted(self) -> None:
        if not hasattr(self, "means_"):
            raise NotFittedError(
                "this FailureDetector is not fitted; call fit(force, labels) first"
            )

    # ---------------------------------------------------------------- batch
    def distances(self, force: FloatArray) -> FloatArray:
        """Eq. (9) under every stage: force (n, 3) (N) -> (n, n_stages)."""
        self._check_fitted()
        return _stage_distances(force, self.means_, self.precisions_)

    def distance(self, force: FloatArray, stage: IntArray | int) -> FloatArray:
        """Eq. (9) per sample: force (n, 3) (N), stage index per sample (n,) or one int -> (n,)."""
        all_d = self.distances(force)
        k = np.broadcast_to(np.asarray(stage, dtype=np.int64), (all_d.shape[0],))
        return all_d[np.arange(all_d.shape[0]), k]

    def threshold(self, stage: IntArray | int) -> FloatArray:
        """Eq. (10)'s right-hand side for each stage index given."""
        self._check_fitted()
        return self.thresholds_[np.asarray(stage, dtype=np.int64)]

    def evaluate(self, force: FloatArray, stage: IntArray | int) -> tuple[FloatArray, FloatArray]:
        """Distance and threshold per sample, (n,) each, after the transition rule.

        With ``transition_tolerant`` the stage among ``k-1, k, k+1`` with the smallest
        ``d / threshold`` is the one reported; otherwise the predicted stage's.
        """
        f = np.ascontiguousarray(np.atleast_2d(np.asarray(force, dtype=np.float64)))
        k = np.ascontiguousarray(np.broadcast_to(np.asarray(stage, dtype=np.int64), (f.shape[0],)))
        from tadmp.core import kernels

        if kernels.AVAILABLE and self.fast_batch and not self.wrench:
            self._check_fitted()
            d_out, t_out = np.empty(f.shape[0]), np.empty(f.shape[0])
            kernels.detect_batch(f, k, self.means_, self.precisions_, self.thresholds_,
                                 bool(self.transition_tolerant), d_out, t_out)  # fmt: skip
            return d_out, t_out
        all_d = self.distances(f)  # (n, K)
        n, K = all_d.shape
        rows = np.arange(n)
        if not self.transition_tolerant:
            return all_d[rows, k], self.thresholds_[k]
        # the predicted stage first, then k-1, k+1: argmin keeps the first of equal fits, as the
        # online rule (strictly better only) does
        cands = np.stack([np.clip(k + o, 0, K - 1) for o in (0, -1, 1)])  # (3, n)
        d = all_d[rows[None, :], cands]
        thr = self.thresholds_[cands]
        best = np.argmin(d / thr, axis=0)
        cols = rows
        return d[best, cols], thr[best, cols]

    def is_failure(self, force: FloatArray, stage: IntArray | int) -> NDArray[np.bool_]:
        """Failure flag per sample, with ``persistence`` (n,)."""
        return self.failures(*self.evaluate(force, stage), force=force)

    def failures(
        self, d: FloatArray, thr: FloatArray, *, force: FloatArray | None = None
    ) -> NDArray[np.bool_]:
        """Failure flags (n,) from :meth:`evaluate`'s distances and thresholds, with persistence;
        ``force`` (n, 3) is needed with ``force_margin``."""
        over = d > thr
        strong = over
        if self.min_failure_force_n_ > 0.0:
            if force is None:
                raise ValueError("failures() needs the force when force_margin is set")
            f = np.asarray(force, dtype=np.float64)[:, :3]
            strong = over & (np.sqrt(np.einsum("ij,ij->i", f, f)) > self.min_failure_force_n_)
        out = run_length(strong) >= int(self.persistence)
        if int(self.sustain) > 0:
            out |= run_length(d > thr * self.sustain_scale_) >= int(self.sustain)
        return out

    def run_score(self, d: FloatArray, thr: FloatArray, force: FloatArray) -> float:
        """A run's calibration score under this detector's rule: the scale of its present
        thresholds above which the run would not be flagged (:func:`tadmp.core.calibration.
        run_score`), from :meth:`evaluate`'s distances and thresholds (m,) and the force (m, 3)."""
        return run_score(d, thr, force, persistence=int(self.persistence),
                         min_failure_force_n=self.min_failure_force_n_, sustain=int(self.sustain),
                         sustain_scale=self.sustain_scale_)  # fmt: skip

    # --------------------------------------------------------------- online
    def reset(self) -> None:
        self._count = 0
        self._long = 0

    def update(
        self, force: FloatArray, stage: int, alone: bool = False
    ) -> tuple[float, float, bool]:
        """One online sample: ``(distance, threshold, failure)`` with persistence.

        ``alone``: judge the force under ``stage`` alone, without the transition rule's
        neighbours (the executor's rule for a tool deep in the hole, where no stage but the
        insertion can hold: :meth:`tadmp.executor.contact.ContactWatch.deep`).

        Scalar arithmetic on Python floats: a 3x3 quadratic form is cheaper that way than through
        numpy's per-call overhead. A wrench detector takes the wrench (6,), in numpy.
        """
        if self.wrench:
            return self._update_wrench(np.asarray(force, dtype=np.float64), stage, alone)
        f0, f1, f2 = float(force[0]), float(force[1]), float(force[2])
        d, thr = self._quad(f0, f1, f2, stage), self._thr_list[stage]
        if self.transition_tolerant and not alone:
            for k in (stage - 1, stage + 1):
                if 0 <= k < len(self._thr_list):
                    dk, tk = self._quad(f0, f1, f2, k), self._thr_list[k]
                    if dk / tk < d / thr:
                        d, thr = dk, tk
        over = d > thr
        strong = over and (f0 * f0 + f1 * f1 + f2 * f2) > self.min_failure_force_n_**2
        return d, thr, self._counts(d > thr * self.sustain_scale_, strong)

    def get_online_state(self) -> dict[str, float]:
        """The online state by name: ``count``, the run of samples over the threshold with the
        force margin, and ``count_long``, the run without it (for ``sustain``)."""
        return {"count": float(self._count), "count_long": float(self._long)}

    def set_online_state(self, state: dict[str, float]) -> None:
        """Continue from a state :meth:`get_online_state` gave."""
        self._count = int(state["count"])
        self._long = int(state["count_long"])

    def compiled_constants(self) -> dict[str, Any]:
        """What a compiled :meth:`update` needs, by name: the rule's switches and bounds, and
        per stage K the force Gaussians (``means`` (K, F), ``prec`` (K, F, F)) and thresholds
        (``thr`` (K,))."""
        self._check_fitted()
        return {"tolerant": float(self.transition_tolerant),
                "persistence": float(self.persistence), "sustain": float(self.sustain),
                "sustain_scale": float(self.sustain_scale_),
                "min_force": float(self.min_failure_force_n_),
                "means": np.asarray(self.means_, dtype=np.float64),
                "prec": self.precisions_, "thr": self.thresholds_}  # fmt: skip

    def _counts(self, long: bool, strong: bool) -> bool:
        """Advance both runs of exceedances: with the margin, and for ``sustain`` over
        ``sustain_scale_`` times the threshold."""
        self._count = self._count + 1 if strong else 0
        self._long = self._long + 1 if long else 0
        return self._count >= self.persistence or 0 < self.sustain <= self._long

    def _update_wrench(self, w: FloatArray, stage: int, alone: bool) -> tuple[float, float, bool]:
        """:meth:`update` for a wrench (6,): the same rule, the distances by numpy."""
        d_all = self.distances(w[None, :])[0]
        d, thr = float(d_all[stage]), self._thr_list[stage]
        if self.transition_tolerant and not alone:
            for k in (stage - 1, stage + 1):
                if 0 <= k < len(self._thr_list):
                    dk, tk = float(d_all[k]), self._thr_list[k]
                    if dk / tk < d / thr:
                        d, thr = dk, tk
        over = d > thr
        strong = over and float(w[:3] @ w[:3]) > self.min_failure_force_n_**2
        return d, thr, self._counts(d > thr * self.sustain_scale_, strong)

    def _quad(self, f0: float, f1: float, f2: float, k: int) -> float:
        m0, m1, m2 = self._mu_list[k]
        p = self._prec_list[k]
        a, b, c = f0 - m0, f1 - m1, f2 - m2
        return (
            a * (p[0] * a + p[1] * b + p[2] * c)
            + b * (p[3] * a + p[4] * b + p[5] * c)
            + c * (p[6] * a + p[7] * b + p[8] * c)
        )

    # ---------------------------------------------------------- persistence
    def get_params(self) -> dict[str, object]:
        return {
            "n_sigma": float(self.n_sigma),
            "noise_floor_n": float(self.noise_floor_n),
            "min_sigma_d": float(self.min_sigma_d),
            "statistics": str(self.statistics),
            "persistence": int(self.persistence),
            "shrinkage": float(self.shrinkage),
            "transition_tolerant": bool(self.transition_tolerant),
            "force_margin": None if self.force_margin is None else float(self.force_margin),
            "noise_floor_nm": float(self.noise_floor_nm),
            "sustain": int(self.sustain),
            "threshold_scale": float(self.threshold_scale),
            "held_out": str(self.held_out),
        }

    def fitted_arrays(self) -> dict[str, FloatArray]:
        self._check_fitted()
        return {
            "means": self.means_,
            "covariances": self.covariances_,
            "mu_d": self.mu_d_,
            "sigma_d": self.sigma_d_,
            "max_force": np.array([self.max_force_n_]),
            "sustain_scale": np.array([self.sustain_scale_]),
        }

    @classmethod
    def from_arrays(
        cls, params: dict[str, object], arrays: dict[str, FloatArray]
    ) -> FailureDetector:
        det = cls(**params)  # type: ignore[arg-type]
        means = np.asarray(arrays["means"], dtype=np.float64)
        K, D = means.shape
        if D not in (3, 6):
            raise DataError(f"detector means have {D} columns: a force (3) or a wrench (6)")
        for name, shape in {"covariances": (K, D, D), "mu_d": (K,), "sigma_d": (K,)}.items():
            if np.shape(arrays[name]) != shape:
                raise DataError(
                    f"detector array {name!r} has shape {np.shape(arrays[name])}, expected {shape}"
                )
        det.means_ = means
        det.covariances_ = np.asarray(arrays["covariances"], dtype=np.float64)
        try:
            det.precisions_ = np.linalg.inv(det.covariances_)
        except np.linalg.LinAlgError:
            raise DataError("detector covariances are singular") from None
        det.mu_d_ = np.asarray(arrays["mu_d"], dtype=np.float64)
        det.sigma_d_ = np.asarray(arrays["sigma_d"], dtype=np.float64)
        if "max_force" not in arrays and det.force_margin is not None:
            raise DataError(
                f"the detector has a force margin ({det.force_margin}) but no 'max_force' array "
                "(the demonstration's peak |F|): no failure could ever be flagged; train the "
                "model again with 'tadmp train'"
            )
        max_force = np.asarray(arrays.get("max_force", [np.inf]), dtype=np.float64).ravel()
        if max_force.shape != (1,):
            raise DataError(
                f"detector array 'max_force' has shape {max_force.shape}, expected (1,)"
            )
        det.max_force_n_ = float(max_force[0])
        scale = np.asarray(arrays.get("sustain_scale", [1.0]), dtype=np.float64).ravel()
        if scale.shape != (1,) or not (np.isfinite(scale[0]) and scale[0] >= 1.0):
            raise DataError(
                f"detector array 'sustain_scale' must be one finite number >= 1, got {scale}"
            )
        det.sustain_scale_ = float(scale[0])
        det._finish()
        return det

    def with_params(self, **changes: object) -> FailureDetector:
        """A copy with other threshold parameters (``n_sigma``, ``persistence``), same statistics."""
        params = self.get_params()
        params.update(changes)
        return FailureDetector.from_arrays(params, self.fitted_arrays())


def _stage_distances(
    force: FloatArray, means: FloatArray, precisions: NDArray[np.floating]
) -> FloatArray:
    """Eq. (9) of each force (n, D) under each stage's mean (K, D) and precision (K, D, D):
    (n, K)."""
    f = np.atleast_2d(np.asarray(force, dtype=np.float64))
    out = np.empty((f.shape[0], means.shape[0]))
    for k in range(means.shape[0]):
        diff = f - means[k]
        out[:, k] = np.sum((diff @ precisions[k]) * diff, axis=1)
    return out


def run_length(flags: NDArray[np.bool_]) -> NDArray[np.int64]:
    """Consecutive ``True`` samples ending at each sample (n,)."""
    idx = np.arange(flags.shape[0])
    last_false = np.maximum.accumulate(np.where(~flags, idx, -1))
    return idx - last_false
