"""The Demonstration: one recorded execution with optional per-sample stage labels."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from numpy.typing import NDArray

from tadmp._validation import as_stiffness
from tadmp.core.rotation import UNIT_TOLERANCE, continuous, first_non_unit
from tadmp.core.segments import StageInterval, intervals_from_labels
from tadmp.core.signal import smooth_derivatives
from tadmp.errors import DataError

__all__ = ["MIN_SAMPLES", "Demonstration", "StageInterval"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MIN_SAMPLES = 10
"""Fewest samples a recording may have."""

DEFAULT_STAGES = ("approach", "alignment", "insertion")


JUMP_SPEED = 2.0
"""m/s: a faster step between two samples is a discontinuity of the recording, not motion; the
estimated velocity does not differentiate across it."""


def _finite(name: str, arr: FloatArray, source: str | None) -> None:
    bad = ~np.isfinite(arr)
    if bad.any():
        row, *col = np.argwhere(bad)[0]
        raise DataError(
            f"{name} has a non-finite value (NaN or inf) at sample {int(row)}"
            + (f", column {int(col[0])}" if col else ""),
            path=source,
        )


@dataclass(frozen=True, eq=False, init=False)
class Demonstration:
    """One recording of the task.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Strictly increasing time stamps (s).
    position : ndarray, shape (n, 3)
        End-effector position in the world frame (m).
    velocity : ndarray, shape (n, 3)
        End-effector velocity (m/s). Pass ``None`` to estimate it from position with a
        Savitzky-Golay filter of ``velocity_window_s`` (see :mod:`tadmp.core.signal`), piecewise
        between discontinuities faster than ``JUMP_SPEED``. Once built, ``velocity`` and ``goal``
        are always arrays (they are typed so; a ``None`` given is replaced).
    force : ndarray, shape (n, 3)
        Wrench force the environment applies to the tool, world frame, tared (N).
    labels : ndarray of int, shape (n,), optional
        Per-sample stage index into ``stage_names``.
    stage_names : tuple of str
        The ordered stages (2 or more).
    goal : ndarray, shape (3,), optional
        Position at full insertion (m); the last position when not given.
    source : str, optional
        Where the data came from (a path), used in error messages.
    stiffness : ndarray, shape (3,), optional
        Translational stiffness of the Cartesian impedance controller that recorded it (N/m), when
        known. :meth:`TaskModel.learn <tadmp.model.TaskModel.learn>` then learns the controller's
        equilibrium (``p - F / K``), so that the replay presses as the demonstrator did. Every
        recording format carries it (CSV: a ``# stiffness_n_per_m: KX,KY,KZ`` line before the
        header; NPZ: ``stiffness``; bags: the ``/recording_info`` topic).
    orientation : ndarray, shape (n, 4), optional
        The TCP's orientation, unit quaternions x, y, z, w (scalar last, as in ROS), in the frame
        of ``position``. Stored normalised and sign-continuous (``q`` and ``-q`` are one rotation;
        :func:`tadmp.core.rotation.continuous`); a quaternion off unit norm by more than
        :data:`~tadmp.core.rotation.UNIT_TOLERANCE` is a :class:`DataError`.
    torque : ndarray, shape (n, 3), optional
        The torque (N m) the environment applies about the TCP, in the frame and sign convention
        of ``force``.
    command : ndarray, shape (n, 3), optional
        The Cartesian setpoint (m) the robot's controller was holding when each sample was
        measured, in the frame of ``position``: what a teleoperation sent. When the reference
        demonstration has it, :meth:`TaskModel.learn <tadmp.model.TaskModel.learn>` fits the DMP
        to it (a replay then sends the controller what the demonstration sent, whatever the
        controller's offset from its setpoint in free space or its stiffness in contact).
        CSV: ``command_x,command_y,command_z``; NPZ: ``command``.
    """

    t: FloatArray
    position: FloatArray
    velocity: FloatArray
    force: FloatArray
    goal: FloatArray
    labels: IntArray | None = None
    stage_names: tuple[str, ...] = DEFAULT_STAGES
    source: str | None = None
    stiffness: FloatArray | None = None
    orientation: FloatArray | None = None
    torque: FloatArray | None = None
    command: FloatArray | None = None
    velocity_window_s: float = field(default=0.05, repr=False)

    def __init__(
        self,
        t: FloatArray,
        position: FloatArray,
        velocity: FloatArray | None,
        force: FloatArray,
        labels: IntArray | None = None,
        stage_names: tuple[str, ...] = DEFAULT_STAGES,
        goal: FloatArray | None = None,
        source: str | None = None,
        stiffness: FloatArray | None = None,
        orientation: FloatArray | None = None,
        torque: FloatArray | None = None,
        command: FloatArray | None = None,
        velocity_window_s: float = 0.05,
    ) -> None:
        """Validate the arrays and derive what is not given: ``velocity`` and ``goal`` may be
        None here and are arrays on the built demonstration."""
        given = dict(locals())
        for f in fields(self):
            object.__setattr__(self, f.name, given[f.name])
        self._validate()

    def _validate(self) -> None:
        src = self.source
        t = np.asarray(self.t, dtype=np.float64)
        if t.ndim != 1:
            raise DataError(f"t must have shape (n,), got {t.shape}", path=src)
        n = t.shape[0]
        if n < MIN_SAMPLES:
            raise DataError(f"too few samples: {n}, need at least {MIN_SAMPLES}", path=src)
        _finite("t", t, src)
        dt = np.diff(t)
        if np.any(dt <= 0):
            i = int(np.argmax(dt <= 0)) + 1
            kind = "duplicate" if dt[i - 1] == 0 else "decreasing"
            raise DataError(
                f"time stamps must increase strictly; sample {i} has a {kind} time "
                f"{t[i]:.6g} s after {t[i - 1]:.6g} s",
                path=src,
            )
        arrays: dict[str, FloatArray] = {}
        for name, width in (("position", 3), ("force", 3), ("velocity", 3), ("torque", 3),
                            ("orientation", 4), ("command", 3)):  # fmt: skip
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=np.float64)
            if arr.shape != (n, width):
                raise DataError(f"{name} must have shape ({n}, {width}), got {arr.shape}", path=src)
            _finite(name, arr, src)
            arrays[name] = arr
        if "orientation" in arrays:
            bad = first_non_unit(arrays["orientation"])
            if bad is not None:
                norm = float(np.linalg.norm(arrays["orientation"][bad]))
                raise DataError(f"orientation at sample {bad} has norm {norm:.4g}: not a unit "
                                f"quaternion x, y, z, w (tolerance {UNIT_TOLERANCE})", path=src)  # fmt: skip
            arrays["orientation"] = continuous(arrays["orientation"])
        if "velocity" not in arrays:
            arrays["velocity"] = smooth_derivatives(
                t, arrays["position"], self.velocity_window_s, jump_speed=JUMP_SPEED
            )[1]
        names = tuple(str(s) for s in self.stage_names)
        if len(names) < 2 or len(set(names)) != len(names):
            raise DataError(f"stage_names must be 2 or more distinct names, got {names}", path=src)
        labels = None
        if self.labels is not None:
            labels = _label_indices(self.labels, names, n, src)
        goal = arrays["position"][-1].copy() if self.goal is None else np.asarray(self.goal, float)
        if goal.shape != (3,) or not np.all(np.isfinite(goal)):
            raise DataError(f"goal must be 3 finite numbers, got {self.goal!r}", path=src)
        if self.stiffness is not None:
            object.__setattr__(self, "stiffness", as_stiffness(self.stiffness, path=src))
        object.__setattr__(self, "t", t)
        for name, arr in arrays.items():
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "stage_names", names)
        object.__setattr__(self, "goal", goal)

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Length of the recording (s)."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_period(self) -> float:
        """Median sample period (s)."""
        return float(np.median(np.diff(self.t)))

    @property
    def has_labels(self) -> bool:
        return self.labels is not None

    def require_labels(self) -> IntArray:
        """The per-sample labels, or a DataError that says how to give them."""
        if self.labels is None:
            raise DataError(
                "this recording has no stage labels; give a labels YAML (--labels) or a "
                "'stage' column",
                path=self.source,
            )
        return self.labels

    def stage_label_names(self) -> list[str]:
        """Per-sample stage names."""
        return [self.stage_names[i] for i in self.require_labels()]

    def stage_intervals(self) -> list[StageInterval]:
        """The labelled stages as contiguous intervals, in order of appearance."""
        return intervals_from_labels(self.t, self.require_labels(), self.stage_names)

    def samples_per_stage(self) -> dict[str, int]:
        counts = np.bincount(self.require_labels(), minlength=len(self.stage_names))
        return {name: int(c) for name, c in zip(self.stage_names, counts, strict=True)}

    def replace(self, **changes: object) -> Demonstration:
        """A copy with some fields replaced (validated again)."""
        fields: dict[str, object] = {
            "t": self.t,
            "position": self.position,
            "velocity": self.velocity,
            "force": self.force,
            "labels": self.labels,
            "stage_names": self.stage_names,
            "goal": self.goal,
            "source": self.source,
            "stiffness": self.stiffness,
            "orientation": self.orientation,
            "torque": self.torque,
            "command": self.command,
        }
        fields.update(changes)
        return Demonstration(**fields)  # type: ignore[arg-type]


def _label_indices(labels: object, names: tuple[str, ...], n: int, src: str | None) -> IntArray:
    arr = np.asarray(labels)
    if arr.shape != (n,):
        raise DataError(f"labels must have shape ({n},), got {arr.shape}", path=src)
    if arr.dtype.kind in "US O".replace(" ", ""):
        lookup = {name: i for i, name in enumerate(names)}
        out = np.empty(n, dtype=np.int64)
        for i, value in enumerate(arr.tolist()):
            try:
                out[i] = lookup[str(value)]
            except KeyError:
                raise DataError(
                    f"unknown stage {value!r} at sample {i}; stages: {list(names)}", path=src
                ) from None
        return out
    if arr.dtype.kind not in "iu":
        raise DataError(f"labels must be stage names or indices, got dtype {arr.dtype}", path=src)
    out = arr.astype(np.int64)
    if out.min() < 0 or out.max() >= len(names):
        raise DataError(f"label indices must be in [0, {len(names) - 1}]", path=src)
    return out
