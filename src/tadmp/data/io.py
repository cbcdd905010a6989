"""Load and save recordings by file type: ``.csv``, ``.npz``, or a ROS 2 bag (``.mcap``, ``.db3``
or a bag folder; the ``ros2`` extra)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from tadmp.data.bag import BAG_SUFFIXES, BagTopics, is_bag, read_bag, write_bag
from tadmp.data.csv import read_csv, write_csv
from tadmp.data.demonstration import Demonstration
from tadmp.data.labels import labels_from_intervals, read_label_goal, read_labels
from tadmp.data.log import ExecutionLog, is_log_csv
from tadmp.data.npz import read_npz, write_npz
from tadmp.data.wrench import SensorModel, compensate
from tadmp.errors import DataError

__all__ = ["load_demonstration", "load_run", "save_demonstration"]

FORMATS = (".csv", ".npz", *BAG_SUFFIXES, "bag folder")


def load_demonstration(
    path: str | os.PathLike[str],
    *,
    labels: str | os.PathLike[str] | None = None,
    goal: NDArray[np.float64] | None = None,
    topics: BagTopics | None = None,
    sensor: SensorModel | None = None,
    tare_s: float | None = None,
) -> Demonstration:
    """Read a recording, optionally with a labels YAML and an explicit goal (m); without one, a
    ``goal:`` of the labels YAML is the recording's goal (else its last position).

    A labels YAML overrides any stage column (or stage topic) in the file. ``topics`` names the
    topics of a bag (:class:`tadmp.data.bag.BagTopics`). ``sensor`` and ``tare_s`` turn a raw
    sensor's force into the environment's in the world frame (:func:`tadmp.data.wrench.compensate`;
    a sensor frame on the tool needs a bag, whose poses carry the orientation).
    """
    p = Path(path)
    if not p.exists():
        raise DataError("no such file", path=str(p))
    suffix = p.suffix.lower()
    if suffix == ".csv":
        demo = read_csv(p, goal=goal)
    elif suffix == ".npz":
        demo = read_npz(p)
        if goal is not None:
            demo = demo.replace(goal=goal)
    elif is_bag(p):
        demo = read_bag(p, topics=topics, goal=goal, sensor=sensor, tare_s=tare_s)
        sensor = tare_s = None  # done
    else:
        raise DataError(
            f"unknown recording type {suffix or '(no extension)'!r}; supported: {list(FORMATS)}",
            path=str(p),
        )
    if sensor is not None or tare_s is not None:  # a CSV's or NPZ's force
        force, torque = compensate(sensor or SensorModel(), demo.t, demo.force,
                                   torque=demo.torque, orientation=demo.orientation,
                                   position=demo.position, tare_s=tare_s, source=str(p))  # fmt: skip
        demo = demo.replace(force=force, torque=torque)
    if labels is not None:
        intervals = read_labels(labels)
        idx, names = labels_from_intervals(demo.t - demo.t[0], intervals, source=str(labels))
        demo = demo.replace(labels=idx, stage_names=names)
        label_goal = read_label_goal(labels)
        if label_goal is not None and goal is None:
            demo = demo.replace(goal=label_goal)
    return demo


def load_run(
    path: str | os.PathLike[str],
    *,
    goal: NDArray[np.float64] | None = None,
    topics: BagTopics | None = None,
    sensor: SensorModel | None = None,
    tare_s: float | None = None,
) -> Demonstration | ExecutionLog:
    """A run to calibrate on: an execution log (a CSV with the log's ``distance``, ``threshold``
    and ``mode`` columns, :meth:`ExecutionLog.to_csv <tadmp.data.log.ExecutionLog.to_csv>`), or
    else a recording (:func:`load_demonstration`). A log is read as logged: a goal or a raw
    sensor does not apply to it."""
    p = Path(path)
    if p.suffix.lower() == ".csv" and p.exists() and is_log_csv(p):
        if goal is not None or sensor is not None or tare_s is not None:
            raise DataError("an execution log is calibrated on as logged: --goal and the raw "
                            "sensor options do not apply to it", path=str(p))  # fmt: skip
        return ExecutionLog.from_csv(p)
    return load_demonstration(p, goal=goal, topics=topics, sensor=sensor, tare_s=tare_s)


def save_demonstration(demo: Demonstration, path: str | os.PathLike[str]) -> None:
    """Write a recording; the type follows the extension (``.csv``, ``.npz``, ``.mcap``,
    ``.db3``; no extension: a bag folder)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        write_csv(demo, path)
    elif suffix == ".npz":
        write_npz(demo, path)
    elif suffix in BAG_SUFFIXES or suffix == "":
        write_bag(demo, path)
    else:
        raise DataError(
            f"unknown recording type {suffix!r}; supported: {list(FORMATS)}", path=str(path)
        )
