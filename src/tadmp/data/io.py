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
from tadmp.data.labels import labels_from_intervals, read_labels
from tadmp.data.npz import read_npz, write_npz
from tadmp.data.wrench import SensorModel, compensate
from tadmp.errors import DataError

__all__ = ["load_demonstration", "save_demonstration"]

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
    """Read a recording, optionally with a labels YAML and an explicit goal (m).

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
    return demo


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
