"""Failure detectors side by side: a score per sample, ROC and AUC over each one's threshold, and
detection delays.

Every detector turns a run into one or more series of scores per sample, each with its
persistence, and flags a failure once one series stays above its threshold ``theta`` on its
persistence's consecutive samples. A run is flagged at ``theta`` iff its *run score*, the largest
trailing persistence-sample minimum of any series, exceeds ``theta``: one pass per run gives the
detector's whole ROC over ``theta`` (:func:`sklearn.metrics.roc_curve` on the run scores of
nominal runs and failures).

The detectors:

- :class:`StageDistance`: eqs. (9-10) on the force under the predicted stage, as a score
  ``(d - mu_d) / sigma_d`` against ``theta = n_sigma``: tadmp's detector (transition tolerant,
  persistence, force margin, and the sustained distance under the margin) and the paper's rule
  (predicted stage only, one sample), each exactly as :class:`~tadmp.core.anomaly.FailureDetector`
  flags it at its own ``n_sigma``.
- :class:`ForceThreshold`: ``|F|`` over the demonstration's largest ``|F|`` (the plain force cap of
  ConnTact-like systems), with tadmp's persistence; its default ``theta`` is tadmp's force margin.
- :class:`HmmLikelihood`: a left-to-right Gaussian HMM (hmmlearn) on the stage classifier's
  features, a state per stage phase, initialised from the labels and refined by EM on the
  demonstrations; its score is the negative log-likelihood of each sample given the run so far
  (forward filter), averaged over a window and standardised on the demonstrations (Park et al.'s
  HMM detector family); default ``theta`` 6.
- :class:`WithContactWatch`: a stage-distance detector and the executor's contact watch
  (:class:`tadmp.executor.contact.ContactWatch`) together, as the executor runs them: the
  watch's score (1 where it aborts) scaled to the detector's ``theta``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from tadmp.config import LEARN
from tadmp.core.anomaly import FailureDetector, run_length
from tadmp.core.modes import Mode
from tadmp.core.stages import phase_classes
from tadmp.errors import DataError
from tadmp.eval.stats import wilson
from tadmp.executor.contact import ContactWatch
from tadmp.executor.payload import PayloadWatch
from tadmp.executor.progress import ProgressWatch
from tadmp.executor.slip import SlipWatch

__all__ = [
    "Detector",
    "ForceThreshold",
    "HmmLikelihood",
    "Run",
    "StageDistance",
    "WithContactWatch",
    "compare",
    "first_flag",
    "roc",
    "run_score",
    "variant_metrics",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Run:
    """One execution to judge: time ``t`` (n,) (s, from its start), ``force`` (n, 3) (N), the
    online ``stage`` (n,) (predicted), the classifier's ``features`` (n, d), for a failure the
    time its abnormal contact starts (``onset_s``, s), and the tool's ``position`` (n, 3) (m)
    and the executor's ``command`` (n, 3) (the setpoint it sent, m) and ``mode`` (n,) (the
    executor's mode codes, :class:`tadmp.core.modes.Mode`) where a detector needs them;
    ``deep`` (n,) marks the samples with the tool deep in the hole, where the stage distance
    judges the last stage alone (:meth:`tadmp.executor.contact.ContactWatch.deep_mask`; None:
    nowhere)."""

    t: FloatArray
    force: FloatArray
    stage: NDArray[np.int64]
    features: FloatArray
    onset_s: float | None = None
    position: FloatArray | None = None
    command: FloatArray | None = None
    mode: FloatArray | None = None
    deep: NDArray[np.bool_] | None = None


class Detector(Protocol):
    """What :func:`compare` needs of a detector: a default threshold and the score series of a
    run, each ``(scores (n,), persistence)``."""

    name: str
    threshold: float

    def series(self, run: Run) -> list[tuple[FloatArray, int]]: ...


def _score(series: list[tuple[FloatArray, int]]) -> float:
    return max(run_score(s, m) for s, m in series)


def _first(series: list[tuple[FloatArray, int]], threshold: float) -> int:
    hits = [i for s, m in series if (i := first_flag(s, threshold, m)) >= 0]
    return min(hits) if hits else -1


def _flags(series: list[tuple[FloatArray, int]], threshold: float) -> NDArray[np.bool_]:
    out = np.zeros(series[0][0].shape[0], dtype=bool)
    for s, m in series:
        out |= _persisted(np.asarray(s) > threshold, m)
    return out


def run_score(scores: FloatArray, persistence: int) -> float:
    """The largest ``theta`` at which ``scores`` (n,) stay above ``theta`` on ``persistence``
    consecutive samples: ``max_t min(scores[t - persistence + 1 .. t])`` (``-inf`` if shorter)."""
    s = np.asarray(scores, dtype=np.float64)
    m = int(persistence)
    if s.shape[0] < m:
        return -np.inf
    if m == 1:
        return float(s.max())
    return float(np.lib.stride_tricks.sliding_window_view(s, m).min(axis=1).max())


def _persisted(over: NDArray[np.bool_], persistence: int) -> NDArray[np.bool_]:
    return run_length(over) >= int(persistence)


def first_flag(scores: FloatArray, threshold: float, persistence: int) -> int:
    """Index of the first sample at which the run is flagged at ``threshold``, or -1."""
    hit = np.flatnonzero(_persisted(np.asarray(scores) > threshold, persistence))
    return int(hit[0]) if hit.size else -1


def _episodes(flag: NDArray[np.bool_]) -> int:
    """Separate alarms in a run: rising edges of the persisted flag (n,)."""
    return int(np.count_nonzero(flag[1:] & ~flag[:-1]) + bool(flag[:1].any()))


class StageDistance:
    """Eqs. (9-10) of ``detector`` as a score per sample: ``min`` over the stages it accepts
    (the predicted one, and its neighbours when transition tolerant) of ``(d - mu_d) / sigma_d``;
    ``-inf`` where ``|F|`` is under the force margin, on ``persistence`` samples; and with a
    ``sustain``, the same score without the margin on ``sustain`` samples. Over ``theta =
    n_sigma`` is exactly ``detector.is_failure``."""

    def __init__(self, name: str, detector: FailureDetector) -> None:
        self.name = name
        self.detector = detector
        self.threshold = float(detector.n_sigma)

    def series(self, run: Run) -> list[tuple[FloatArray, int]]:
        det = self.detector
        s = self.distance_scores(run)
        out = []
        if det.min_failure_force_n_ > 0.0:
            fmag = np.linalg.norm(np.asarray(run.force)[:, :3], axis=1)
            out.append((np.where(fmag > det.min_failure_force_n_, s, -np.inf), det.persistence))
        else:
            out.append((s, det.persistence))
        if det.sustain:
            out.append((s, det.sustain))
        return out

    def distance_scores(self, run: Run) -> FloatArray:
        """``(d - mu_d) / sigma_d`` under the best accepted stage (n,), no margin; where
        ``run.deep``, under the last stage alone."""
        det = self.detector
        z = (det.distances(run.force) - det.mu_d_) / det.sigma_d_  # (n, K)
        n, K = z.shape
        k = np.asarray(run.stage, dtype=np.int64)
        rows = np.arange(n)
        if det.transition_tolerant:
            s = np.min(np.stack([z[rows, np.clip(k + o, 0, K - 1)] for o in (0, -1, 1)]), axis=0)
        else:
            s = z[rows, k]
        if run.deep is not None:
            s = np.where(run.deep, z[:, K - 1], s)
        return s


class ForceThreshold:
    """``|F| / max_force_n`` per sample: a failure pushes harder than ``theta`` times the
    demonstration's largest force (default tadmp's force margin) on ``persistence`` samples."""

    def __init__(
        self,
        max_force_n: float,
        *,
        threshold: float = float(LEARN.force_margin or 1.25),
        persistence: int = LEARN.persistence,
        name: str = "force threshold",
    ) -> None:
        if not max_force_n > 0.0:
            raise DataError(f"the demonstration's largest force must be > 0 N, got {max_force_n}")
        self.name = name
        self.max_force_n = float(max_force_n)
        self.threshold = float(threshold)
        self.persistence = int(persistence)

    def scores(self, force: FloatArray) -> FloatArray:
        """``|F| / max_force_n`` (n,) of a force (n, 3) (N)."""
        return np.linalg.norm(np.asarray(force)[:, :3], axis=1) / self.max_force_n

    def series(self, run: Run) -> list[tuple[FloatArray, int]]:
        return [(self.scores(run.force), self.persistence)]


class WithContactWatch:
    """``base``'s series, the contact watch's (:meth:`ContactWatch.scores` times ``base``'s
    threshold, one sample) and the progress, payload and slip watches' when given
    (:meth:`ProgressWatch.scores`, on the run's sensed stage; :meth:`PayloadWatch.scores`,
    before the first contact and on the tick a run ended ``done``, from its ``mode``; and
    :meth:`SlipWatch.scores`, the same way): flagged when any is, as the executor flags. The
    base's distance judges the last stage alone where the watch finds the tool deep in the hole
    (:meth:`ContactWatch.deep_mask`), as the executor does. The runs have no stall or recovery,
    so that their time is the DMP's clock; each needs its ``position``."""

    def __init__(
        self,
        name: str,
        base: StageDistance,
        watch: ContactWatch,
        progress: ProgressWatch | None = None,
        payload: PayloadWatch | None = None,
        slip: SlipWatch | None = None,
    ) -> None:
        self.name = name
        self.base = base
        self.watch = watch
        self.progress = progress
        self.payload = payload
        self.slip = slip
        self.threshold = base.threshold

    def series(self, run: Run) -> list[tuple[FloatArray, int]]:
        if run.position is None:
            raise DataError(f"{self.name} needs the tool's position in every run")
        fmag = np.linalg.norm(np.asarray(run.force)[:, :3], axis=1)
        z = np.asarray(run.position)[:, 2]
        watch = self.watch.scores(run.t, z, fmag)
        deep = replace(run, deep=self.watch.deep_mask(z, fmag))  # as the executor judges
        out = [*self.base.series(deep), (self.threshold * watch, 1)]
        if self.progress is not None:
            if run.command is None:
                raise DataError(f"{self.name} needs the command in every run (the logs of an "
                                "older evaluation have none: evaluate into a new folder)")  # fmt: skip
            gap = ProgressWatch.gaps(np.asarray(run.position), np.asarray(run.command))
            out.append((self.threshold * self.progress.scores(run.t, run.stage, gap), 1))
        if self.payload is not None:
            until = self.watch.first_contact(fmag)
            done = None if run.mode is None else np.flatnonzero(run.mode == Mode.DONE)
            done_at = int(done[0]) if done is not None and done.size else None
            out.append((self.threshold * self.payload.scores(run.t, run.force, until, done_at), 1))
        if self.slip is not None:
            out.append((self.threshold * self.slip.scores(np.asarray(run.position)[:, 2],
                                                           run.force), 1))  # fmt: skip
        return out


