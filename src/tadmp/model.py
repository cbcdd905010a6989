"""TaskModel: everything learnt from one demonstration, and its file format.

The model file is an NPZ archive (numeric arrays only, read with ``allow_pickle=False``) holding a
JSON metadata record (``__meta__``, UTF-8 bytes) with the format name, the schema version, every
parameter, the stage names and a SHA-256 of each array. Loading checks all of it: a file from a
newer schema, a truncated or tampered file, or one carrying a pickle raises :class:`ModelFileError`;
loading can never execute code. Files are written atomically.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import warnings
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tadmp._files import atomic_write
from tadmp._validation import as_stiffness, check_positive
from tadmp._version import __version__
from tadmp.config import LEARN
from tadmp.core.anomaly import FailureDetector
from tadmp.core.dmp import DMP
from tadmp.core.features import PAPER, angular_velocity, feature_set, stage_features
from tadmp.core.orientation import CartesianDMP
from tadmp.core.recovery import check_strategy, make_strategy
from tadmp.core.signal import smooth_derivatives
from tadmp.core.stages import StageClassifier, check_phases, phases_that_fit
from tadmp.data.demonstration import Demonstration
from tadmp.errors import ConfigError, DataError, ModelFileError, StiffnessWarning, TadmpError

__all__ = [
    "DETECTOR_FEATURES",
    "FORMAT_NAME",
    "PRESS_FORCE_N",
    "PRESS_TIME_S",
    "SCHEMA_VERSION",
    "START_FORCE_FLOOR_N",
    "TaskModel",
    "detector_input",
    "recording_features",
]  # fmt: skip

FloatArray = NDArray[np.float64]

FORMAT_NAME = "tadmp-model"
SCHEMA_VERSION = 6
"""6: the rotational search's own parameters (``params.recovery.rotational``, what ``auto`` runs
at a failure with a torque; ``tadmp tune`` writes them), written only when they are set; 5: stage
phases (``params.classifier.phases``, several Gaussians per stage; the classifier's
arrays hold a row per phase) and the detector's ``sustain``, written only with more than one phase
or a sustain; 4: the stage classifier's
feature set (``params.features``, block names of :mod:`tadmp.core.features`), written only when it
is not the paper's (a one-phase model with the paper's features is still written as schema 3);
3: an optional orientation part
(``params.orientation``, arrays ``orientation.*``: a :class:`~tadmp.core.orientation.CartesianDMP`);
2: the recovery strategy is named (``params.recovery``: strategy, params); 1 stored the spiral's
parameters as ``params.spiral`` and loads as the spiral strategy with them. Files of schema 1 to 3
load as they were written."""


PRESS_FORCE_N = 2.0
PRESS_TIME_S = 1.0
"""A demonstration presses when ``|F|`` stays over PRESS_FORCE_N (N) for PRESS_TIME_S (s)."""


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
        stacklevel=3,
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


def _sha256(arr: np.ndarray) -> str:
    a = np.ascontiguousarray(arr)
    h = hashlib.sha256()
    h.update(str(a.dtype).encode())
    h.update(str(a.shape).encode())
    h.update(a.tobytes())
    return h.hexdigest()


DETECTOR_FEATURES = ("force", "force+torque")
"""What the failure detector can judge: the force (the paper), or the wrench."""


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
    g = demo.p_goal if goal is None else goal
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
        demo.position, demo.force, demo.v, g, features=features, torque=demo.torque,
        orientation=q, goal_orientation=None if q is None else q[-1],
        angular_velocity=None if q is None or "angular_velocity" not in features
        else angular_velocity(demo.t, q),
    )  # fmt: skip


def _sustain_samples(sustained_s: float | None, force_margin: float | None, dt: float) -> int:
    """``sustained_s`` (s) as :class:`FailureDetector`'s ``sustain`` (samples); 0 without a margin
    (the distance alone then flags on ``persistence`` samples anyway) or when ``None``."""
    if sustained_s is None or force_margin is None:
        return 0
    check_positive(sustained_s, "sustained_s")
    return max(1, round(float(sustained_s) / dt))


START_FORCE_FLOOR_N = 3.0
"""Forces at the start up to this magnitude (N) always pass :meth:`TaskModel.free_space_check`."""


@dataclass
class TaskModel:
    """A DMP per axis, a stage classifier, a failure detector and the recovery parameters.

    Build one with :meth:`learn`; store it with :meth:`save` and :meth:`load`.

    Attributes
    ----------
    dmp : DMP
        Fitted on the demonstration's positions (or the impedance equilibrium, see ``learn``).
    classifier : StageClassifier
    detector : FailureDetector
    stage_names : tuple of str
    goal : ndarray, shape (3,)
        The demonstration's goal (m).
    stage_starts : ndarray, shape (n_stages,)
        When each stage starts in the demonstration (s from its start).
    stage_start_positions : ndarray, shape (n_stages, 3)
        The DMP's demonstrated position at each stage start (m); stored for the user, the
        executor does not read it.
    resume_stage : str or None
        Stage the DMP resumes at after a successful search: ``insertion`` when the model has it;
        ``None`` resumes at the stage after the one where the failure was detected (see
        :class:`tadmp.core.recovery.ResumePolicy`).
    recovery_strategy : str
        Name of the recovery strategy (a key of :data:`tadmp.core.recovery.STRATEGIES`).
    recovery_params : dict
        Its keyword arguments (for the spiral: :class:`tadmp.core.recovery.SpiralSearch`).
    rotational_params : dict
        Keyword arguments of the rotational search (:class:`tadmp.core.recovery.RotationalSearch`)
        that the executor's ``auto`` rule runs at a failure with a torque, when the model's own
        strategy is another (``tadmp tune`` writes them); empty: its defaults. Schema 6.
    info : dict
        Facts about the training (samples per stage, reproduction RMSE, thresholds, versions).
    orientation_dmp : CartesianDMP or None
        With a reference demonstration that has orientation: position and orientation on one phase
        (:class:`tadmp.core.orientation.CartesianDMP`), fitted on the same positions as ``dmp``.
        Stored in the model file (schema 3); the executor follows it.
    features : tuple of str
        The stage classifier's feature blocks (:func:`tadmp.core.features.feature_set`): the
        paper's ``("position", "force", "velocity")`` unless learnt with more.
    """

    dmp: DMP
    classifier: StageClassifier
    detector: FailureDetector
    stage_names: tuple[str, ...]
    goal: FloatArray
    stage_starts: FloatArray
    stage_start_positions: FloatArray
    resume_stage: str | None = None
    recovery_strategy: str = "spiral"
    recovery_params: dict[str, Any] = field(default_factory=dict)
    rotational_params: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    orientation_dmp: CartesianDMP | None = None
    features: tuple[str, ...] = PAPER

    # ---------------------------------------------------------------- learn
    @classmethod
    def learn(
        cls,
        demo: Demonstration | Sequence[Demonstration],
        *,
        reference: int = 0,
        n_basis: int = LEARN.n_basis,
        alpha: float = LEARN.alpha,
        scaled_forcing: bool = LEARN.scaled_forcing,
        stiffness: FloatArray | tuple[float, float, float] | None = None,
        reg_param: float = LEARN.reg_param,
        temporal_filter: bool = LEARN.temporal_filter,
        phases: int = LEARN.phases,
        n_sigma: float = LEARN.n_sigma,
        noise_floor_n: float = LEARN.noise_floor_n,
        min_sigma_d: float = LEARN.min_sigma_d,
        statistics: str = LEARN.statistics,
        persistence: int = LEARN.persistence,
        shrinkage: float = LEARN.shrinkage,
        transition_tolerant: bool = LEARN.transition_tolerant,
        force_margin: float | None = LEARN.force_margin,
        sustained_s: float | None = LEARN.sustained_s,
        held_out_statistics: bool = LEARN.held_out_statistics,
        spiral: dict[str, Any] | None = None,
        recovery_strategy: str = LEARN.recovery_strategy,
        measured_positions: bool = False,
        features: str | Sequence[str] = "paper",
        detector_features: str = "force",
        noise_floor_nm: float = LEARN.noise_floor_nm,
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
            did (the force is smoothed over 0.1 s first). ``None``: the recording's
            (``demo.stiffness``) when it carries one, else the measured positions (the paper),
            with a :class:`~tadmp.errors.StiffnessWarning` when the demonstration pressed
            (``|F|`` over :data:`PRESS_FORCE_N` for :data:`PRESS_TIME_S` or longer). To learn the
            measured positions instead, say so with ``measured_positions``.
        measured_positions : bool
            Learn the measured positions whatever the recording says, with no warning: for a stiff,
            position-controlled robot (its measured path is the commanded one), or the paper's way.
            Excludes ``stiffness``.
        persistence : int
            Consecutive samples over the threshold that make a failure. The default 10 (10 ms at
            1 kHz) is tadmp's; 1 is the paper's rule. ``tadmp evaluate`` (section 5) measures the
            trade-off: false alarms on nominal runs against detections of jams and their latency.
        force_margin : float or None
            A failure must also push harder than this many times the demonstration's largest
            ``|F|`` (tadmp's default 1.25; ``None``: the distance alone, as in the paper). On the
            real HIRO trials it removes the false alarms on successes (5/5 -> 0/5) and flags both
            failures; in simulation every jam is still flagged (``tadmp evaluate``, section 5).
        sustained_s : float or None
            With the force margin: a distance over the threshold for this long (s) is a failure
            whatever ``|F|`` (:class:`FailureDetector`'s ``sustain``, in samples of the
            recording's rate; ``None``: off). tadmp's default 2 s: in simulation a peg wedged in
            the hole's mouth, 3 mm off, stays abnormal for 5-7 s at 4 N, under the margin; on the
            real HIRO successes the distance stays over the threshold for 1.4 s at most.
        spiral : dict, optional
            Parameters of the recovery strategy (named so for the spiral, the default).
        recovery_strategy : str
            The recovery strategy (:data:`tadmp.core.recovery.STRATEGIES`).
        features : str or sequence of str
            The stage classifier's features (:func:`tadmp.core.features.feature_set`):
            ``"paper"`` (eq. 4, the default: it measures as well as the others,
            ``benchmarks/feature_sets.py``), or with ``torque``, ``orientation`` (the error from
            each recording's last orientation) and ``angular_velocity`` (finite differences of
            the orientation), e.g. ``"paper+torque"`` or ``"all"``. Every recording must carry
            what they need, and the executor's observations too. A model with more than the
            paper's features runs the numpy reference tick (about 60-90 us), not the compiled one.
        detector_features : str
            What the failure detector judges: ``"force"`` (the paper's eqs. 9-10) or
            ``"force+torque"`` (one distance on the wrench; the torque's noise floor is
            ``noise_floor_nm``, N m). Measured on HIRO (``benchmarks/feature_sets.py``): the torque
            changes neither the false alarms nor the detections. A detector on the wrench needs the
            torque in every recording and observation, and runs the numpy tick.
        phases : int
            Gaussians per stage in the classifier, one per ``1/phases`` of the stage's duration
            (:class:`StageClassifier`; 1: the paper), or fewer when the labels are too short for
            them (every phase needs more samples than there are features; ``model.classifier.phases``
            says how many were fitted). tadmp's default 3: a model from three
            simulated demonstrations classifies a fourth at 99 % instead of 89 %
            (``benchmarks/several_demos.py``).
        Other parameters go to :class:`DMP`, :class:`StageClassifier` and :class:`FailureDetector`.
        """
        check_strategy(recovery_strategy)
        blocks = feature_set(features)
        if detector_features not in DETECTOR_FEATURES:
            raise ConfigError(f"detector_features must be one of {list(DETECTOR_FEATURES)}, got "
                              f"{detector_features!r}")  # fmt: skip
        wrench = detector_features == "force+torque"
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
        if measured_positions:
            if stiffness is not None:
                raise ConfigError("measured_positions excludes a stiffness: learn one or the other")
        elif stiffness is None:
            stiffness = demo.stiffness
            if stiffness is None:
                _warn_if_pressing(demo)
        k = None if stiffness is None else as_stiffness(np.broadcast_to(stiffness, (3,)))
        if k is not None:
            force = smooth_derivatives(demo.t, demo.force, 0.1)[0]
            target = demo.position - force / k
        t = demo.t - demo.t[0]
        # the DMP ends at the goal: its last target sample, shifted to the demo's goal if given
        goal = demo.p_goal + (target[-1] - demo.position[-1])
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
            n_sigma=n_sigma,
            noise_floor_n=noise_floor_n,
            min_sigma_d=min_sigma_d,
            statistics=statistics,
            persistence=persistence,
            shrinkage=shrinkage,
            transition_tolerant=transition_tolerant,
            force_margin=force_margin,
            noise_floor_nm=noise_floor_nm,
            sustain=_sustain_samples(sustained_s, force_margin, demo.sample_period),
        ).fit(forces, y, n_stages=len(demo.stage_names),
              groups=np.repeat(np.arange(len(demos)), lengths) if held_out_statistics else None)  # fmt: skip
        first = np.array([np.argmax(labels == k) for k in range(len(demo.stage_names))])
        model = cls(
            dmp=dmp,
            classifier=clf,
            detector=det,
            stage_names=demo.stage_names,
            goal=demo.p_goal.copy(),
            stage_starts=t[first],
            stage_start_positions=target[first],
            resume_stage="insertion" if "insertion" in demo.stage_names else None,
            recovery_strategy=recovery_strategy,
            recovery_params=dict(spiral or {}),
        )
        model.orientation_dmp = orientation_dmp
        model.features = blocks
        rmse = model.reproduction_rmse(target, t)
        model.info = {
            "n_samples": int(y.shape[0]),  # over every demonstration; the rest: the reference's
            "duration_s": demo.duration,
            "sample_period_s": demo.sample_period,
            "samples_per_stage": {
                name: int(np.sum(y == k)) for k, name in enumerate(demo.stage_names)
            },
            "reproduction_rmse_m": [float(v) for v in rmse],
            "thresholds": model.thresholds(),
            "stiffness": None if k is None else [float(v) for v in k],
            "tadmp_version": __version__,
            "source": demo.source,
            "n_demonstrations": len(demos),
            "reference": reference,
            "sources": [d.source for d in demos],
        }
        if model.orientation_dmp is not None:
            model.info["orientation_rmse_deg"] = model.orientation_dmp.orientation_rmse_deg()
        return model

    def features_of(self, demo: Demonstration, goal: FloatArray | None = None) -> FloatArray:
        """The classifier's features (n, d) of a recording, relative to ``goal`` (3,) (m; the
        recording's own by default) and its last orientation."""
        return recording_features(demo, self.features, goal)

    def reproduction_rmse(self, target: FloatArray, t: FloatArray) -> FloatArray:
        """Per-axis RMSE (m) of the open-loop rollout against ``target`` (n, 3) at times ``t``."""
        roll = self.dmp.rollout(start=target[0], goal=self.dmp.goal_)
        pos = np.column_stack(
            [np.interp(t, roll.t, roll.position[:, j]) for j in range(target.shape[1])]
        )
        return np.sqrt(np.mean((pos - target) ** 2, axis=0))

    @property
    def position_dim(self) -> int:
        """Position axes of the DMP, the observations and the commands (3: x, y, z)."""
        return int(self.dmp.n_dims_)

    @property
    def force_dim(self) -> int:
        """Force axes of the observations and the log (3); a detector on the wrench reads the
        torque's 3 besides."""
        return int(self.detector.means_.shape[1]) - (3 if self.detector.wrench else 0)

    @property
    def detector_features(self) -> str:
        """What the failure detector judges: ``"force"`` or ``"force+torque"``."""
        return "force+torque" if self.detector.wrench else "force"

    def detector_input_of(self, demo: Demonstration) -> FloatArray:
        """What this model's detector reads of a recording: force (n, 3) or wrench (n, 6)."""
        return detector_input(demo, self.detector.wrench)

    def free_space_check(self, force: FloatArray, torque: FloatArray | None = None) -> str | None:
        """Why not to start with this ``force`` (F,) (N, world frame, tared) read while the robot
        stands at the start in free space, or ``None`` if it is like the demonstration's.

        The rule is the detector's test (eqs. 9-10) in the first stage, for a force of more than
        :data:`START_FORCE_FLOOR_N`: a start whose force is already a failure there (a sensor not
        tared, a wrong frame, the tool's weight, a contact) would be flagged at once and misread
        by the classifier. Below the floor lie the residuals of a real sensor some time after its
        tare.
        """
        f = np.asarray(force, dtype=np.float64)
        w = f
        if self.detector.wrench:  # without a torque reading: the demonstration's mean torque
            tq = self.detector.means_[0, 3:] if torque is None else np.asarray(torque, dtype=float)
            w = np.concatenate([f, tq])
        d = float(self.detector.distance(w[None, :], 0)[0])
        thr = float(self.detector.threshold(0))
        if not np.isfinite(d):
            return "the wrench is not finite: check the sensor"
        if d <= thr or float(np.linalg.norm(f)) <= START_FORCE_FLOOR_N:
            return None
        seen = float(np.linalg.norm(self.detector.means_[0, :3]))
        return (f"the wrench reads {np.linalg.norm(f):.1f} N with the robot in free space (force "
                f"{np.round(f, 1).tolist()} N; the demonstration's {self.stage_names[0]} read "
                f"{seen:.1f} N on average, distance {d:.0f} > threshold {thr:.0f}): tare the "
                "sensor or set wrench_frame (and tool_mass_kg) to match it")  # fmt: skip

    def thresholds(self) -> dict[str, float]:
        """Failure threshold ``mu_d + n_sigma sigma_d`` per stage."""
        return {
            name: float(v)
            for name, v in zip(self.stage_names, self.detector.thresholds_, strict=True)
        }

    # ----------------------------------------------------------- save/load
    def _arrays(self) -> dict[str, np.ndarray]:
        arrays: dict[str, np.ndarray] = {
            "goal": self.goal,
            "stage_starts": self.stage_starts,
            "stage_start_positions": self.stage_start_positions,
        }
        for prefix, part in (
            ("dmp", self.dmp),
            ("classifier", self.classifier),
            ("detector", self.detector),
        ):
            for name, arr in part.fitted_arrays().items():
                arrays[f"{prefix}.{name}"] = np.asarray(arr, dtype=np.float64)
        if self.orientation_dmp is not None:
            for name, arr in self.orientation_dmp.fitted_arrays().items():
                arrays[f"orientation.{name}"] = np.asarray(arr, dtype=np.float64)
        return arrays

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model file atomically (see the module docstring for the format)."""
        blob = self.to_bytes()
        with atomic_write(path, "wb") as fh:
            fh.write(blob)

    def to_bytes(self) -> bytes:
        """The bytes of the model file :meth:`save` writes (:meth:`from_bytes` reads them)."""
        arrays = self._arrays()
        paper = self.features == PAPER and not self.detector.wrench
        classifier = self.classifier.get_params()
        phased = classifier["phases"] != 1 or bool(self.detector.sustain)
        if not phased:  # the file an older release reads
            del classifier["phases"]
        recovery: dict[str, Any] = {"strategy": self.recovery_strategy,
                                    "params": self.recovery_params}  # fmt: skip
        if self.rotational_params:
            recovery["rotational"] = self.rotational_params
        version = 6 if self.rotational_params else 5 if phased else 3 if paper else 4
        meta = {
            "format": FORMAT_NAME,
            "schema_version": version,
            "tadmp_version": __version__,
            "stage_names": list(self.stage_names),
            "params": {
                "dmp": self.dmp.get_params(),
                "classifier": classifier,
                "detector": self.detector.get_params(),
                "recovery": recovery,
                "resume_stage": self.resume_stage,
                "orientation": None
                if self.orientation_dmp is None
                else self.orientation_dmp.get_params(),
                **({} if paper else {"features": list(self.features)}),
            },
            "info": self.info,
            "arrays": {
                name: {"shape": list(a.shape), "sha256": _sha256(a)} for name, a in arrays.items()
            },
        }
        blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode("utf-8"), dtype=np.uint8)
        buffer = io.BytesIO()
        np.savez(buffer, __meta__=blob, **arrays)  # type: ignore[arg-type]
        return buffer.getvalue()

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> TaskModel:
        """Read and verify a model file; any problem raises :class:`ModelFileError`."""
        src = str(path)
        try:
            with open(path, "rb") as fh:
                blob = fh.read()
        except FileNotFoundError:
            raise ModelFileError("no such model file", path=src) from None
        except OSError as exc:
            raise ModelFileError(f"cannot read the model file ({exc.strerror})", path=src) from None
        return cls.from_bytes(blob, source=src)

    @classmethod
    def from_bytes(cls, blob: bytes, *, source: str = "<bytes>") -> TaskModel:
        """Verify and read the bytes of a model file (what :meth:`load` reads from disk; a trial
        on another machine gets them this way). ``source`` names them in errors."""
        src = source
        if blob[:2] != b"PK":
            raise ModelFileError(
                "not a tadmp model file (not an NPZ archive; write one with 'tadmp train')",
                path=src,
            )
        try:
            with np.load(io.BytesIO(blob), allow_pickle=False) as z:
                files = list(z.files)
                data = {k: z[k] for k in files}
        except ValueError as exc:
            if "pickle" in str(exc).lower():
                raise ModelFileError(
                    "the file carries a pickled object; tadmp model files hold only numeric "
                    "arrays and refuse pickles", path=src) from None  # fmt: skip
            raise ModelFileError(f"not a tadmp model file ({exc})", path=src) from None
        except (OSError, zipfile.BadZipFile, EOFError, KeyError) as exc:
            raise ModelFileError(
                f"not a readable model file (truncated or corrupt: {exc})", path=src
            ) from None
        if "__meta__" not in data:
            raise ModelFileError("no '__meta__' record: not a tadmp model file", path=src)
        try:
            meta = json.loads(data.pop("__meta__").tobytes().decode("utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError, AttributeError) as exc:
            raise ModelFileError(f"metadata is not valid JSON ({exc})", path=src) from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
            raise ModelFileError(
                f"format is {meta.get('format') if isinstance(meta, dict) else None!r}, expected {FORMAT_NAME!r}",
                path=src,
            )
        version = meta.get("schema_version")
        if not isinstance(version, int) or version > SCHEMA_VERSION or version < 1:
            raise ModelFileError(
                f"schema version {version!r} is not supported by tadmp {__version__} (reads 1.."
                f"{SCHEMA_VERSION}); upgrade tadmp to read this file", path=src)  # fmt: skip
        listed = meta.get("arrays", {})
        if set(listed) != set(data):
            raise ModelFileError(
                f"arrays {sorted(set(listed) ^ set(data))} are missing or unexpected", path=src
            )
        for name, arr in data.items():
            if arr.dtype != np.float64 or _sha256(arr) != listed[name].get("sha256"):
                raise ModelFileError(
                    f"array {name!r} does not match its checksum (tampered?)", path=src
                )
        try:
            return cls._from_parts(meta, data)
        except (TadmpError, KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelFileError(f"inconsistent model contents: {exc}", path=src) from None

    @classmethod
    def _from_parts(cls, meta: dict[str, Any], data: dict[str, np.ndarray]) -> TaskModel:
        def part(prefix: str) -> dict[str, np.ndarray]:
            return {k.split(".", 1)[1]: v for k, v in data.items() if k.startswith(prefix + ".")}

        params = meta["params"]
        names = tuple(str(s) for s in meta["stage_names"])
        dmp = DMP.from_arrays(params["dmp"], part("dmp"))
        clf = StageClassifier.from_arrays(params["classifier"], part("classifier"))
        det = FailureDetector.from_arrays(params["detector"], part("detector"))
        if clf.n_stages_ != len(names) or det.means_.shape[0] != len(names):
            raise DataError(f"{len(names)} stage names but the parts have {clf.n_stages_} stages")
        K = len(names)
        shapes = {"goal": (3,), "stage_starts": (K,), "stage_start_positions": (K, 3)}
        for name, shape in shapes.items():
            if data[name].shape != shape:
                raise DataError(f"{name} has shape {data[name].shape}, expected {shape}")
        resume = params.get("resume_stage")
        if resume is not None and resume not in names:
            raise DataError(f"resume_stage {resume!r} is not one of {list(names)}")
        if meta["schema_version"] == 1:  # the spiral was the only strategy
            recovery = {"strategy": "spiral", "params": params.get("spiral", {})}
        else:
            recovery = params["recovery"]
        # a ConfigError (unknown strategy or parameter): a ModelFileError to the caller
        make_strategy(recovery["strategy"], recovery["params"])
        rotational = dict(recovery.get("rotational", {}))
        if rotational:
            make_strategy("rotational", rotational)
        features = feature_set(params.get("features", PAPER))
        if 3 * len(features) != clf.n_features_in_:
            raise DataError(f"the classifier takes {clf.n_features_in_} features, the feature "
                            f"set {list(features)} has {3 * len(features)}")  # fmt: skip
        return cls(
            dmp=dmp,
            classifier=clf,
            detector=det,
            stage_names=names,
            goal=data["goal"],
            stage_starts=data["stage_starts"],
            stage_start_positions=data["stage_start_positions"],
            resume_stage=resume,
            recovery_strategy=str(recovery["strategy"]),
            recovery_params=dict(recovery["params"]),
            rotational_params=rotational,
            info=dict(meta.get("info", {})),
            orientation_dmp=None
            if params.get("orientation") is None
            else CartesianDMP.from_arrays(params["orientation"], part("orientation")),
            features=features,
        )
