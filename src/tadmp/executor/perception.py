"""Perception: from one observation to the stage posterior, the force distance and the verdict.

Features ``u = [p - p_g, F, v]`` (goal-relative position, force, velocity relative to the moving
goal frame; the model's extra blocks after them), the QDA posterior (paper eq. 8, or its
left-to-right filter), and the Mahalanobis distance of the force under the sensed stage's
Gaussian against its threshold (eqs. 9-10) with the detector's persistence and margin.
"""

from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from tadmp.core.features import orientation_error
from tadmp.core.sequence import StageSequencer
from tadmp.errors import ConfigError, DataError
from tadmp.types import Observation

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["Percept", "Perception"]

FloatArray = NDArray[np.float64]


class Percept(NamedTuple):
    """What perception made of one observation."""

    posterior: FloatArray
    """P(stage | u), shape (n_stages,)."""
    stage: int
    """The sensed stage's index: the most probable one, once it has held
    (:class:`tadmp.core.sequence.StageSequencer`)."""
    distance: float
    """Mahalanobis distance of the force (eq. 9) under the judged stage's Gaussian."""
    threshold: float
    """That stage's threshold ``mu_d + n_sigma sigma_d`` (eq. 10)."""
    failure: bool
    """The detector's verdict, with its persistence and force margin."""
    force_norm: float
    """``|F|`` (N)."""


class Perception:
    """The stage classifier and failure detector of one execution (private copies of the
    model's, so the online state of one execution never leaks into another).

    Parameters
    ----------
    model : TaskModel
    goal_orientation : ndarray, shape (4,), optional
        This execution's goal orientation (x, y, z, w): the reference of an orientation feature
        block; the model's learnt one when not given.
    sequencer : StageSequencer, optional
        How the most probable stage becomes the sensed one; none: per sample (the paper).
    """

    def __init__(
        self,
        model: TaskModel,
        goal_orientation: FloatArray | None = None,
        sequencer: StageSequencer | None = None,
    ) -> None:
        self.sequencer = sequencer or StageSequencer()
        self.classifier = copy.copy(model.classifier)
        self.detector = copy.copy(model.detector)
        self.stage_names = model.stage_names
        self.features = tuple(model.features)
        self.extra = tuple(model.features[3:])
        """Feature blocks beyond the paper's (torque, orientation, angular velocity)."""
        self.wrench = bool(model.detector.wrench)
        """The detector judges force and torque together."""
        self.needs = tuple(b for b in ("torque", "orientation", "angular_velocity")
                           if b in self.extra or (b == "torque" and self.wrench))  # fmt: skip
        """The optional observation fields every observation must carry, finite."""
        self._q_goal = np.array([0.0, 0.0, 0.0, 1.0])
        if "orientation" in model.features:
            if model.orientation_dmp is None:
                raise ConfigError("the model's features use the orientation but it has no "
                                  "orientation part (no goal orientation)")  # fmt: skip
            q_goal = model.orientation_dmp.goal_orientation_
            self._q_goal = q_goal if goal_orientation is None else goal_orientation

    @property
    def compilable(self) -> bool:
        """The fused tick can do this perception: the paper's features, a force detector."""
        return not self.extra and not self.wrench

    def reset(self) -> None:
        """A new execution: forget the filter's belief, the sequencer's stage and the detector's
        runs."""
        self.classifier.reset()
        self.sequencer.reset()
        self.detector.reset()

    def check_first(self, obs: Observation) -> None:
        """The first observation carries every field the features and the detector need
        (``DataError`` naming the missing one)."""
        for block in self.needs:
            if getattr(obs, block) is not None:
                continue
            who = (f"the model's stage features {list(self.features)} need"
                   if block in self.extra else "the model's failure detector judges force and "
                   "torque: it needs")  # fmt: skip
            raise DataError(f"{who} the {block.replace('_', ' ')} in every observation "
                            f"(Observation.{block}); the first one has none")  # fmt: skip

    def has_what_it_needs(self, obs: Observation) -> bool:
        """Every field of :attr:`needs` is there and finite."""
        return all(getattr(obs, b) is not None and bool(np.isfinite(getattr(obs, b)).all())
                   for b in self.needs)  # fmt: skip

    def perceive(
        self,
        obs: Observation,
        dt: float,
        goal: FloatArray,
        frame_rate: FloatArray,
        deep: bool = False,
    ) -> Percept:
        """Posterior (eq. 8), distance and verdict (eqs. 9-10) of a valid observation, ``dt``
        (s) after the last; ``goal`` (P,) is the features' goal (m, world frame) and
        ``frame_rate`` (P,) the moving goal frame's velocity (m/s). ``deep``: the tool is deep in
        the hole (:meth:`tadmp.executor.contact.ContactWatch.deep`): the detector judges the
        force under the last stage alone, whatever the sensed stage."""
        p, v, f = obs.position, obs.velocity, obs.force
        u = np.concatenate((p - goal, f, v - frame_rate))
        if self.extra:
            u = np.concatenate((u, *self._extra_features(obs)))
        post = self.classifier.update(u, dt)
        k = self.sequencer.update(int(np.argmax(post)))
        judged = len(self.stage_names) - 1 if deep else k
        if self.wrench:  # the detector judges force and torque together (checked finite)
            w = np.concatenate((f, np.asarray(obs.torque)))  # joined to the float force
            d, thr, failure = self.detector.update(w, judged, deep)
        else:
            d, thr, failure = self.detector.update(f, judged, deep)
        return Percept(post, k, d, thr, failure, math.sqrt(float(f @ f)))

    def _extra_features(self, obs: Observation) -> list[FloatArray]:
        """The blocks of the model's features beyond the paper's, from ``obs`` (checked finite:
        tadmp.core.features: torque, orientation error from the goal's, angular velocity)."""
        out = []
        for block in self.extra:
            if block == "torque":
                out.append(np.asarray(obs.torque))  # joined to the float features: no dtype
            elif block == "orientation":
                out.append(orientation_error(np.asarray(obs.orientation), self._q_goal))
            else:
                out.append(np.asarray(obs.angular_velocity))
        return out

    # ------------------------------------------------------------ the fused tick's slots
    def compiled_constants(self) -> dict[str, float | FloatArray]:
        """The classifier's, the sequencer's and the detector's constants, by the fused layout's
        names."""
        return {**self.classifier.compiled_constants(), **self.sequencer.compiled_constants(),
                **self.detector.compiled_constants()}  # fmt: skip

    def packed_state(self) -> dict[str, float | FloatArray]:
        """The online state, by the fused layout's names (``belief``, ``seq_stage``,
        ``seq_candidate``, ``seq_count``, ``count``, ``count_long``)."""
        return {**self.classifier.get_online_state(), **self.sequencer.get_online_state(),
                **self.detector.get_online_state()}  # fmt: skip

    def unpack_state(self, state: dict[str, Any]) -> None:
        """Continue from the state the fused tick reached (the names of :meth:`packed_state`)."""
        self.classifier.set_online_state({"belief": np.asarray(state["belief"])})
        self.sequencer.set_online_state(state)
        self.detector.set_online_state(
            {"count": float(state["count"]), "count_long": float(state["count_long"])}
        )
