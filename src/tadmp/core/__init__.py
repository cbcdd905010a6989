"""Pure algorithms on numpy arrays: DMP, features, stages, anomaly, recovery, segments, modes."""

from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP, Rollout
from tadmp.core.features import FEATURE_NAMES, stage_features
from tadmp.core.recovery import RecoveryStep, RecoveryStrategy, ResumePolicy, SpiralSearch
from tadmp.core.stages import StageClassifier

__all__ = [
    "DMP",
    "FEATURE_NAMES",
    "FailureDetector",
    "RecoveryStep",
    "RecoveryStrategy",
    "ResumePolicy",
    "Rollout",
    "SpiralSearch",
    "StageClassifier",
    "stage_features",
]
