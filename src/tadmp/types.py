"""The messages between a robot and the online loop, and the loop's status: shared types.

:class:`Observation` goes in (what the robot measured), :class:`Command` comes out (the
Cartesian controller's setpoint), :class:`ExecutorStatus` says where an execution stands. The
simulator, the fault injector, the ROS 2 nodes and the executor all speak these; this module
imports nothing of the loop, so an adapter that builds an observation does not load it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypedDict

import numpy as np
from numpy.typing import NDArray

from tadmp.core.modes import Mode
from tadmp.errors import RecoveryFailed

__all__ = [
    "Command",
    "EventRecord",
    "ExecutorStatus",
    "Observation",
    "RecoverySummary",
    "RunSummary",
]

FloatArray = NDArray[np.float64]


class Observation(NamedTuple):
    """What the robot measured at time ``t`` (s): position (m) and velocity (m/s), each
    (:attr:`TaskModel.position_dim <tadmp.model.TaskModel.position_dim>`,), force (N)
    (:attr:`~tadmp.model.TaskModel.force_dim`,); 3 each, x, y, z.

    Force is the wrench force the environment applies to the tool, world frame, tared. Optional:
    ``orientation`` (4,), the TCP's unit quaternion x, y, z, w in the frame of the position, and
    ``torque`` (3,) (N m), the wrench's torque about the TCP in the same frame and convention as
    the force, and ``angular_velocity`` (3,) (rad/s, world frame). A rotational search
    (:class:`~tadmp.core.recovery.RotationalSearch`) centres the part from the torque; the
    commands carry an orientation once the observations do. A model learnt with more than the
    paper's features (``TaskModel.features``) needs what they name in every observation.
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    force: FloatArray
    orientation: FloatArray | None = None
    torque: FloatArray | None = None
    angular_velocity: FloatArray | None = None


class Command(NamedTuple):
    """Setpoint for the Cartesian controller: ``position`` (m), ``velocity`` (m/s), each
    (:attr:`TaskModel.position_dim <tadmp.model.TaskModel.position_dim>`,); once the observations
    carry an orientation, ``orientation`` (4,) (unit quaternion x, y, z, w) and
    ``angular_velocity`` (3,) (rad/s, world frame), else ``None``. The orientation is the
    model's learnt one (its :class:`~tadmp.core.orientation.CartesianDMP`, from the first
    observed orientation) or, for a model without one, the first observed; either turned about
    +z by a rotational search."""

    t: float
    position: FloatArray
    velocity: FloatArray
    mode: str
    stage: str
    orientation: FloatArray | None = None
    angular_velocity: FloatArray | None = None


@dataclass
class ExecutorStatus:
    """Where the execution stands, in words and numbers."""

    mode: str = Mode.REPLAY.label
    stage: str = ""
    abort_reason: str | None = None
    message: str = "waiting for the first observation"
    failure_detected: bool = False
    detection_time_s: float | None = None
    recovery_strategy: str = "spiral"
    recovery_attempts: int = 0
    recovery_succeeded: bool = False
    recovery_duration_s: float = 0.0
    recovery_radius_m: float = 0.0
    """Lateral distance from where the search started to the hole, or the radius a failed
    search reached (m)."""
    recovery_offset_m: list[float] = field(default_factory=lambda: [0.0, 0.0])
    recovery_yaw_deg: float = 0.0
    """The yaw about +z (deg) the last successful search turned the tool by (0 for a spiral)."""
    stalls: int = 0
    """Stalls of the sensor streams (longer than ``sensor_timeout_s``) the execution held through
    and resumed after."""
    error: RecoveryFailed | None = None
    """The evidence of a failed search (reason, radius, duration, last force)."""

    def as_dict(self) -> dict[str, object]:
        out = dict(self.__dict__)
        out["error"] = None if self.error is None else str(self.error)
        return out


class RecoverySummary(TypedDict):
    """What the recovery of an execution did."""

    attempted: bool
    succeeded: bool
    duration_s: float
    radius_mm: float
    """Lateral distance from where the search started to the hole (or the radius a failed search
    reached), mm."""
    strategy: str
    yaw_deg: float


class EventRecord(TypedDict):
    """One event of an execution: when (s), its kind (a transition's reason, ``hold``, ...) and
    what it said."""

    t: float
    kind: str
    message: str


class _RunSummary(TypedDict):
    success: bool
    """The part ended at 95 % of the insertion depth or deeper, and the execution did not abort."""
    status: str
    """The final mode (``done``, ``aborted``, ...)."""
    abort_reason: str | None
    message: str
    final_depth_mm: float
    failure_detected: bool
    detection_time_s: float | None
    recovery: RecoverySummary
    stage_accuracy: float | None
    """Against the ground truth of the simulator (``None`` without one)."""
    max_force_n: float
    finite_commands: bool
    duration_s: float
    events: list[EventRecord]


class RunSummary(_RunSummary, total=False):
    """The summary of one simulated execution (:class:`~tadmp.sim.robot.SimRun`), JSON as it is:
    ``tadmp run --sim --json``, the evaluation's trial records and ``tadmp demo`` write it."""

    case: dict[str, Any]
    """The simulated case that ran (:func:`tadmp.sim.case.run_case`)."""
    description: str
    """What the case is, in words (``tadmp demo``)."""
    grasp_drift: dict[str, float]
    """On a robosuite arm: how far the peg moved in the fingers by the end (``axial_mm`` along
    the gripper's axis, + out of the hand; ``lateral_mm`` across it; ``yaw_deg`` turned)."""
    out: str
    """The folder the run's log and figures went to (``tadmp run --sim --out``)."""
