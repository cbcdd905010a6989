"""Learning a TaskModel from labelled demonstrations: the pipeline.

The DMP comes from the reference demonstration (the setpoints it sent when it recorded them, else
the impedance controller's equilibrium when the stiffness is known, else its positions), the stage
classifier and the failure detector from the samples of all of them.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_stiffness, check_positive
from tadmp._version import __version__
from tadmp.config import LEARN, LearnConfig, with_overrides
from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP
from tadmp.core.features import feature_set
from tadmp.core.orientation import CartesianDMP
from tadmp.core.recovery import check_strategy
from tadmp.core.signal import minimum_jerk, smooth_derivatives
from tadmp.core.stages import StageClassifier, check_phases, phases_that_fit
from tadmp.data.demonstration import Demonstration
from tadmp.errors import ConfigError, DataError, StiffnessWarning
from tadmp.model.features import detector_feature_set, detector_input, recording_features

if TYPE_CHECKING:
    from tadmp.model.record import TaskModel

__all__ = ["COMMAND_BLEND_S", "PRESS_FORCE_N", "PRESS_TIME_S", "SMOOTHING_S", "learn"]

FloatArray = NDArray[np.float64]


def _settings(config: LearnConfig | None, overrides: dict[str, Any]) -> LearnConfig:
    """``config`` (default :data:`~tadmp.config.LEARN`) with the keyword ``overrides``."""
    out: LearnConfig = with_overrides(LEARN if config is None else config, overrides, "learning",
                                      "reference, stiffness, measured_positions, recovery_params, "
                                      "features, detector_features")  # fmt: skip
    return out


SMOOTHING_S = 0.1
"""The window (s) over which the force of an equilibrium, and the setpoints a demonstration
sent, are smoothed before the DMP is fit (:func:`tadmp.core.signal.smooth_derivatives`): a
teleoperation's setpoints step at its own rate."""

COMMAND_BLEND_S = 2.0
"""A DMP learnt on the demonstration's setpoints starts at its measured start (a replay's first
setpoint is where the tool is) and takes up the demonstrated offset between setpoint and tool
over this long (s, minimum jerk) from the start."""

PRESS_FORCE_N = 2.0
PRESS_TIME_S = 1.0
"""A demonstration presses when ``|F|`` stays over PRESS_FORCE_N (N) for PRESS_TIME_S (s)."""


def _commanded(t: FloatArray, position: FloatArray, command: FloatArray) -> FloatArray:
    """The DMP's target (n, 3) (m) from a demonstration's setpoints ``command`` (n, 3): from its
    measured start ``position[0]``, blended into the setpoints over :data:`COMMAND_BLEND_S`
    (minimum jerk in the time ``t`` (n,), s from the start)."""
    taken_up = minimum_jerk(t / COMMAND_BLEND_S)[:, None]
    out: FloatArray = command - (1.0 - taken_up) * (command[0] - position[0])
    return out


def _warn_if_pressing(demo: Demonstration) -> None:
    """One :class:`StiffnessWarning` when ``demo`` pressed and no stiffness is known."""
    over = np.linalg.norm(demo.force, axis=1) > PRESS_FORCE_N
    edges = np.flatnonzero(np.diff(np.concatenate([[0], over.astype(np.int8), [0]])))
    first, last = edges[::2], edges[1::2] - 1  # each run of samples over the force
    longest = float(np.max(demo.t[last] - demo.t[first])) if first.size else 0.0
    if longest < PRESS_TIME_S:
        return
    peak = float(np.max(np.linalg.norm(demo.force, axis=1)))
    where = f"{demo.source}: " if demo.source else ""
    warnings.warn(
        f"{where}the demonstration presses (|F| over {PRESS_FORCE_N:g} N for {longest:.1f} s, up "
        f"to {peak:.1f} N) but the controller's stiffness is not known: the model replays the "
        "measured positions, which will not press as the demonstrator did (the stages in contact "
        "will be misread). Give the Cartesian controller's stiffness: tadmp train --stiffness "
        "KX,KY,KZ (N/m), TaskModel.learn(..., stiffness=...), or record it with the "
        "demonstration (tadmp ros2 record --stiffness); for a stiff, position-controlled robot, "
        "say so: --no-stiffness (measured_positions=True)",
        StiffnessWarning,
        stacklevel=4,  # the caller of TaskModel.learn
    )


