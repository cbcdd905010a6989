"""Stage labels as a YAML file of intervals .

::

    stages:
      - {name: approach, start: 0.0, end: 17.0}
      - {name: alignment, start: 17.0, end: 32.8}
      - {name: insertion, start: 32.8, end: 38.0}

Intervals are in seconds, in order, contiguous (each starts where the previous ends, within one
sample period), inside the recording (within one sample period), each stage named once. Times count from the
recording's first sample. An optional ``goal: [x, y, z]`` (m) gives the recording's goal (the
pose at full insertion, when its last sample is not: an arm that moves on past it)::

    goal: [-0.400, 0.000, 0.200]
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from tadmp._files import atomic_write
from tadmp.core.segments import StageInterval
from tadmp.errors import DataError

__all__ = ["labels_from_intervals", "read_label_goal", "read_labels", "write_labels"]


def _document(path: str | os.PathLike[str]) -> dict[str, Any]:
    src = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"cannot read labels file: {exc.strerror}", path=src) from exc
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise DataError(
            "not valid YAML", path=src, line=None if line is None else line + 1
        ) from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("stages"), list):
        raise DataError(
            "expected a mapping with a list 'stages: [{name, start, end}, ...]'", path=src
        )
    return doc


def read_label_goal(path: str | os.PathLike[str]) -> NDArray[np.float64] | None:
    """The ``goal: [x, y, z]`` (m) of a labels YAML, or None when it gives none."""
    goal = _document(path).get("goal")
    return None if goal is None else _goal(goal, path)


def _goal(goal: object, path: str | os.PathLike[str]) -> NDArray[np.float64]:
    """``goal`` as three finite numbers (3,) (m), or a DataError naming ``path``."""
    try:
        g = np.asarray(goal, dtype=np.float64)
    except (TypeError, ValueError):
        g = np.empty(0)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise DataError(f"goal must be three finite numbers [x, y, z] (m), got {goal!r}",
                        path=str(path))  # fmt: skip
    return g


def read_labels(path: str | os.PathLike[str]) -> list[StageInterval]:
    """Read a labels YAML into a list of intervals (checked for order and names)."""
    src = str(path)
    doc = _document(path)
    out: list[StageInterval] = []
    for i, item in enumerate(doc["stages"]):
        if not isinstance(item, dict) or not {"name", "start", "end"} <= set(item):
            raise DataError(
                f"stage entry {i} must have name, start and end; got {item!r}", path=src
            )
        try:
            start, end = float(item["start"]), float(item["end"])
        except (TypeError, ValueError):
            raise DataError(
                f"stage {item['name']!r}: start and end must be numbers (s), got "
                f"{item['start']!r}, {item['end']!r}",
                path=src,
            ) from None
        if not (np.isfinite(start) and np.isfinite(end)) or end < start:
            raise DataError(
                f"stage {item['name']!r}: needs finite start <= end, got {start}..{end}", path=src
            )
        out.append(StageInterval(str(item["name"]), start, end))
    _check_names(out, src)
    return out


def _check_names(intervals: Sequence[StageInterval], src: str | None) -> None:
    names = [iv.name for iv in intervals]
    if len(names) < 2:
        raise DataError(f"need at least 2 stages, got {names}", path=src)
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise DataError(f"stage {name!r} is named twice; stages: {names}", path=src)
        seen.add(name)


def labels_from_intervals(
    t: NDArray[np.float64],
    intervals: Sequence[StageInterval],
    source: str | None = None,
) -> tuple[NDArray[np.int64], tuple[str, ...]]:
    """Per-sample stage indices for time stamps ``t`` (s), shape (n,), and the stage names.

    A sample at time ``t_i`` belongs to the interval with ``start <= t_i < end``; the last interval
    also takes its end. Gaps, overlaps and intervals past the data raise :class:`DataError`.
    """
    _check_names(intervals, source)
    tol = float(np.median(np.diff(t))) * 1.001 if t.shape[0] > 1 else 0.0
    for prev, cur in itertools.pairwise(intervals):
        if cur.start < prev.end - tol:
            raise DataError(
                f"stages {prev.name!r} ({prev.start}..{prev.end} s) and {cur.name!r} "
                f"({cur.start}..{cur.end} s) overlap",
                path=source,
            )
        if cur.start > prev.end + tol:
            raise DataError(
                f"gap between stage {prev.name!r} (ends {prev.end} s) and {cur.name!r} "
                f"(starts {cur.start} s)",
                path=source,
            )
    first, last = intervals[0], intervals[-1]
    if first.start > t[0] + tol:
        raise DataError(
            f"the first stage {first.name!r} starts at {first.start} s, after the data starts "
            f"({t[0]:.6g} s): samples before it have no stage",
            path=source,
        )
    if last.end < t[-1] - tol or last.end > t[-1] + tol or first.start < t[0] - tol:
        raise DataError(
            f"the labels span {first.start}..{last.end} s but the data spans "
            f"{t[0]:.6g}..{t[-1]:.6g} s",
            path=source,
        )
    boundaries = np.array([iv.start for iv in intervals[1:]])
    labels = np.searchsorted(boundaries, t, side="right").astype(np.int64)
    return labels, tuple(iv.name for iv in intervals)


def write_labels(
    intervals: Sequence[StageInterval],
    path: str | os.PathLike[str],
    goal: Sequence[float] | NDArray[np.float64] | None = None,
) -> None:
    """Write intervals, and the ``goal`` (3,) (m) if given (:func:`read_label_goal`), as a
    labels YAML, atomically."""
    doc: dict[str, object] = {
        "stages": [
            {"name": iv.name, "start": round(iv.start, 6), "end": round(iv.end, 6)}
            for iv in intervals
        ]
    }
    if goal is not None:
        doc["goal"] = [round(float(v), 9) for v in _goal(goal, path)]
    with atomic_write(path, "w") as fh:
        yaml.safe_dump(doc, fh, sort_keys=False, default_flow_style=None)
