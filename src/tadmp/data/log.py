"""ExecutionLog: what the executor saw and did on every tick, stored in preallocated chunks.

Memory grows by one fixed-size chunk at a time (no per-tick allocation, no copying of old rows);
``array()`` joins the chunks once when the log is read.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from tadmp._files import atomic_write
from tadmp.core.modes import MODES, OLD_MODE_NAMES
from tadmp.errors import DataError

__all__ = ["LOG_MARKERS", "MODES", "POSE_COLUMNS", "Event", "ExecutionLog", "is_log_csv"]

FloatArray = NDArray[np.float64]

_XYZ = ("x", "y", "z")
_XYZW = ("x", "y", "z", "w")

POSE_COLUMNS = (("orientation", 4), ("torque", 3), ("command_orientation", 4),
                ("command_angular_velocity", 3))  # fmt: skip
"""The columns of a log with ``pose=True``: the measured orientation (x, y, z, w) and torque
(N m, about the TCP), the commanded orientation and angular velocity (rad/s); NaN where the
observation had none."""

_PREFIX = {"position": "", "velocity": "v", "force": "f", "torque": "t", "orientation": "q",
           "command_orientation": "command_q", "command_angular_velocity": "command_w"}  # fmt: skip
"""CSV column prefixes of the 3- and 4-wide columns: ``x, y, z`` and ``qx, qy, qz, qw`` as in a
recording's CSV."""


@dataclass(frozen=True)
class Event:
    """Something that happened during an execution, in words a user would use."""

    t: float
    kind: str
    message: str