class HmmLikelihood:
    """Left-to-right Gaussian HMM on the stage features (see the module docstring).

    Parameters
    ----------
    phases : int
        States per stage.
    decimate : int
        Every ``decimate``-th sample enters the HMM (1 kHz -> 100 Hz by default); its score holds
        for the samples up to the next.
    window : int
        Decimated samples the negative log-likelihood is averaged over (0.1 s at 100 Hz).
    n_iter : int
        EM iterations after the labelled initialisation (0: the labelled HMM as it is).
    reg : float
        Added to the diagonal of each state's covariance (standardised units).
    threshold : float
        Default ``theta``: standard deviations of the demonstrations' own score above its mean.
    """

    def __init__(
        self,
        *,
        phases: int = 3,
        decimate: int = 10,
        window: int = 10,
        n_iter: int = 5,
        reg: float = 0.01,
        threshold: float = 6.0,
        name: str = "HMM log-likelihood",
    ) -> None:
        self.name = name
        self.phases = int(phases)
        self.decimate = int(decimate)
        self.window = int(window)
        self.n_iter = int(n_iter)
        self.reg = float(reg)
        self.threshold = float(threshold)

    def fit(
        self, features: Sequence[FloatArray], labels: Sequence[NDArray[np.int64]]
    ) -> HmmLikelihood:
        """Fit on the demonstrations' features (each (n_i, d)) and stage labels (each (n_i,))."""
        from tadmp.eval.baselines import labelled_hmm

        if len(features) != len(labels) or not features:
            raise DataError("give as many label arrays as feature arrays, at least one")
        step = self.decimate
        Xs = [np.asarray(x, dtype=np.float64)[::step] for x in features]
        ys = [np.asarray(y, dtype=np.int64)[::step] for y in labels]
        X = np.vstack(Xs)
        self.mean_ = X.mean(axis=0)
        std = X.std(axis=0)
        self.scale_ = np.where(std > 1e-12, std, 1.0)
        Z = (X - self.mean_) / self.scale_
        lengths = [x.shape[0] for x in Xs]
        c = phase_classes(np.concatenate(ys), self.phases, lengths)
        S = (int(np.concatenate(ys).max()) + 1) * self.phases
        counts = np.bincount(c, minlength=S)
        if np.any(counts < 2):
            raise DataError(f"an HMM state has fewer than 2 samples ({counts.tolist()}); use "
                            f"fewer phases or less decimation")  # fmt: skip
        self.hmm_ = labelled_hmm(Z, c, S, counts / len(Xs), self.reg, n_iter=self.n_iter,
                                 lengths=lengths)  # fmt: skip
        train = np.concatenate([self._windowed(self._standardised(x)) for x in Xs])
        self.score_mean_ = float(train.mean())
        self.score_std_ = float(max(train.std(), 1e-9))
        return self

    def _standardised(self, x: FloatArray) -> FloatArray:
        return (np.asarray(x, dtype=np.float64) - self.mean_) / self.scale_

    def conditional_log_likelihood(self, Z: FloatArray) -> FloatArray:
        """``log p(z_t | z_1..z_{t-1})`` (m,) of standardised, decimated features ``Z`` (m, d):
        the forward filter's normalisers; their sum is hmmlearn's ``score(Z)``."""
        hmm = self.hmm_
        log_b = np.stack([_mvn_logpdf(Z, hmm.means_[s], hmm.covars_[s])
                          for s in range(hmm.n_components)], axis=1)  # fmt: skip
        # the filter on a normalised belief (no underflow), each step's prediction in logs
        A = hmm.transmat_
        out = np.empty(Z.shape[0])
        alpha = np.asarray(hmm.startprob_, dtype=np.float64)  # the prior, then the belief
        A_first = np.eye(alpha.shape[0])  # the prior is the prediction of the first sample
        with np.errstate(divide="ignore"):
            for i in range(Z.shape[0]):
                pred = np.log(alpha @ (A if i else A_first)) + log_b[i]
                top = pred.max()
                p = np.exp(pred - top)
                total = p.sum()
                out[i] = top + math.log(total)
                alpha = p / total
        return out

    def _windowed(self, Z: FloatArray) -> FloatArray:
        nll = -self.conditional_log_likelihood(Z)
        w = max(1, self.window)
        c = np.cumsum(np.r_[0.0, nll])
        i = np.arange(1, nll.shape[0] + 1)
        lo = np.maximum(i - w, 0)
        return (c[i] - c[lo]) / (i - lo)

    def series(self, run: Run) -> list[tuple[FloatArray, int]]:
        step = self.decimate
        Z = self._standardised(np.asarray(run.features)[::step])
        z = (self._windowed(Z) - self.score_mean_) / self.score_std_
        return [(np.repeat(z, step)[: np.asarray(run.features).shape[0]], 1)]


