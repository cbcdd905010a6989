"""Smoothing and numerical derivatives of sampled signals.

Velocity that a recording lacks is estimated here, and the DMP fit takes its derivatives from here.
The filter is a Savitzky-Golay filter (local cubic polynomial, least squares) over a window of
``window_s`` seconds on uniformly sampled data; on non-uniform time stamps the signal is first
interpolated onto a uniform grid at the median sample period, filtered, and interpolated back.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["is_uniform", "jump_segments", "minimum_jerk", "smooth_derivatives"]

FloatArray = NDArray[np.float64]


def minimum_jerk(u: ArrayLike) -> Any:
    """The minimum-jerk profile ``u^3 (10 - 15 u + 6 u^2)`` of progress ``u`` (scalar or array),
    clipped to [0, 1]: 0 to 1 with zero velocity and acceleration at both ends."""
    u = np.clip(u, 0.0, 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u)


def is_uniform(t: FloatArray, rtol: float = 0.05) -> bool:
    """True when every sample period is within ``rtol`` of the median period."""
    dt = np.diff(t)
    med = float(np.median(dt))
    return bool(np.all(np.abs(dt - med) <= rtol * med))


def _window_samples(window_s: float, dt: float, n: int, polyorder: int) -> int:
    w = int(round(window_s / dt)) | 1  # odd
    w = max(w, polyorder + 2 | 1)
    if w > n:
        w = n if n % 2 == 1 else n - 1
    return w


def jump_segments(t: FloatArray, y: FloatArray, jump_speed: float) -> list[slice]:
    """Split at steps faster than ``jump_speed`` (units of y per s) between two samples.

    Real recordings jump (a controller switching its tool frame moved one logged pose 55 mm in
    5 ms); differentiating across such a step turns it into a velocity spike of metres per second.
    """
    step = np.linalg.norm(np.diff(np.atleast_2d(y.T).T, axis=0), axis=1) / np.diff(t)
    cuts = np.flatnonzero(step > jump_speed) + 1
    bounds = [0, *cuts.tolist(), t.shape[0]]
    return [slice(a, b) for a, b in itertools.pairwise(bounds) if b > a]


def smooth_derivatives(
    t: FloatArray,
    y: FloatArray,
    window_s: float = 0.05,
    polyorder: int = 3,
    jump_speed: float | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Smoothed signal, first and second derivative.

    Parameters
    ----------
    t : ndarray, shape (n,)
        Strictly increasing time stamps (s).
    y : ndarray, shape (n, d)
        Samples.
    window_s : float
        Savitzky-Golay window length (s). 0 disables smoothing (central differences only).
    polyorder : int
        Polynomial order of the local fit.
    jump_speed : float, optional
        Treat steps faster than this (units of y per s) as discontinuities: each piece between
        them is differentiated on its own (see :func:`jump_segments`).

    Returns
    -------
    y_s, yd, ydd : ndarray, shape (n, d)
        Smoothed signal and its derivatives (units of y per s and per s^2).
    """
    from scipy.signal import savgol_filter  # scipy.signal takes a second to import: only here

    y = np.asarray(y, dtype=np.float64)
    if jump_speed is not None:
        parts = jump_segments(t, y, jump_speed)
        if len(parts) > 1:  # differentiate each piece on its own; a jump has no velocity
            outs = [smooth_derivatives(t[sl], y[sl], window_s, polyorder) for sl in parts]
            return tuple(np.concatenate([o[i] for o in outs]) for i in range(3))  # type: ignore[return-value]
    squeeze = y.ndim == 1
    if squeeze:
        y = y[:, None]
    n = y.shape[0]
    if not is_uniform(t):
        dt = float(np.median(np.diff(t)))
        grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        yg = np.column_stack([np.interp(grid, t, y[:, j]) for j in range(y.shape[1])])
        ys, yd, ydd = smooth_derivatives(grid, yg, window_s, polyorder)
        out = tuple(
            np.column_stack([np.interp(t, grid, a[:, j]) for j in range(a.shape[1])])
            for a in (ys, yd, ydd)
        )
        return out[0], out[1], out[2]
    dt = float((t[-1] - t[0]) / (n - 1))
    w = _window_samples(window_s, dt, n, polyorder) if window_s > 0 else 0
    if w > polyorder and n > polyorder + 1:
        ys = savgol_filter(y, w, polyorder, axis=0, mode="interp")
        yd = savgol_filter(y, w, polyorder, deriv=1, delta=dt, axis=0, mode="interp")
        ydd = savgol_filter(y, w, polyorder, deriv=2, delta=dt, axis=0, mode="interp")
    else:
        ys = y.copy()
        yd = np.gradient(y, t, axis=0)
        ydd = np.gradient(yd, t, axis=0)
    if squeeze:
        return ys[:, 0], yd[:, 0], ydd[:, 0]
    return ys, yd, ydd
