"""tadmp: task-aware Dynamic Movement Primitives for contact-rich insertion.

Learn a peg-in-hole insertion from one demonstration: a DMP per axis reproduces and adapts the
motion, a QDA classifier tells the stage, a Mahalanobis distance on force flags failures, and a
force-guided spiral search recovers.
"""

from __future__ import annotations

from tadmp._version import __version__
from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP
from tadmp.core.orientation import CartesianDMP
from tadmp.core.recovery import RotationalSearch, SpiralSearch
from tadmp.core.stages import StageClassifier
from tadmp.data.demonstration import Demonstration
from tadmp.data.io import load_demonstration, save_demonstration
from tadmp.data.log import ExecutionLog
from tadmp.errors import (
    ConfigError,
    DataError,
    ModelFileError,
    NotFittedError,
    RecoveryFailed,
    TadmpError,
)
from tadmp.executor import Executor
from tadmp.model import TaskModel
from tadmp.types import Command, ExecutorStatus, Observation, RunSummary

__all__ = [
    "DMP",
    "CartesianDMP",
    "Command",
    "ConfigError",
    "DataError",
    "Demonstration",
    "ExecutionLog",
    "Executor",
    "ExecutorStatus",
    "FailureDetector",
    "ModelFileError",
    "NotFittedError",
    "Observation",
    "RecoveryFailed",
    "RotationalSearch",
    "RunSummary",
    "SpiralSearch",
    "StageClassifier",
    "TadmpError",
    "TaskModel",
    "__version__",
    "load_demonstration",
    "save_demonstration",
]
