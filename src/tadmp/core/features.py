"""Goal-relative stage features (paper eq. 4): ``u = [p - p_g, F, v]``, 9-D."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["FEATURE_NAMES", "N_FEATURES", "stage_features"]

FloatArray = NDArray[np.float64]

FEATURE_NAMES = ("dx", "dy", "dz", "fx", "fy", "fz", "vx", "vy", "vz")
N_FEATURES = 9


def stage_features(
    position: FloatArray, force: FloatArray, velocity: FloatArray, goal: FloatArray
) -> FloatArray:
    """Stack the features of eq. (4).

    Parameters
    ----------
    position, force, velocity : ndarray, shape (n, 3) or (3,)
        End-effector position (m), contact force (N) and velocity (m/s).
    goal : ndarray, shape (3,)
        Goal position ``p_g`` (m).

    Returns
    -------
    u : ndarray, shape (n, 9) or (9,)
    """
    return np.concatenate([position - goal, force, velocity], axis=-1)
