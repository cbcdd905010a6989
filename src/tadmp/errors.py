"""One exception hierarchy for tadmp.

Every error the package raises on purpose derives from :class:`TadmpError`, so a caller can
catch the whole family with one ``except``. Subclasses name the cause and carry the evidence.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "ConfigError",
    "DataError",
    "ModelFileError",
    "NotFittedError",
    "RecoveryFailed",
    "StiffnessWarning",
    "TadmpError",
    "TadmpWarning",
]


class TadmpError(Exception):
    """Base class of every error raised by tadmp."""


class TadmpWarning(UserWarning):
    """Base class of tadmp's warnings: the input works, but not as its user likely expects."""


class StiffnessWarning(TadmpWarning):
    """A demonstration that presses on the part is learnt without the controller's stiffness: the
    replay of the measured positions will not press as the demonstrator did."""


class DataError(TadmpError, ValueError):
    """A recording, a labels file or an array given by the user is not usable.

    The message names the file (when there is one), the line or column, and the problem.
    """

    def __init__(self, message: str, *, path: str | None = None, line: int | None = None) -> None:
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f", line {line}"
            where += ": "
        super().__init__(where + message)
        self.path = path
        self.line = line


class ConfigError(TadmpError, ValueError):
    """A parameter is out of its valid range (the message gives the range)."""


class NotFittedError(TadmpError, RuntimeError):
    """An estimator was used before ``fit``."""


class ModelFileError(TadmpError):
    """A model file is missing, truncated, tampered with, or from an unknown schema version."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(f"{path}: {message}" if path else message)
        self.path = path


class RecoveryFailed(TadmpError):
    """A recovery strategy ended without finding the hole.

    Attributes carry the evidence: the reason (``radius_exhausted``, ``force_limit``,
    ``timeout``, ...), the strategy's name, the search time (s), the radius reached (m), the last
    force (N), and whatever else the strategy reports (``evidence``).
    """

    def __init__(
        self,
        reason: str,
        *,
        duration_s: float,
        force_n: Any,
        radius_m: float = 0.0,
        strategy: str = "spiral",
        **evidence: Any,
    ) -> None:
        super().__init__(
            f"{strategy} search ended with {reason!r} after {duration_s:.2f} s at radius "
            f"{radius_m * 1e3:.2f} mm (last force {force_n} N)"
        )
        self.reason = reason
        self.strategy = strategy
        self.radius_m = radius_m
        self.duration_s = duration_s
        self.force_n = force_n
        self.evidence = dict(evidence)
