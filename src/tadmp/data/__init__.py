"""Recordings: Demonstration, ExecutionLog, CSV/NPZ readers and writers, labels."""

from tadmp.data.demonstration import Demonstration
from tadmp.data.io import load_demonstration, save_demonstration
from tadmp.data.labels import labels_from_intervals, read_labels, write_labels
from tadmp.data.log import MODES, ExecutionLog

__all__ = [
    "MODES",
    "Demonstration",
    "ExecutionLog",
    "labels_from_intervals",
    "load_demonstration",
    "read_labels",
    "save_demonstration",
    "write_labels",
]
