"""TaskModel: the record of what was learnt (:mod:`~tadmp.model.record`), the learning pipeline
(:mod:`~tadmp.model.learn`) and the model file (:mod:`~tadmp.model.file`)."""

from tadmp.model.features import DETECTOR_FEATURES, detector_input, recording_features
from tadmp.model.file import FORMAT_NAME, SCHEMA_VERSION
from tadmp.model.learn import PRESS_FORCE_N, PRESS_TIME_S
from tadmp.model.record import START_FORCE_FLOOR_N, TaskModel

__all__ = [
    "DETECTOR_FEATURES",
    "FORMAT_NAME",
    "PRESS_FORCE_N",
    "PRESS_TIME_S",
    "SCHEMA_VERSION",
    "START_FORCE_FLOOR_N",
    "TaskModel",
    "detector_input",
    "recording_features",
]