def _check_together(demos: Sequence[Demonstration], ref: Demonstration) -> None:
    """Demonstrations learnt together: labelled, one stage list, one rate, and every stage in the
    reference (the others may skip one: a batch of real trials without a rotation, say)."""
    for d in demos:
        labels = d.require_labels()
        if d.stage_names != ref.stage_names:
            raise DataError(f"its stages {list(d.stage_names)} differ from the reference "
                            f"demonstration's {list(ref.stage_names)}", path=d.source)  # fmt: skip
        counts = np.bincount(labels, minlength=len(d.stage_names))
        empty = [d.stage_names[k] for k in range(len(counts)) if counts[k] < 2]
        if empty and d is ref:
            raise DataError(
                f"stage(s) {empty} have fewer than 2 labelled samples; every stage in "
                f"{list(d.stage_names)} needs samples to be learnt",
                path=d.source,
            )
        if abs(d.sample_period / ref.sample_period - 1.0) > 0.02:
            raise DataError(
                f"sampled at {1 / d.sample_period:.4g} Hz, the reference demonstration at "
                f"{1 / ref.sample_period:.4g} Hz: resample one (read_bag(..., rate_hz=...))",
                path=d.source,
            )


def _sustain_samples(sustained_s: float | None, force_margin: float | None, dt: float) -> int:
    """``sustained_s`` (s) as :class:`FailureDetector`'s ``sustain`` (samples); 0 without a margin
    (the distance alone then flags on ``persistence`` samples anyway) or when ``None``."""
    if sustained_s is None or force_margin is None:
        return 0
    check_positive(sustained_s, "sustained_s")
    return max(1, round(float(sustained_s) / dt))


