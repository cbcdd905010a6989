"""Which recovery strategy a failure runs, and the strategies of one execution."""

from __future__ import annotations

from typing import TYPE_CHECKING

from tadmp.core.recovery import (
    STRATEGIES,
    RecoveryStrategy,
    RotationalSearch,
    TiltSearch,
    make_strategy,
)
from tadmp.errors import ConfigError

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["RULES", "Recovery"]

RULES = ("auto", "model")
"""The rules besides a strategy's name: ``auto`` (the tilt search for a wedged part, else the
rotational search when the failure's observation carries a finite torque, else the model's
strategy) and ``model`` (always the model's)."""


class Recovery:
    """The recovery strategies of one execution (their own copies) and the rule between them.

    Parameters
    ----------
    model : TaskModel
    rule : str
        ``"auto"``, ``"model"`` or a name of :data:`~tadmp.core.recovery.STRATEGIES`.
    force_limit_n : float
        The executor's force limit: every strategy's, unless its parameters set one.
    params : dict, optional
        Parameters of the model's strategy over the model's.
    rotational : dict, optional
        Parameters of the rotational search over the model's ``rotational_params``.
    tilt : dict, optional
        Parameters of the tilt search (:class:`~tadmp.core.recovery.TiltSearch`) over its
        defaults.
    """

    def __init__(
        self,
        model: TaskModel,
        rule: str,
        force_limit_n: float,
        params: dict[str, object] | None = None,
        rotational: dict[str, object] | None = None,
        tilt: dict[str, object] | None = None,
    ) -> None:
        if rule not in (*RULES, *STRATEGIES):
            raise ConfigError(f"unknown recovery strategy {rule!r}; choose 'auto', 'model' "
                              f"or one of {sorted(STRATEGIES)}")  # fmt: skip
        self.rule = rule
        self._model_strategy = model.recovery_strategy
        own = {**model.recovery_params, **(params or {})}
        own.setdefault("force_limit_n", force_limit_n)
        # the model's strategy, and the rotational search that 'auto' may choose at a failure
        self._strategies = {model.recovery_strategy: make_strategy(model.recovery_strategy, own)}
        rot = {"force_limit_n": force_limit_n, **model.rotational_params, **(rotational or {})}
        if model.recovery_strategy == RotationalSearch.name:
            rot = {**own, **(rotational or {})}
        self._strategies[RotationalSearch.name] = make_strategy(RotationalSearch.name, rot)
        if model.recovery_strategy != TiltSearch.name:
            self._strategies[TiltSearch.name] = make_strategy(
                TiltSearch.name, {"force_limit_n": force_limit_n, **(tilt or {})}
            )
        if rule not in RULES and rule not in self._strategies:
            self._strategies[rule] = make_strategy(rule, {"force_limit_n": force_limit_n})
        self.strategy: RecoveryStrategy = self._strategies[
            model.recovery_strategy if rule in RULES else rule
        ]
        """The strategy that runs (or would run) the search."""

    @property
    def frees_wedges(self) -> bool:
        """The rule runs the tilt search for a wedged part (``auto``, or the tilt search named)."""
        return self.rule in ("auto", TiltSearch.name)

    def choose(self, has_torque: bool, wedged: bool = False) -> RecoveryStrategy:
        """The strategy of a failure now (it becomes :attr:`strategy`): with ``auto``, the tilt
        search for a wedged part, else the rotational search when the failure's observation has
        a finite torque."""
        rule = self.rule
        if rule == "auto":
            rule = TiltSearch.name if wedged else RotationalSearch.name if has_torque else "model"
        if rule == "model":
            rule = self._model_strategy
        self.strategy = self._strategies[rule]
        return self.strategy
