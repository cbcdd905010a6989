"""The interface every recovery strategy implements.

A strategy takes over from the DMP when the detector flags a failure (the ``failure`` row of
:data:`tadmp.core.modes.TRANSITIONS`). It owns its parameters, its online state, its end reasons
and the evidence a failed search carries. The executor calls :meth:`RecoveryStrategy.start` once,
then :meth:`RecoveryStrategy.step` every tick until the step says ``done``: with the reason
``aligned`` the resume policy (:mod:`tadmp.core.recovery.resume`) restarts the DMP; any other
reason must be one of the strategy's :attr:`RecoveryStrategy.end_reasons`, each a row of the mode
table into ``aborted``.

A strategy runs in Python by default; that mode then ticks in Python, well within a 1 kHz budget.
One whose class sets ``compiled = True`` also has a step in the fused tick (:mod:`tadmp.core.tick`)
and provides :meth:`RecoveryStrategy.get_state` / :meth:`RecoveryStrategy.set_state` so that the
compiled step can carry its state on.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import check_positive
from tadmp.errors import NotFittedError, RecoveryFailed

__all__ = [
    "ALIGNED",
    "PressingSearch",
    "RecoveryStep",
    "RecoveryStrategy",
    "outside_travel",
    "press",
]

FloatArray = NDArray[np.float64]

ALIGNED = "aligned"
"""The end reason of a search that found the hole."""


class RecoveryStep(NamedTuple):
    """One tick of a search: the position setpoint (3,) (m), the reason once it ends, the yaw
    (rad) about the approach axis (+z) from the orientation at the search's start, and the tilt
    (rad): the rotation vector's components about world x and y from that orientation."""

    position: FloatArray
    done: bool
    reason: str | None
    yaw: float = 0.0
    tilt: tuple[float, float] = (0.0, 0.0)


def press(
    z_set: float, fz: float, target_n: float, gain: float, max_rate: float, dt: float
) -> float:
    """The z setpoint (m) after one tick of integral force control towards a contact force of
    ``target_n`` (N, ``F_z`` up): ``z_set -= gain (target_n - F_z) dt``, its rate bounded by
    ``max_rate`` (m/s)."""
    dz = -gain * (target_n - fz) * dt
    lim = max_rate * dt
    return z_set + min(max(dz, -lim), lim)


def outside_travel(
    position: FloatArray,
    center: FloatArray,
    z_start: float,
    dz_set: float,
    up_m: float,
    down_m: float,
    lateral_m: float,
) -> bool:
    """A search has left its travel bound: the z setpoint's travel ``dz_set`` (m) or the measured
    height's from ``z_start`` more than ``up_m`` up or ``down_m`` down, or the measured position
    (3,) more than ``lateral_m`` from ``center`` (3,) sideways."""
    dz = float(position[2]) - z_start
    dx, dy = float(position[0]) - center[0], float(position[1]) - center[1]
    return (max(dz_set, dz) > up_m or min(dz_set, dz) < -down_m
            or math.hypot(dx, dy) > lateral_m)  # fmt: skip


class RecoveryStrategy(ABC):
    """A search that realigns the part under contact; see the module docstring."""

    name: ClassVar[str]
    """Its name in model files and messages (``"spiral"``)."""
    end_reasons: ClassVar[tuple[str, ...]]
    """Reasons it can end with besides ``aligned``; each is a row of the mode table."""
    compiled: ClassVar[bool] = False
    """The fused tick has a compiled step of this strategy."""

    @abstractmethod
    def get_params(self) -> dict[str, Any]:
        """The constructor's keyword arguments (JSON-serialisable), as stored in a model file."""

    @abstractmethod
    def start(self, t: float, position: FloatArray, z_command: float) -> None:
        """Begin at time ``t`` (s) at the measured ``position`` (3,) (m); ``z_command`` is the
        last z setpoint sent, so that the setpoint continues without a jump."""

    @abstractmethod
    def step(
        self, t: float, position: FloatArray, force: FloatArray, torque: FloatArray | None = None
    ) -> RecoveryStep:
        """One tick: measured position (3,) (m), force (3,) (N) and torque about the TCP (3,)
        (N m; ``None`` when the sensor gives none) -> setpoint."""

    @abstractmethod
    def skip(self, seconds: float) -> None:
        """The streams stalled and the execution held for ``seconds`` (s): move the search's
        clock on by as much, so that its next step continues from where it held (its elapsed
        time and time budget count the search, not the stall)."""

    @property
    @abstractmethod
    def active(self) -> bool:
        """A search has started and not ended."""

    @property
    @abstractmethod
    def elapsed(self) -> float:
        """Search time so far (s)."""

    @property
    @abstractmethod
    def offset(self) -> FloatArray:
        """Lateral offset (2,) (m) from where the search started to where it found the hole."""

    @abstractmethod
    def evidence(self) -> dict[str, Any]:
        """What the search reached, for a failure's :class:`RecoveryFailed` (``radius_m``, the
        last force ``force_n``, ...)."""

    @abstractmethod
    def describe(self, reason: str) -> str:
        """The search's end in words, e.g. ``spiral search found the hole at r = 1.4 mm after
        8.1 s``."""

    def failure(self, reason: str) -> RecoveryFailed:
        """The typed error of a search that ended with ``reason``, carrying its evidence."""
        return RecoveryFailed(
            reason, strategy=self.name, duration_s=self.elapsed, **self.evidence()
        )

    def get_state(self) -> dict[str, Any]:
        """The online state (compiled strategies only)."""
        raise NotImplementedError(f"the {self.name} strategy has no compiled step")

    def set_state(self, state: dict[str, Any]) -> None:
        """Continue from a state :meth:`get_state` gave (compiled strategies only)."""
        raise NotImplementedError(f"the {self.name} strategy has no compiled step")