def learn(
    cls: type[TaskModel],
    demo: Demonstration | Sequence[Demonstration],
    *,
    config: LearnConfig | None = None,
    reference: int = 0,
    stiffness: FloatArray | tuple[float, float, float] | None = None,
    measured_positions: bool = False,
    recovery_params: dict[str, Any] | None = None,
    features: str | Sequence[str] = "paper",
    detector_features: str | Sequence[str] = "force",
    **settings: Any,
) -> TaskModel:
    """Learn every part from one labelled demonstration, or from several.

    Parameters
    ----------
    demo : Demonstration or sequence of Demonstration
        Labelled recordings of the task with the same stage names and the same sample rate
        (within 2 %); the reference shows every stage. With several, the DMP comes from the
        ``reference`` one (a replay follows one demonstrated path; an average of time-aligned
        paths would smooth away the contact details each one has), the classifier is fitted
        on the samples of all of them (goal-relative features, each to its own goal), and
        the detector's per-stage force statistics and distance thresholds come from all of
        them, so that the variation between demonstrations is in the threshold.
    reference : int
        Index of the demonstration the DMP, the goal and the stage starts come from.
    stiffness : ndarray, shape (3,), optional
        Translational stiffness of the robot's Cartesian impedance controller (N/m). When
        given, the DMP learns the controller's equilibrium trajectory ``p - F / K`` instead of
        the measured positions, so that replaying it presses on the part as the demonstrator
        did (the force is smoothed over :data:`SMOOTHING_S` first, and so are setpoints).
        ``None``: the setpoints the recording sent (``demo.command``) when it carries them
        (what the demonstration sent the controller, without a model of the controller: a
        replay then sends the same, taking up the demonstrated offset from the tool over
        :data:`COMMAND_BLEND_S` from the start); else the recording's stiffness
        (``demo.stiffness``) when it carries one; else the measured positions (the paper), with
        a :class:`~tadmp.errors.StiffnessWarning` when the demonstration pressed (``|F|`` over
        :data:`PRESS_FORCE_N` for :data:`PRESS_TIME_S` or longer). To learn the
        measured positions instead, say so with ``measured_positions``.
    measured_positions : bool
        Learn the measured positions whatever the recording says, with no warning: for a stiff,
        position-controlled robot (its measured path is the commanded one), or the paper's way.
        Excludes ``stiffness``.
    persistence : int
        Consecutive samples over the threshold that make a failure (tadmp's default 10, 10 ms at
        1 kHz; 1 is the paper's rule). ``tadmp evaluate`` (section 5) measures the trade-off.
    force_margin : float or None
        A failure must also push harder than this many times the demonstration's largest
        ``|F|`` (tadmp's default 1.25; ``None``: the distance alone, as in the paper).
    sustained_s : float or None
        With the force margin: a distance over the threshold for this long (s) is a failure
        whatever ``|F|`` (:class:`FailureDetector`'s ``sustain``, in samples of the
        recording's rate; ``None``: off): a peg wedged in the hole's mouth stays abnormal under
        the margin.
    recovery_params : dict, optional
        Parameters of the recovery strategy (for the spiral, the default: :class:`SpiralSearch`).
    recovery_strategy : str
        The recovery strategy (:data:`tadmp.core.recovery.STRATEGIES`).
    features : str or sequence of str
        The stage classifier's features (:func:`tadmp.core.features.feature_set`):
        ``"paper"`` (eq. 4, the default), or with ``torque``, ``orientation`` (the error from
        each recording's last orientation) and ``angular_velocity`` (finite differences of
        the orientation), e.g. ``"paper+torque"`` or ``"all"``. Every recording must carry
        what they need, and the executor's observations too. A model with more than the
        paper's features runs the numpy reference tick, not the compiled one.
    detector_features : str or sequence of str
        What the failure detector judges, a feature set: ``"force"`` (the paper's eqs. 9-10)
        or ``"force+torque"`` (also ``("force", "torque")``: one distance on the wrench; the torque's noise floor is
        ``noise_floor_nm``, N m). A detector on the wrench needs the torque in every recording
        and observation, and runs the numpy tick.
    phases : int
        Gaussians per stage in the classifier, one per ``1/phases`` of the stage's duration
        (:class:`StageClassifier`; 1: the paper), or fewer when the labels are too short for
        them (every phase needs more samples than there are features; ``model.classifier.phases``
        says how many were fitted; tadmp's default 3).
    config : LearnConfig, optional
        The settings whole (default :data:`tadmp.config.LEARN`); each keyword of
        :class:`~tadmp.config.LearnConfig` overrides its field: ``n_basis``, ``alpha``,
        ``scaled_forcing`` go to :class:`DMP`; ``reg_param``, ``temporal_filter``, ``phases`` to
        :class:`StageClassifier`; ``n_sigma``, ``noise_floor_n``, ``noise_floor_nm``,
        ``min_sigma_d``, ``statistics``, ``persistence``, ``shrinkage``, ``transition_tolerant``,
        ``force_margin``, ``sustained_s``, ``held_out_statistics`` to :class:`FailureDetector`;
        ``recovery_strategy`` names the strategy.
    """
    cfg = _settings(config, settings)
    n_basis, alpha, scaled_forcing = cfg.n_basis, cfg.alpha, cfg.scaled_forcing
    reg_param, temporal_filter, phases = cfg.reg_param, cfg.temporal_filter, cfg.phases
    recovery_strategy = cfg.recovery_strategy
    check_strategy(recovery_strategy)
    blocks = feature_set(features)
    wrench = "torque" in detector_feature_set(detector_features)
    demos = [demo] if isinstance(demo, Demonstration) else list(demo)
    if not demos:
        raise DataError("no demonstration to learn from")
    if not 0 <= reference < len(demos):
        raise ConfigError(f"reference must index one of the {len(demos)} demonstrations, "
                          f"got {reference}")  # fmt: skip
    demo = demos[reference]
    _check_together(demos, demo)
    labels = demo.require_labels()
    target = demo.position
    t = demo.t - demo.t[0]
    learnt = "positions"
    if measured_positions:
        if stiffness is not None:
            raise ConfigError("measured_positions excludes a stiffness: learn one or the other")
    elif stiffness is None and demo.command is not None:
        sent = smooth_derivatives(demo.t, demo.command, SMOOTHING_S)[0]
        target, learnt = _commanded(t, demo.position, sent), "command"
    elif stiffness is None:
        stiffness = demo.stiffness
        if stiffness is None:
            _warn_if_pressing(demo)
    k = None if stiffness is None else as_stiffness(np.broadcast_to(stiffness, (3,)))
    if k is not None:
        force = smooth_derivatives(demo.t, demo.force, SMOOTHING_S)[0]
        target, learnt = demo.position - force / k, "equilibrium"
    # the DMP ends at the goal: its last target sample, shifted to the demo's goal if given
    goal = demo.goal + (target[-1] - demo.position[-1])
    orientation_dmp = None
    if demo.orientation is None:
        dmp = DMP(n_basis=n_basis, alpha=alpha, scaled_forcing=scaled_forcing)
        dmp.fit(t, target, goal=goal)
    else:  # one fit: the position DMP is the Cartesian DMP's first three dimensions
        orientation_dmp = CartesianDMP(n_basis=n_basis, alpha=alpha,
                                       scaled_forcing=scaled_forcing)  # fmt: skip
        orientation_dmp.fit(t, target, demo.orientation, goal=goal)
        dmp = orientation_dmp.position_dmp()
    X = np.vstack([recording_features(d, blocks) for d in demos])
    y = np.concatenate([d.require_labels() for d in demos])
    forces = np.vstack([detector_input(d, wrench) for d in demos])
    lengths = [d.n_samples for d in demos]
    clf = StageClassifier(reg_param=reg_param, temporal_filter=temporal_filter,
                          phases=phases_that_fit(y, check_phases(phases), lengths,
                                                 min_samples=X.shape[1] + 1))  # fmt: skip
    clf.fit(X, y, dt=demo.sample_period, n_recordings=len(demos), lengths=lengths)
    det = FailureDetector(
        n_sigma=cfg.n_sigma,
        noise_floor_n=cfg.noise_floor_n,
        min_sigma_d=cfg.min_sigma_d,
        statistics=cfg.statistics,
        persistence=cfg.persistence,
        shrinkage=cfg.shrinkage,
        transition_tolerant=cfg.transition_tolerant,
        force_margin=cfg.force_margin,
        noise_floor_nm=cfg.noise_floor_nm,
        sustain=_sustain_samples(cfg.sustained_s, cfg.force_margin, demo.sample_period),
        held_out="all" if cfg.held_out_statistics == "all" else "sustained",
    ).fit(forces, y, n_stages=len(demo.stage_names),
          groups=np.repeat(np.arange(len(demos)), lengths)
          if cfg.held_out_statistics != "none" else None)  # fmt: skip
    first = np.array([np.argmax(labels == k) for k in range(len(demo.stage_names))])
    model = cls(
        dmp=dmp,
        classifier=clf,
        detector=det,
        stage_names=demo.stage_names,
        goal=demo.goal.copy(),
        stage_starts=t[first],
        stage_start_positions=target[first],
        resume_stage="insertion" if "insertion" in demo.stage_names else None,
        recovery_strategy=recovery_strategy,
        recovery_params=dict(recovery_params or {}),
    )
    model.orientation_dmp = orientation_dmp
    model.features = blocks
    rmse = model.reproduction_rmse(target, t)
    model.info = {
        "n_samples": int(y.shape[0]),  # over every demonstration; the rest: the reference's
        "duration_s": demo.duration,
        "sample_period_s": demo.sample_period,
        "samples_per_stage": {name: int(np.sum(y == k)) for k, name in enumerate(demo.stage_names)},
        "reproduction_rmse_m": [float(v) for v in rmse],
        "thresholds": model.thresholds(),
        "stiffness": None if k is None else [float(v) for v in k],
        "dmp_learnt_on": learnt,
        "tadmp_version": __version__,
        "source": demo.source,
        "n_demonstrations": len(demos),
        "reference": reference,
        "sources": [d.source for d in demos],
    }
    if model.orientation_dmp is not None:
        model.info["orientation_rmse_deg"] = model.orientation_dmp.orientation_rmse_deg()
    return model