def _mvn_logpdf(Z: FloatArray, mean: FloatArray, cov: FloatArray) -> FloatArray:
    L = np.linalg.cholesky(cov)
    y = np.linalg.solve(L, (Z - mean).T)
    return (
        -0.5 * np.sum(y * y, axis=0)
        - np.sum(np.log(np.diag(L)))
        - 0.5 * Z.shape[1] * np.log(2 * np.pi)
    )


# ------------------------------------------------------------------ comparison
def roc(neg: Sequence[float], pos: Sequence[float]) -> dict[str, Any]:
    """ROC of run scores: nominal runs ``neg`` against failures ``pos`` (scikit-learn's
    ``roc_curve`` and ``auc``); ``auc`` None without one of them."""
    from sklearn.metrics import auc, roc_curve

    if not neg or not pos:
        return {"auc": None, "fpr": [], "tpr": [], "n_nominal": len(neg), "n_failures": len(pos)}
    y = np.r_[np.zeros(len(neg)), np.ones(len(pos))]
    s = np.nan_to_num(np.r_[neg, pos], neginf=-1e300, posinf=1e300)
    fpr, tpr, _ = roc_curve(y, s)
    return {"auc": float(auc(fpr, tpr)), "fpr": fpr.round(4).tolist(), "tpr": tpr.round(4).tolist(),
            "n_nominal": len(neg), "n_failures": len(pos)}  # fmt: skip


