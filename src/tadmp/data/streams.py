"""What real recordings need before they become Demonstrations: aligned clocks, unwrapped angles,
a tared force sensor."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from tadmp.data.demonstration import Demonstration
from tadmp.errors import DataError

__all__ = ["align_to", "tare_force", "unwrap_angles"]

FloatArray = NDArray[np.float64]


def align_to(t: FloatArray, t_src: FloatArray, values: FloatArray) -> FloatArray:
    """Linear interpolation of a stream sampled at ``t_src`` onto the clock ``t``.

    Streams of different rates or a few rows' difference (a sensor that started late) are aligned
    on time, not on row number. Times outside ``t_src`` take the nearest end value.

    Parameters
    ----------
    t : ndarray, shape (n,)
    t_src : ndarray, shape (m,), increasing
    values : ndarray, shape (m, d)

    Returns
    -------
    ndarray, shape (n, d)
    """
    t_src = np.asarray(t_src, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[0] != t_src.shape[0]:
        raise DataError(
            f"values must be (m, d) with m = len(t_src) = {t_src.shape[0]}, got {values.shape}"
        )
    order = np.argsort(t_src, kind="stable")
    ts, vs = t_src[order], values[order]
    keep = np.r_[True, np.diff(ts) > 0]  # duplicate stamps: keep the first
    ts, vs = ts[keep], vs[keep]
    return np.column_stack([np.interp(t, ts, vs[:, j]) for j in range(vs.shape[1])])


def unwrap_angles(angles: FloatArray) -> FloatArray:
    """Remove 2 pi jumps from angle columns (rad), shape (n, k): near a singularity (pitch close
    to -pi/2) roll and yaw of an RPY pose jump by 2 pi between samples."""
    return np.unwrap(np.asarray(angles, dtype=np.float64), axis=0)


def tare_force(demo: Demonstration, window_s: float = 0.5) -> Demonstration:
    """Subtract the mean force of the first ``window_s`` seconds (free space before contact).

    A force sensor's bias drifts between sessions and trials; taring each recording at its start
    removes it.
    """
    n = int(np.searchsorted(demo.t - demo.t[0], window_s)) + 1
    bias = demo.force[: max(n, 1)].mean(axis=0)
    return demo.replace(force=demo.force - bias)