class ExecutionLog:
    """Columnar per-tick log.

    Columns (widths): ``t`` (1, s), ``position``, ``velocity`` (``position_dim`` each),
    ``force`` (``force_dim``; measured),
    ``stage`` (1, index into ``stage_names``), ``posterior`` (n_stages), ``distance`` (1, Mahalanobis
    distance, eq. 9), ``threshold`` (1), ``failure`` (1, 0/1), ``mode`` (1, index into
    :data:`MODES`), ``command_position``, ``command_velocity`` (``position_dim`` each), with
    ``pose`` the :data:`POSE_COLUMNS`, then any ``extra`` columns. The executor gives the model's
    dimensions (3 and 3: x, y, z).
    """

    def __init__(
        self,
        stage_names: Sequence[str],
        *,
        extra: Sequence[tuple[str, int]] = (),
        chunk_rows: int = 8192,
        position_dim: int = len(_XYZ),
        force_dim: int = len(_XYZ),
        pose: bool = False,
    ) -> None:
        self.stage_names = tuple(stage_names)
        self.pose = bool(pose)
        self.extra = tuple(extra)
        self.position_dim, self.force_dim = int(position_dim), int(force_dim)
        P, F = self.position_dim, self.force_dim
        fields = [
            ("t", 1),
            ("position", P),
            ("velocity", P),
            ("force", F),
            ("stage", 1),
            ("posterior", len(self.stage_names)),
            ("distance", 1),
            ("threshold", 1),
            ("failure", 1),
            ("mode", 1),
            ("command_position", P),
            ("command_velocity", P),
            *(POSE_COLUMNS if self.pose else ()),
            *extra,
        ]
        self.columns: dict[str, slice] = {}
        start = 0
        for name, width in fields:
            self.columns[name] = slice(start, start + width)
            start += width
        self.width = start
        self._chunk_rows = int(chunk_rows)
        self._chunks: list[FloatArray] = []
        self._n_in_last = 0
        self._n = 0
        self._joined: FloatArray | None = None
        self.events: list[Event] = []

    def next_row(self) -> FloatArray:
        """A zeroed row of width ``self.width`` to fill in place (a view into the current chunk)."""
        row = self.pending_row()
        self.commit_row()
        return row

    def pending_row(self) -> FloatArray:
        """The zeroed row that :meth:`next_row` would return, without taking it: a compiled tick
        may fill it and then :meth:`commit_row`, or leave it for the next ``next_row``."""
        if not self._chunks or self._n_in_last == self._chunks[-1].shape[0]:
            self._chunks.append(np.zeros((self._chunk_rows, self.width)))
            self._n_in_last = 0
        return self._chunks[-1][self._n_in_last]

    def commit_row(self) -> None:
        """Take the row :meth:`pending_row` returned (it was filled)."""
        self._n_in_last += 1
        self._n += 1
        self._joined = None

    def event(self, t: float, kind: str, message: str) -> None:
        self.events.append(Event(float(t), kind, message))

    def __len__(self) -> int:
        return self._n

    @property
    def nbytes(self) -> int:
        """Memory held by the log's chunks (bytes)."""
        return sum(c.nbytes for c in self._chunks)

    def array(self) -> FloatArray:
        """All rows, shape (n_ticks, width)."""
        if self._joined is None:
            if not self._chunks:
                self._joined = np.zeros((0, self.width))
            else:
                self._joined = np.concatenate(self._chunks)[: self._n]
        return self._joined

    def __getitem__(self, name: str) -> FloatArray:
        """One column: shape (n,) for width 1, else (n, width)."""
        try:
            sl = self.columns[name]
        except KeyError:
            raise KeyError(f"no column {name!r}; columns: {list(self.columns)}") from None
        block = self.array()[:, sl]
        return block[:, 0] if sl.stop - sl.start == 1 else block

    def with_columns(self, columns: dict[str, FloatArray]) -> ExecutionLog:
        """A copy with extra width-1 columns (each shape (n_ticks,)) appended."""
        n = len(self)
        for name, col in columns.items():
            if np.shape(col) != (n,):
                raise DataError(f"column {name!r} has shape {np.shape(col)}, expected ({n},)")
        out = ExecutionLog(
            self.stage_names, extra=[*self.extra, *((k, 1) for k in columns)],
            chunk_rows=max(n, 1), position_dim=self.position_dim, force_dim=self.force_dim,
            pose=self.pose,
        )  # fmt: skip
        if n:
            block = out.next_rows(n)
            block[:, : self.width] = self.array()
            for name, col in columns.items():
                block[:, out.columns[name]] = np.asarray(col, dtype=np.float64)[:, None]
        out.events = list(self.events)
        return out

    def next_rows(self, n: int) -> FloatArray:
        """``n`` zeroed rows to fill in place, as one block (n, width)."""
        if not self._chunks or self._n_in_last + n > self._chunks[-1].shape[0]:
            if self._chunks:  # keep only the used rows of the current chunk
                self._chunks[-1] = self._chunks[-1][: self._n_in_last]
            self._chunks.append(np.zeros((max(n, self._chunk_rows), self.width)))
            self._n_in_last = 0
        block = self._chunks[-1][self._n_in_last : self._n_in_last + n]
        self._n_in_last += n
        self._n += n
        self._joined = None
        return block

    def stage_names_per_tick(self) -> list[str]:
        return [self.stage_names[int(i)] for i in self["stage"]]

    def mode_names_per_tick(self) -> list[str]:
        return [MODES[int(i)] for i in self["mode"]]

    # ----------------------------------------------------------------- CSV
    def header(self) -> list[str]:
        """The CSV header of this log's columns (one name per value)."""
        names: list[str] = []
        for name, sl in self.columns.items():
            width = sl.stop - sl.start
            if name == "posterior":
                names += [f"p_{s}" for s in self.stage_names]
            elif width == len(_XYZ):
                prefix = _PREFIX.get(name, f"{name}_")
                names += [f"{prefix}{a}" for a in _XYZ]
            elif width == len(_XYZW) and name in _PREFIX:
                names += [f"{_PREFIX[name]}{a}" for a in _XYZW]
            elif width == 1:
                names.append(name)
            else:
                names += [f"{name}_{i}" for i in range(width)]
        return names

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write the log as CSV (stage and mode as names), atomically."""
        data = self.array()
        header = self.header()
        stage_col = header.index("stage")
        mode_col = header.index("mode")
        with atomic_write(path, "w") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(header)
            for row in data:
                cells = [f"{v:.9g}" for v in row]
                cells[stage_col] = self.stage_names[int(row[stage_col])]
                cells[mode_col] = MODES[int(row[mode_col])]
                w.writerow(cells)

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> ExecutionLog:
        """Read a log written by :meth:`to_csv` (extra columns of width 1 are kept)."""
        with open(path, encoding="utf-8", newline="") as fh:
            rows = list(csv.reader(fh))
        if not rows:
            raise DataError("empty execution log", path=str(path))
        header = rows[0]
        stages = tuple(h[2:] for h in header if h.startswith("p_"))
        pose = "qw" in header
        known = set(cls(stages, pose=pose).header())
        extra = [(h, 1) for h in header if h not in known]
        log = cls(stages, extra=extra, pose=pose)
        if log.header() != header:
            raise DataError(f"unexpected execution-log columns {header}", path=str(path))
        s_col, m_col = header.index("stage"), header.index("mode")
        for line, r in enumerate(rows[1:], start=2):
            row = log.next_row()
            try:
                vals = [float(c) if j not in (s_col, m_col) else 0.0 for j, c in enumerate(r)]
                vals[s_col] = float(stages.index(r[s_col]))
                vals[m_col] = float(MODES.index(OLD_MODE_NAMES.get(r[m_col], r[m_col])))
            except ValueError as exc:
                raise DataError(f"bad value: {exc}", path=str(path), line=line) from None
            row[:] = vals
        return log


LOG_MARKERS = ("distance", "threshold", "mode")
"""Columns that an execution log's CSV has and a recording's has not."""


def is_log_csv(path: str | os.PathLike[str]) -> bool:
    """Whether the CSV at ``path`` is an execution log (:meth:`ExecutionLog.to_csv`): its header
    has :data:`LOG_MARKERS`."""
    with open(path, encoding="utf-8", newline="") as fh:
        for row in csv.reader(fh):
            if row and not row[0].startswith("#"):
                return set(LOG_MARKERS) <= {c.strip() for c in row}
    return False
