"""Recovery strategies behind one interface, and the resume policy.

A new strategy goes in its own module here: subclass :class:`RecoveryStrategy`, add its end
reasons to the mode table (:data:`tadmp.core.modes.TRANSITIONS`) and register it in
:data:`STRATEGIES`. ``docs/architecture.md`` walks through it.
"""

from __future__ import annotations

from typing import Any

from tadmp.core.recovery.base import ALIGNED, RecoveryStep, RecoveryStrategy
from tadmp.core.recovery.resume import ResumePlan, ResumePolicy
from tadmp.core.recovery.rotational import RotationalSearch, centre_of_pressure
from tadmp.core.recovery.spiral import SpiralSearch
from tadmp.core.recovery.tilt import TiltSearch
from tadmp.errors import ConfigError

__all__ = [
    "ALIGNED",
    "STRATEGIES",
    "RecoveryStep",
    "RecoveryStrategy",
    "ResumePlan",
    "ResumePolicy",
    "RotationalSearch",
    "SpiralSearch",
    "TiltSearch",
    "centre_of_pressure",
    "check_strategy",
    "make_strategy",
]

STRATEGIES: dict[str, type[RecoveryStrategy]] = {
    SpiralSearch.name: SpiralSearch,
    RotationalSearch.name: RotationalSearch,
    TiltSearch.name: TiltSearch,
}
"""Every strategy, by the name model files store."""


def check_strategy(name: str) -> str:
    """``name`` if it is a strategy of :data:`STRATEGIES`, else a ``ConfigError`` naming them."""
    if name not in STRATEGIES:
        raise ConfigError(f"unknown recovery strategy {name!r}; strategies: {sorted(STRATEGIES)}")
    return name


def make_strategy(name: str, params: dict[str, Any] | None = None) -> RecoveryStrategy:
    """The strategy ``name`` built with ``params`` (its keyword arguments)."""
    check_strategy(name)
    try:
        return STRATEGIES[name](**(params or {}))
    except TypeError as exc:
        raise ConfigError(f"bad parameters for the {name} strategy: {exc}") from None
