"""The fused steady tick's packed vectors: built from the parts' constants and state, by name.

While an execution follows its DMP or runs a compiled recovery strategy, each tick is one
compiled call (:func:`tadmp.core.tick.steady_tick`) on three packed vectors whose layout is
declared once in :mod:`tadmp.core.tick`. Each part of the executor gives its constants and its
online state by the layout's names and takes its state back by the same names; this module only
moves values between those names and the vectors, so a new online variable is declared in the
layout and in the part that owns it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp.core.recovery import RecoveryStrategy

__all__ = ["FusedTick"]

FloatArray = NDArray[np.float64]


class FusedTick:
    """The packed vectors of one execution and its compiled tick.

    Parameters
    ----------
    dims : dict
        The layout's dimensions: ``K`` stages, ``Q`` classifier classes, ``N`` basis functions,
        ``n`` features, ``P`` position and ``F`` force axes.
    constants : mapping
        Every constant of ``C`` by its layout name (a recovery strategy's under
        :data:`tadmp.core.tick.SPIRAL`, through :meth:`strategy_constants`).
    log_columns : mapping
        Where each column of the execution log starts in a row (``ExecutionLog.columns``): the
        tick writes the rows by them.
    row_width : int
        The width of a log row.
    """

    def __init__(
        self,
        dims: Mapping[str, int],
        constants: Mapping[str, Any],
        log_columns: Mapping[str, slice],
        row_width: int,
    ) -> None:
        from tadmp.core import tick

        starts = {name: log_columns[name].start for name in tick.LOG_COLUMNS}
        tick.warm_up(starts, row_width)  # compiles every kernel the tick calls (or the cache's)
        self._tick = tick
        P = tick.LAYOUT.build(**dims, **{"col." + name: at for name, at in starts.items()})
        C = P.zeros("C")
        for name, value in constants.items():
            C[P.slice("C", name)] = np.ravel(value)
        self._P, self.C, self.at = P, C, P.at
        self.S = P.zeros("S")
        self.cmd = self.S[P.slice("S", "cmd")]
        """The packed command (P,): a view into S."""
        self.vel = self.S[P.slice("S", "vel")]
        """The packed commanded velocity (P,): a view into S."""
        self.time_at = P.slice("S", "time").start
        self.dt_at = P.slice("S", "dt").start
        self.tick: Callable[..., int] = partial(tick.steady_tick, C, P.at, self.S)
        """``tick(p, v, f, t, row)``: one steady tick (see :func:`tadmp.core.tick.steady_tick`)."""
        self._state_names = tick.LAYOUT.vectors["S"].names("state")
        self._output_names = tick.LAYOUT.vectors["S"].names("output")
        self._scalars = frozenset(tick.LAYOUT.vectors["S"].scalars)

    @staticmethod
    def strategy_constants(strategy: RecoveryStrategy) -> dict[str, float]:
        """A compiled strategy's parameters under the layout's names."""
        from tadmp.core import tick

        if not strategy.compiled:
            return {}
        return {tick.SPIRAL + name: float(value == "constant_speed") if name == "pattern" else value
                for name, value in strategy.get_params().items()}  # fmt: skip

    def pack(self, values: Mapping[str, Any], strategy: RecoveryStrategy | None = None) -> None:
        """Write the online state and the inputs (by name) into S, and while searching the
        strategy's state."""
        P, S = self._P, self.S
        for name, value in values.items():
            S[P.slice("S", name)] = value
        if strategy is not None:
            for name, value in strategy.get_state().items():
                S[P.slice("S", self._tick.SPIRAL + name)] = math.nan if value is None else value

    def get(self, name: str) -> FloatArray:
        """A copy of the entry ``name`` of S."""
        return self.S[self._P.slice("S", name)].copy()

    def scalar(self, name: str) -> float:
        return float(self.S[self._P.slice("S", name)][0])

    def state(self) -> dict[str, Any]:
        """Every "state" and "output" entry of S, by name (scalars as floats, blocks copied)."""
        return {name: self.scalar(name) if name in self._scalars else self.get(name)
                for name in (*self._state_names, *self._output_names)}  # fmt: skip

    def strategy_state(self) -> dict[str, Any]:
        """The compiled strategy's state as :meth:`RecoveryStrategy.set_state` takes it."""
        tick = self._tick
        state: dict[str, Any] = {name: self.scalar(tick.SPIRAL + name)
                                 for name in tick.SPIRAL_SCALARS}  # fmt: skip
        state.update((name, self.get(tick.SPIRAL + name)) for name in tick.SPIRAL_BLOCKS)
        if math.isnan(state["cond_since"]):
            state["cond_since"] = None
        return state
