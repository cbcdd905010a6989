"""Honest statistics for the report: mean +- std, bootstrap intervals, Wilson intervals for rates."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["bootstrap_ci", "clopper_pearson", "summarise", "wilson"]


def wilson(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """95 % Wilson score interval of a rate ``successes / n``."""
    if n == 0:
        return (math.nan, math.nan)
    p = successes / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def clopper_pearson(k: int, n: int) -> list[float]:
    """The exact (Clopper-Pearson) 95 % interval ``[low, high]`` of a rate ``k / n`` (scipy's
    ``binomtest``); NaNs for ``n = 0``."""
    from scipy.stats import binomtest

    if n == 0:
        return [math.nan, math.nan]
    ci = binomtest(k, n).proportion_ci(0.95, method="exact")
    return [float(ci.low), float(ci.high)]


def bootstrap_ci(
    values: np.ndarray, stat: str = "mean", n_boot: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean (or median) of ``values``."""
    if stat not in ("mean", "median"):
        raise ValueError(f"stat must be 'mean' or 'median', got {stat!r}")
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    draws = rng.choice(v, size=(n_boot, v.size), replace=True)
    s = draws.mean(axis=1) if stat == "mean" else np.median(draws, axis=1)
    return (float(np.percentile(s, 2.5)), float(np.percentile(s, 97.5)))


def summarise(values: np.ndarray) -> dict[str, Any]:
    """mean, std, min, max, n and the bootstrap 95 % interval of the mean."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"n": 0, "mean": math.nan, "std": math.nan, "min": math.nan, "max": math.nan,
                "ci95": [math.nan, math.nan]}  # fmt: skip
    lo, hi = bootstrap_ci(v)
    return {
        "n": int(v.size),
        "mean": float(v.mean()),
        "std": float(v.std(ddof=1)) if v.size > 1 else 0.0,
        "min": float(v.min()),
        "max": float(v.max()),
        "ci95": [lo, hi],
    }
