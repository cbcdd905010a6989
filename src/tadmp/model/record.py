"""TaskModel: everything learnt from the demonstrations, as one record."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from tadmp._files import atomic_write
from tadmp.config import LearnConfig
from tadmp.core.anomaly import FailureDetector
from tadmp.core.calibration import Calibration
from tadmp.core.dmp import DMP
from tadmp.core.features import PAPER
from tadmp.core.orientation import CartesianDMP
from tadmp.core.stages import StageClassifier
from tadmp.data.demonstration import Demonstration
from tadmp.errors import ConfigError, ModelFileError
from tadmp.model.features import DETECTOR_FEATURES, detector_input, recording_features

if TYPE_CHECKING:
    from tadmp.data.log import ExecutionLog
    from tadmp.model.classify import Classification

__all__ = ["START_FORCE_FLOOR_N", "TaskModel"]

FloatArray = NDArray[np.float64]

START_FORCE_FLOOR_N = 3.0
"""Forces at the start up to this magnitude (N) always pass :meth:`TaskModel.free_space_check`."""


@dataclass
class TaskModel:
    """A DMP per axis, a stage classifier, a failure detector and the recovery parameters.

    Build one with :meth:`learn`; store it with :meth:`save` and :meth:`load` (the file format:
    :mod:`tadmp.model.file`).

    Attributes
    ----------
    dmp : DMP
        Fitted on the demonstration's setpoints, the impedance equilibrium or its positions (see
        ``learn``; ``info["dmp_learnt_on"]`` says which).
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
    calibration : Calibration or None
        How the failure thresholds were calibrated on successful runs (:meth:`calibrate`), or
        None: as fitted. Schema 7.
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
    calibration: Calibration | None = None

    # ---------------------------------------------------------------- learn
    @classmethod
    def learn(
        cls,
        demo: Demonstration | Sequence[Demonstration],
        *,
        config: LearnConfig | None = None,
        reference: int = 0,
        stiffness: FloatArray | tuple[float, float, float] | None = None,
        measured_positions: bool = False,
        recovery_params: dict[str, Any] | None = None,
        features: str | Sequence[str] = "paper",
        detector_features: str | Sequence[str] = "force",
        hold_out: int = 0,
        calibration_alpha: float | None = None,
        **settings: Any,
    ) -> TaskModel:
        """Learn every part from one labelled demonstration, or from several: see
        :func:`tadmp.model.learn.learn`, which documents every parameter. ``config`` (a
        :class:`~tadmp.config.LearnConfig`, default :data:`~tadmp.config.LEARN`) gives the
        settings whole; each keyword of it (``n_basis``, ``n_sigma``, ``force_margin``, ...)
        overrides its field. ``hold_out``: the last so many demonstrations are not learnt from
        but calibrate the thresholds to a false-alarm rate of ``calibration_alpha``
        (:meth:`calibrate`, each to its own goal; ``alpha`` is the DMP's gain)."""
        from tadmp.model.learn import learn

        demos = [demo] if isinstance(demo, Demonstration) else list(demo)
        rate = 0.0
        if hold_out:
            if calibration_alpha is None:
                raise ConfigError("hold_out needs calibration_alpha, the false-alarm rate to "
                                  "calibrate to")  # fmt: skip
            if not 0 < hold_out < len(demos):
                raise ConfigError(f"hold_out must leave a demonstration to learn from: 1.."
                                  f"{len(demos) - 1} of {len(demos)}, got {hold_out}")  # fmt: skip
            rate = float(calibration_alpha)
        elif calibration_alpha is not None:
            raise ConfigError(
                "calibration_alpha needs hold_out: the demonstrations to calibrate on"
            )
        fit, held = demos[: len(demos) - hold_out], demos[len(demos) - hold_out :]
        model = learn(cls, fit, config=config, reference=reference, stiffness=stiffness,
                      measured_positions=measured_positions, recovery_params=recovery_params, features=features,
                      detector_features=detector_features, **settings)  # fmt: skip
        if not held:
            return model
        names = [d.source or f"demonstration {len(fit) + i}" for i, d in enumerate(held)]
        return model.calibrate(held, alpha=rate, goals=[d.goal for d in held], names=names)

    def calibrate(
        self,
        runs: Sequence[Demonstration | ExecutionLog],
        *,
        alpha: float,
        goals: Sequence[FloatArray | None] | None = None,
        names: Sequence[str] | None = None,
        lower: bool = False,
    ) -> TaskModel:
        """This model with its failure thresholds calibrated on successful ``runs`` it was not
        fitted on, to a per-run false-alarm rate of at most ``alpha`` (split conformal; see
        :func:`tadmp.model.calibrate.calibrate`). ``goals``: each recording's goal (m; None:
        the model's); ``names``: what the record calls each run; ``lower``: let the scale go
        below 1 (more sensitive than fitted)."""
        from tadmp.model.calibrate import calibrate

        return calibrate(self, runs, alpha=alpha, goals=goals, names=names, lower=lower)

    def classify(self, demo: Demonstration, goal: FloatArray | None = None) -> Classification:
        """Every sample of a recording classified and judged by the failure detector
        (:func:`tadmp.model.classify.classify_recording`); ``goal`` (3,) (m) is the recorded
        execution's, the model's when not given."""
        from tadmp.model.classify import classify_recording

        return classify_recording(self, demo, goal)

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
    def detector_features(self) -> tuple[str, ...]:
        """What the failure detector judges, a feature set: ``("force",)`` or
        ``("force", "torque")`` (:data:`tadmp.model.features.DETECTOR_FEATURES`)."""
        return DETECTOR_FEATURES[1] if self.detector.wrench else DETECTOR_FEATURES[0]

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
        """Failure threshold ``(mu_d + n_sigma sigma_d) * threshold_scale`` per stage."""
        return {
            name: float(v)
            for name, v in zip(self.stage_names, self.detector.thresholds_, strict=True)
        }

    # ----------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the model file atomically (:mod:`tadmp.model.file`)."""
        blob = self.to_bytes()
        with atomic_write(path, "wb") as fh:
            fh.write(blob)

    def to_bytes(self) -> bytes:
        """The bytes of the model file :meth:`save` writes (:meth:`from_bytes` reads them)."""
        from tadmp.model.file import to_bytes

        return to_bytes(self)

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
        from tadmp.model.file import from_bytes

        return from_bytes(blob, source=source)