EARLY_S = 1.0
"""A failure is judged from this long before its onset on (s): a flag earlier than that is not its
detection but a false alarm within the run (``early``)."""


Series = list[tuple[FloatArray, int]]


def _split(run: Run, series: Series) -> tuple[Series, Series, int]:
    """The series before a failure's judging window, those in it, and the window's first index."""
    i0 = 0 if run.onset_s is None else int(np.searchsorted(run.t, run.onset_s - EARLY_S))
    return [(s[:i0], m) for s, m in series], [(s[i0:], m) for s, m in series], i0


def _delays(runs: list[tuple[Run, Series]], threshold: float) -> list[tuple[float, float]]:
    """Each flagged run's delay after its onset (s) and ``|F|`` at its flag (N)."""
    out = []
    for run, series in runs:
        _before, within, i0 = _split(run, series)
        i = _first(within, threshold)
        if i >= 0:
            f = float(np.linalg.norm(np.asarray(run.force)[i0 + i, :3]))
            out.append((float(run.t[i0 + i] - (run.onset_s or 0.0)), f))
    return out


def _delay_summary(d: list[tuple[float, float]], n: int) -> dict[str, Any]:
    a = np.array([v for v, _f in d])
    f = np.array([f for _v, f in d])
    return {
        "detected": len(d), "of": n,
        "median_s": float(np.median(a)) if a.size else None,
        "p90_s": float(np.percentile(a, 90)) if a.size else None,
        "max_s": float(a.max()) if a.size else None,
        "values_s": [round(float(v), 4) for v in a],
        "force_at_flag_n_median": float(np.median(f)) if f.size else None,
        "force_at_flag_n_max": float(f.max()) if f.size else None,
    }  # fmt: skip


