"""The online loop: :class:`Executor`, a facade over parts that own their state.

The messages it speaks (:class:`~tadmp.types.Observation`, :class:`~tadmp.types.Command`,
:class:`~tadmp.types.ExecutorStatus`) live in :mod:`tadmp.types`; they are re-exported here.
"""

from tadmp.core.modes import ABORT_REASONS
from tadmp.executor.loop import Executor
from tadmp.types import Command, ExecutorStatus, Observation

__all__ = ["ABORT_REASONS", "Command", "Executor", "ExecutorStatus", "Observation"]
