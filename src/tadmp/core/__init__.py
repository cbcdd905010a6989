"""Pure algorithms on numpy arrays: DMP, features, stages, anomaly, spiral, segments."""

from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP, Rollout
from tadmp.core.features import FEATURE_NAMES, stage_features
from tadmp.core.spiral import SpiralSearch, SpiralStep
from tadmp.core.stages import StageClassifier

__all__ = [
    "DMP",
    "FEATURE_NAMES",
    "FailureDetector",
    "Rollout",
    "SpiralSearch",
    "SpiralStep",
    "StageClassifier",
    "stage_features",
]
