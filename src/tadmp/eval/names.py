"""The identifiers that key the evaluation's results, and the names the reports show for them.

``metrics.json`` keys every classifier, detector variant and baseline detector by an identifier
of this module (``classification.accuracy.qda_paper``, ``detection.roc.force``); its ``labels``
maps each identifier to the text a table or a figure shows, so that a display name can change
without changing a key that a script reads.
"""

from __future__ import annotations

from tadmp.config import LEARN

__all__ = [
    "CLASSIFIERS",
    "DETECTORS",
    "LABELS",
    "VARIANTS",
    "WATCH_DETECTOR",
    "WITH_WATCH",
    "label",
]

CLASSIFIERS = {
    "qda_paper": "QDA (paper, per sample)",
    "qda_phases": f"QDA, {LEARN.phases} phases per stage (tadmp)",
    "qda_filter": "QDA + left-to-right filter (tadmp)",
    "lda": "LDA",
    "naive_bayes": "Gaussian naive Bayes",
    "hmm_viterbi": "left-to-right HMM (hmmlearn, Viterbi, offline)",
}
"""The stage classifiers of ``classification.accuracy``; ``qda_phases`` is the model's."""

TADMP_DETECTOR = "tadmp"
"""The identifier of tadmp's default detector (``detection.variants``, ``detection.roc``)."""

VARIANTS = {
    "paper": "paper (per stage, 1 sample, predicted stage only)",
    "tolerant_1": "transition tolerant, 1 sample",
    "tolerant_10": "transition tolerant, 10 samples",
    "pooled_10": "pooled statistics, 10 samples",
    "tolerant_50": "transition tolerant, 50 samples",
    TADMP_DETECTOR: f"tadmp default ({LEARN.persistence} samples, force margin {LEARN.force_margin})",
    "tadmp_calibrated": "tadmp default, calibrated on successful runs",
    "tolerant_10_calibrated": "no force margin, 10 samples, calibrated on successful runs",
}
"""The failure-detector settings of ``detection.variants``; ``tadmp`` is the default; the
``_calibrated`` ones scale a variant's thresholds on simulated successes
(:mod:`tadmp.eval.calibration`)."""

DETECTORS = {
    "tadmp": VARIANTS["tadmp"],
    "distance": "tadmp without the force margin (the distance, 10 samples)",
    "paper": VARIANTS["paper"],
    "force": "force threshold (|F| over the demonstration's largest)",
    "hmm": "HMM log-likelihood (hmmlearn, a state per stage phase)",
}
"""The detectors of the ROC comparison (``detection.roc``, ``.delay``, ``.false_alarms``,
``.scores``)."""

WATCH_DETECTOR = "tadmp_watch"
"""The identifier of tadmp's detector with the contact watch."""

WITH_WATCH = {WATCH_DETECTOR: "tadmp default with the contact watch (its missing-contact rule on)"}
"""The detector of the ``failures`` section beside those of :data:`DETECTORS`."""

LABELS = {**CLASSIFIERS, **VARIANTS, **DETECTORS, **WITH_WATCH}
"""Every identifier's display name (``metrics.json``: ``labels``)."""


def label(key: str) -> str:
    """The display name of ``key`` (the key itself when it has none)."""
    return LABELS.get(key, key)