class PressingSearch(RecoveryStrategy):
    """The clock and the outcome of a search that presses on the part and waits for it to drop
    (the spiral, the rotational search): ``t0`` and ``_t_prev`` (s) are when it started and its
    last step, ``_cond_since`` when the forces last turned low (or ``None``), ``_offset`` (2,)
    (m) where it found the hole. A subclass sets them in ``start`` and ``step``."""

    _active: bool = False
    t0: float = 0.0
    _t_prev: float = 0.0
    _cond_since: float | None = None
    _offset: FloatArray
    z_start: float = 0.0

    def _set_pressing(
        self,
        contact_force_n: float,
        force_gain: float,
        max_z_rate: float,
        align_axial_n: float,
        align_lateral_n: float,
        align_hold_s: float,
        drop_m: float,
        force_limit_n: float,
        axial_bound_m: float,
        descent_bound_m: float,
    ) -> None:
        """Check and keep the parameters of the pressing, the alignment and the travel bound
        (see :class:`~tadmp.core.recovery.SpiralSearch`)."""
        self.contact_force_n = check_positive(contact_force_n, "contact_force_n")
        self.force_gain = check_positive(force_gain, "force_gain")
        self.max_z_rate = check_positive(max_z_rate, "max_z_rate")
        self.align_axial_n = check_positive(align_axial_n, "align_axial_n")
        self.align_lateral_n = check_positive(align_lateral_n, "align_lateral_n")
        self.align_hold_s = float(align_hold_s)
        self.drop_m = check_positive(drop_m, "drop_m")
        self.force_limit_n = check_positive(force_limit_n, "force_limit_n")
        self.axial_bound_m = check_positive(axial_bound_m, "axial_bound_m")
        self.descent_bound_m = check_positive(descent_bound_m, "descent_bound_m")

    def _tick(self, t: float, force: FloatArray) -> tuple[float, float, float, float, bool]:
        """The start of a step at ``t`` (s) under ``force`` (3,) (N): refused before
        ``start``; the time since the last step (s), the force's components (kept in
        ``last_force``), and whether ``|F|`` is over ``force_limit_n`` (the step then ends
        ``force_limit``)."""
        if not self._active:
            raise NotFittedError("call start() before step()")
        dt = max(float(t) - self._t_prev, 0.0)
        self._t_prev = float(t)
        fx, fy, fz = float(force[0]), float(force[1]), float(force[2])
        self.last_force = np.array([fx, fy, fz])
        return dt, fx, fy, fz, math.sqrt(fx * fx + fy * fy + fz * fz) > self.force_limit_n

    def _low_forces(self, t: float, fx: float, fy: float, fz: float) -> bool:
        """Whether the forces are low now (``|F_z| < align_axial_n`` and ``|F_xy| <
        align_lateral_n``: the part may be falling in); keeps when they turned low."""
        if abs(fz) < self.align_axial_n and math.hypot(fx, fy) < self.align_lateral_n:
            if self._cond_since is None:
                self._cond_since = float(t)
            return True
        self._cond_since = None
        return False

    def _dropped_in(self, t: float, position: FloatArray) -> bool:
        """Alignment: the forces have stayed low for ``align_hold_s`` and the tool is ``drop_m``
        below the height where the search started."""
        return (self._cond_since is not None and t - self._cond_since >= self.align_hold_s
                and float(position[2]) < self.z_start - self.drop_m)  # fmt: skip

    def skip(self, seconds: float) -> None:
        """Move the search's clock on by ``seconds`` (s) of a stall (see the base class)."""
        self.t0 += seconds
        self._t_prev += seconds
        if self._cond_since is not None:
            self._cond_since += seconds

    @property
    def active(self) -> bool:
        """A search has started and not ended."""
        return self._active

    @property
    def elapsed(self) -> float:
        """Search time so far (s)."""
        return self._t_prev - self.t0

    @property
    def offset(self) -> FloatArray:
        """Lateral offset (2,) (m) of the hole from where the search started, once ``aligned``."""
        return self._offset
