"""The last seconds of the robot's streams, raw: what the tare, the start check and
``tadmp ros2 check`` judge."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

__all__ = ["StreamWindow", "WindowSamples"]

FloatArray = NDArray[np.float64]


class WindowSamples(NamedTuple):
    """Samples of a window, oldest first: stamps (n,) (s), raw force and torque (n, 3) (sensor
    frame), TCP position (n, 3) (m) and orientation (n, 4) (x, y, z, w) at each wrench."""

    t: FloatArray
    force: FloatArray
    torque: FloatArray
    position: FloatArray
    orientation: FloatArray

    @property
    def span_s(self) -> float:
        """Time the samples cover (s)."""
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def motion_m(self) -> float:
        """Largest excursion of the TCP along an axis over the window (m)."""
        return float(np.ptp(self.position, axis=0).max()) if self.t.size else 0.0


class StreamWindow:
    """A ring of the last ``capacity`` wrench messages, each with the pose that came before it.

    :meth:`add` costs a row copy (the node calls it on every wrench message); :meth:`last`
    returns the samples of the last ``seconds``.
    """

    def __init__(self, capacity: int) -> None:
        self._rows = np.zeros((max(int(capacity), 2), 14))
        self._n = 0

    def add(
        self,
        t: float,
        force: tuple[float, float, float],
        torque: tuple[float, float, float],
        position: FloatArray,
        orientation: tuple[float, float, float, float],
    ) -> None:
        row = self._rows[self._n % self._rows.shape[0]]
        row[0] = t
        row[1:4] = force
        row[4:7] = torque
        row[7:10] = position
        row[10:14] = orientation
        self._n += 1

    def clear(self) -> None:
        self._n = 0

    def __len__(self) -> int:
        return min(self._n, self._rows.shape[0])

    def last(self, seconds: float) -> WindowSamples:
        """The samples whose stamps lie within ``seconds`` of the newest one (all of them if the
        ring holds less)."""
        n, cap = len(self), self._rows.shape[0]
        start = self._n - n
        idx = np.arange(start, self._n) % cap
        rows = self._rows[idx]
        if n:
            rows = rows[rows[:, 0] >= rows[-1, 0] - seconds]
        return WindowSamples(rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10], rows[:, 10:14])
