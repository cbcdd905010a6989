"""Boundary checks shared by the public API: validate once, name the argument, then trust."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.errors import ConfigError, DataError

FloatArray = NDArray[np.float64]


def as_float_array(value: Any, name: str, shape: tuple[int | None, ...]) -> FloatArray:
    """Return ``value`` as a finite float64 array of ``shape`` (``None`` = any length).

    Raises
    ------
    DataError
        If the shape differs or a value is NaN or infinite.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise DataError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if arr.ndim != len(shape) or any(
        want is not None and got != want for got, want in zip(arr.shape, shape, strict=True)
    ):
        want_s = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise DataError(f"{name} must have shape {want_s}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise DataError(f"{name} has a non-finite value at index {tuple(int(i) for i in bad)}")
    return arr


def as_vector3(value: Any, name: str) -> FloatArray:
    """A finite 3-vector (metres, newtons, ...)."""
    return as_float_array(value, name, (3,))


def as_stiffness(
    value: Any, name: str = "stiffness", *, path: str | None = None, line: int | None = None
) -> FloatArray:
    """A translational stiffness: 3 positive finite numbers (N/m); a :class:`DataError` naming
    ``path`` and ``line`` otherwise."""
    try:
        k = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        k = np.array([])
    if k.shape != (3,) or not np.all(np.isfinite(k)) or np.any(k <= 0):
        raise DataError(f"{name} must be 3 positive numbers (N/m), got {value!r}", path=path,
                        line=line)  # fmt: skip
    return k


def check_positive(value: float, name: str) -> float:
    """A strictly positive finite float."""
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ConfigError(f"{name} must be > 0, got {value!r}")
    return v


def check_range(value: float, name: str, low: float, high: float) -> float:
    """A float in the closed interval [low, high]."""
    v = float(value)
    if not np.isfinite(v) or not low <= v <= high:
        raise ConfigError(f"{name} must be in [{low}, {high}], got {value!r}")
    return v
