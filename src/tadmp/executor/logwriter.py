"""The execution log's writer: one row per tick, the pose columns, the events."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from tadmp.core.modes import Mode
from tadmp.data.log import ExecutionLog
from tadmp.executor.perception import Percept

__all__ = ["LogWriter"]

FloatArray = NDArray[np.float64]

_MODE_CODE = {m.label: float(m.value) for m in Mode}


class LogWriter:
    """Writes an :class:`~tadmp.data.log.ExecutionLog` of one execution, or nothing.

    Parameters
    ----------
    log : ExecutionLog or None
        The log to fill (``None``: no log; :meth:`row` and :meth:`event` do nothing).
    """

    def __init__(self, log: ExecutionLog | None) -> None:
        self.log = log
        self.pose = log is not None and log.pose
        cols = log.columns if self.pose and log is not None else {}
        none = slice(0, 0)
        self._q = cols.get("orientation", none)
        self._torque = cols.get("torque", none)
        self._q_cmd = cols.get("command_orientation", none)
        self._w_cmd = cols.get("command_angular_velocity", none)
        self.measured_at = self._q.start
        """Where the measured orientation (4,) and torque (3,) start in a row (pose logs)."""
        self.commanded_at = self._q_cmd.start
        """Where the commanded orientation (4,) and angular velocity (3,) start in a row."""

    def event(self, t: float, kind: str, message: str) -> None:
        if self.log is not None:
            self.log.event(t, kind, message)

    def row(
        self,
        t: float,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        percept: Percept,
        mode: str,
        cmd: FloatArray,
        vel: FloatArray,
    ) -> FloatArray | None:
        """Append the row of a tick (observation, perception, mode, command); returns it, for
        the pose columns, or ``None`` without a log."""
        log = self.log
        if log is None:
            return None
        row = log.next_row()
        c = log.columns
        row[0] = t
        row[c["position"]] = p
        row[c["velocity"]] = v
        row[c["force"]] = f
        row[c["stage"]] = percept.stage
        row[c["posterior"]] = percept.posterior
        row[c["distance"]] = percept.distance
        row[c["threshold"]] = percept.threshold
        row[c["failure"]] = 1.0 if percept.failure else 0.0
        row[c["mode"]] = _MODE_CODE[mode]
        row[c["command_position"]] = cmd
        row[c["command_velocity"]] = vel
        return row

    def write_pose(
        self,
        row: FloatArray,
        q: FloatArray | None,
        torque: FloatArray | None,
        q_cmd: FloatArray | None,
        w_cmd: FloatArray | None,
    ) -> None:
        """The pose columns of a row: measured orientation (4,) and torque (3,), commanded
        orientation (4,) and angular velocity (3,); NaN where there is none."""
        row[self._q] = math.nan if q is None else q
        row[self._torque] = math.nan if torque is None else torque
        if q_cmd is None:
            row[self._q_cmd] = math.nan
            row[self._w_cmd] = math.nan
        else:
            row[self._q_cmd] = q_cmd
            row[self._w_cmd] = w_cmd

    def write_measured(
        self, row: FloatArray, q: FloatArray | None, torque: FloatArray | None
    ) -> None:
        """The measured orientation (4,) and torque (3,) of a pose row (NaN where there is
        none)."""
        row[self._q] = math.nan if q is None else q
        row[self._torque] = math.nan if torque is None else torque