def compare(
    detectors: Sequence[Detector], nominal: Sequence[Run], failures: dict[str, Sequence[Run]]
) -> dict[str, Any]:
    """Each detector on the nominal runs and the failures of each cause.

    Returns three tables keyed by detector name:

    - ``roc``: ``auc``, ``fpr``, ``tpr`` over all failures, and ``by_cause``;
    - ``delay`` (s after each failure's onset): at the detector's default threshold (``default``,
      and ``by_cause``), and at the lowest threshold with no false alarm on the nominal runs
      (``zero_false_alarms``: the operating point every detector can be compared at);
    - ``false_alarms``: at the default threshold, the nominal runs flagged, the alarms per
      nominal run, and the failure runs flagged before their judging window.

    - ``scores``: the run scores behind the ROC (``nominal``, ``by_cause``), to pool runs
      judged by different models of the same detector.

    A failure run is judged from :data:`EARLY_S` before its onset on (its ROC score and its
    delay); what comes before is a nominal execution.
    """
    out: dict[str, Any] = {"roc": {}, "delay": {}, "false_alarms": {}, "scores": {}}
    for det in detectors:
        neg = [(r, det.series(r)) for r in nominal]
        pos = {cause: [(r, det.series(r)) for r in runs] for cause, runs in failures.items()}
        neg_s = [_score(se) for _r, se in neg]
        pos_s = {c: [_score(_split(r, se)[1]) for r, se in rs] for c, rs in pos.items()}
        every = [x for rs in pos.values() for x in rs]
        out["scores"][det.name] = {"nominal": neg_s, "by_cause": pos_s}
        out["roc"][det.name] = {
            **roc(neg_s, [v for c in pos_s.values() for v in c]),
            "by_cause": {c: roc(neg_s, v) for c, v in pos_s.items()},
        }
        zero_fa = max(neg_s) if neg_s else -np.inf
        thr = det.threshold
        out["delay"][det.name] = {
            "threshold": thr,
            "default": _delay_summary(_delays(every, thr), len(every)),
            "by_cause": {c: _delay_summary(_delays(rs, thr), len(rs)) for c, rs in pos.items()},
            "zero_false_alarms": {"threshold": float(zero_fa),
                                  **_delay_summary(_delays(every, zero_fa), len(every))},
        }  # fmt: skip
        flagged = [v > thr for v in neg_s]
        out["false_alarms"][det.name] = {
            "threshold": thr,
            "runs_flagged": int(sum(flagged)),
            "n_nominal": len(flagged),
            "rate": float(np.mean(flagged)) if flagged else None,
            "alarms_per_nominal_run": float(np.mean([_episodes(_flags(se, thr))
                                                     for _r, se in neg])) if neg else None,
            "failure_runs_flagged_early": sum(_first(_split(r, se)[0], thr) >= 0
                                              for r, se in every),
            "n_failures": len(every),
        }  # fmt: skip
    return out


