"""What a model reads of a recording: the classifier's features and the detector's input."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from tadmp.core.features import BLOCKS, PAPER, angular_velocity, stage_features, words
from tadmp.data.demonstration import Demonstration
from tadmp.errors import ConfigError, DataError

__all__ = ["DETECTOR_FEATURES", "detector_feature_set", "detector_input", "recording_features"]

FloatArray = NDArray[np.float64]


DETECTOR_FEATURES = (("force",), ("force", "torque"))
"""What the failure detector can judge, as feature sets: the force (the paper), or the wrench."""


def detector_feature_set(spec: str | Sequence[str]) -> tuple[str, ...]:
    """The detector's feature set named by ``spec``: ``"force"``, ``"force+torque"`` or a
    sequence of block names, as a tuple of :data:`~tadmp.core.features.BLOCKS`' names in their
    order (one of :data:`DETECTOR_FEATURES`); another is a :class:`~tadmp.errors.ConfigError`."""
    names = words(spec)
    chosen = tuple(b for b in BLOCKS if b in names)
    if chosen not in DETECTOR_FEATURES or set(names) != set(chosen):
        valid = ["+".join(f) for f in DETECTOR_FEATURES]
        raise ConfigError(f"detector_features must be one of {valid} (or their blocks as a "
                          f"sequence), got {spec!r}")  # fmt: skip
    return chosen


def detector_input(demo: Demonstration, wrench: bool = False) -> FloatArray:
    """What the failure detector reads of ``demo``: its force (n, 3), or with ``wrench`` the force
    and the torque (n, 6)."""
    if not wrench:
        return demo.force
    if demo.torque is None:
        raise DataError("a detector on force and torque needs the torque, which the recording does "
                        "not carry (CSV columns tx,ty,tz; a bag's wrench)", path=demo.source)  # fmt: skip
    return np.hstack([demo.force, demo.torque])


def recording_features(
    demo: Demonstration, features: Sequence[str] = PAPER, goal: FloatArray | None = None
) -> FloatArray:
    """The stage features (n, d) of ``demo`` (:func:`tadmp.core.features.stage_features`) for the
    blocks ``features``: goal-relative to ``goal`` (default the recording's), the orientation
    error relative to its last orientation, the angular velocity by finite differences."""
    g = demo.goal if goal is None else goal
    need = {"torque": demo.torque, "orientation": demo.orientation,
            "angular_velocity": demo.orientation}  # fmt: skip
    missing = [b for b in features[3:] if need[b] is None]
    if missing:
        what = " and ".join("a torque" if b == "torque" else "an orientation" for b in missing)
        raise DataError(f"the features {list(features)} need {what}, which the recording does "
                        f"not carry: record them (CSV columns qx,qy,qz,qw and tx,ty,tz) or learn "
                        "the paper's features", path=demo.source)  # fmt: skip
    q = demo.orientation
    return stage_features(
        demo.position, demo.force, demo.velocity, g, features=features, torque=demo.torque,
        orientation=q, goal_orientation=None if q is None else q[-1],
        angular_velocity=None if q is None or "angular_velocity" not in features
        else angular_velocity(demo.t, q),
    )  # fmt: skip
