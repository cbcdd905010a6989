"""Fault injection: what can go wrong with a robot's sensing, applied to the simulator's observations
before the executor sees them, so that every runtime fault is exercised end to end.

A fault is written ``KIND[@START[:DURATION]]`` (seconds from the start of the execution), e.g.
``nan@12:0.1``. Kinds and the transition the executor must make:

=============  ====================================================  ===========================
kind           what happens                                          expected end
=============  ====================================================  ===========================
``dropout``    no observation at all for DURATION                    hold, then ``resumed`` (up
                                                                      to ``resume_timeout_s``) or
                                                                      ``sensor_timeout``
``stale``      the last observation repeats, stamp and all            ignored; longer than
                                                                      ``sensor_timeout_s``: as
                                                                      ``dropout``
``nan``        force and velocity NaN for DURATION                   hold, ``sensor_fault``
``inf``        force +inf for DURATION                               hold, ``sensor_fault``
``spike``      a force of MAGNITUDE N (default 100) for DURATION     retract, ``force_limit``
``bias``       a force of MAGNITUDE N (default 15) up, from START    in free flight:
               to the end (a sensor drift)                           ``free_space_failure``; in
                                                                      a search: ``search_bound``
``workspace``  the goal lies outside the executor's workspace box    hold, ``workspace``
=============  ====================================================  ===========================

A recovery that does not converge is a scenario rather than a sensor fault: a hole beyond the
spiral's reach (in Python ``SimCase(offset_m=0.003, recovery_params=(("max_radius", 0.0015),))``) ends in
``radius_exhausted`` and a retraction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tadmp.errors import ConfigError
from tadmp.types import Observation

__all__ = ["FAULT_KINDS", "Fault", "parse_fault"]

FAULT_KINDS = ("dropout", "stale", "nan", "inf", "spike", "bias", "workspace")

_DEFAULT_DURATION = {"dropout": 0.1, "stale": 0.1, "nan": 0.1, "inf": 0.1, "spike": 0.01,
                     "bias": math.inf}  # fmt: skip
_DEFAULT_MAGNITUDE = {"spike": 100.0, "bias": 15.0}


@dataclass(frozen=True)
class Fault:
    """A sensing fault from ``start_s`` for ``duration_s`` (s, execution time)."""

    kind: str
    start_s: float = 5.0
    duration_s: float | None = None
    magnitude_n: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ConfigError(f"unknown fault {self.kind!r}; faults: {list(FAULT_KINDS)}")
        if not (math.isfinite(self.start_s) and self.start_s >= 0):
            raise ConfigError(f"fault start must be a time >= 0 s, got {self.start_s}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ConfigError(f"fault duration must be positive, got {self.duration_s}")

    @property
    def duration(self) -> float:
        return (
            self.duration_s
            if self.duration_s is not None
            else _DEFAULT_DURATION.get(self.kind, 0.0)
        )

    @property
    def magnitude(self) -> float:
        """The force (N) of a ``spike`` or ``bias``."""
        if self.magnitude_n is not None:
            return self.magnitude_n
        return _DEFAULT_MAGNITUDE.get(self.kind, 0.0)

    def __str__(self) -> str:
        return f"{self.kind}@{self.start_s:g}:{self.duration:g}"

    def injector(self) -> _Injector:
        """The observation filter for :class:`tadmp.sim.robot.SimRobot` (a fresh one per run)."""
        return _Injector(self)


class _Injector:
    def __init__(self, fault: Fault) -> None:
        self.fault = fault
        self._last: Observation | None = None
        self.applied = 0

    def __call__(self, obs: Observation) -> Observation | None:
        f = self.fault
        active = f.kind != "workspace" and f.start_s <= obs.t < f.start_s + f.duration
        if not active:
            self._last = obs
            return obs
        self.applied += 1
        if f.kind == "dropout":
            return None
        if f.kind == "stale":
            return self._last if self._last is not None else obs
        if f.kind == "nan":
            return obs._replace(velocity=np.full(3, np.nan), force=np.full(3, np.nan))
        if f.kind == "inf":
            return obs._replace(force=np.full(3, np.inf))
        return obs._replace(force=obs.force + np.array([0.0, 0.0, f.magnitude]))  # spike, bias


def parse_fault(text: str) -> Fault:
    """``KIND[@START[:DURATION]]`` -> :class:`Fault`, e.g. ``spike@20:0.01``."""
    kind, _, when = text.partition("@")
    start, _, duration = when.partition(":")
    try:
        t0 = float(start) if start else 5.0
        dt = float(duration) if duration else None
    except ValueError:
        raise ConfigError(f"a fault is KIND[@START[:DURATION]] in seconds, got {text!r}") from None
    return Fault(kind.strip(), t0, dt)