def _offline_flags(det: FailureDetector, a: dict[str, np.ndarray]) -> np.ndarray:
    return det.is_failure(a["force"], a["stage"].astype(int))


def variant_metrics(
    det: FailureDetector, nominal: list[dict[str, np.ndarray]], jams: list[dict[str, np.ndarray]],
    went_in: list[dict[str, np.ndarray]],
    jam_onset: float,
) -> dict[str, Any]:  # fmt: skip
    """False alarms on ``nominal`` runs, jams flagged and their latency after ``jam_onset`` (s),
    misaligned runs that went in anyway and were flagged (``detection.variants``' record)."""
    fa = [bool(_offline_flags(det, a).any()) for a in nominal]
    lat, hit = [], []
    for a in jams:
        f = _offline_flags(det, a)
        hit.append(bool(f.any()))
        if f.any():
            lat.append(float(a["t"][np.argmax(f)] - a["t"][0]) - jam_onset)
    flagged_in = [bool(_offline_flags(det, a).any()) for a in went_in]
    return {
        "false_alarm_rate": float(np.mean(fa)) if fa else math.nan,
        "false_alarm_ci95": list(wilson(sum(fa), len(fa))),
        "detection_rate": float(np.mean(hit)) if hit else math.nan,
        "detection_ci95": list(wilson(sum(hit), len(hit))),
        "latency_s_median": float(np.median(lat)) if lat else math.nan,
        "latency_s_max": float(np.max(lat)) if lat else math.nan,
        "went_in_flagged": int(sum(flagged_in)),
        "n_nominal": len(fa),
        "n_jams": len(hit),
        "n_went_in": len(flagged_in),
    }
