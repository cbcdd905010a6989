"""tadmp's defaults, each stated once.

Every default that more than one entry point offers lives here, in a frozen dataclass: learning
(:class:`LearnConfig`), the online loop (:class:`ExecutorConfig`), the simulated set-up
(:class:`SimConfig`) and the ROS 2 node (:class:`NodeConfig`). :meth:`TaskModel.learn
<tadmp.model.TaskModel.learn>`, :class:`~tadmp.executor.Executor`, the core estimators, the ``tadmp``
command, the ROS 2 nodes, :class:`~tadmp.eval.simrun.SimCase` and
:class:`~tadmp.eval.trials.TrialSpec` read their defaults from the instances :data:`LEARN`,
:data:`EXECUTOR`, :data:`SIM` and :data:`NODE` instead of restating them; ``tests/test_config.py``
fails when one of them drifts.

A configuration can also be built and handed over whole::

    cfg = LearnConfig(n_basis=100, persistence=1, force_margin=None)   # the paper's detector
    model = TaskModel.learn(demo, **cfg.kwargs())

This module imports nothing of tadmp, so every layer may read it (like :mod:`tadmp.errors`).
The recovery strategies own their parameters (:class:`~tadmp.core.recovery.SpiralSearch`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

__all__ = [
    "EXECUTOR",
    "LEARN",
    "NODE",
    "SIM",
    "ExecutorConfig",
    "LearnConfig",
    "NodeConfig",
    "SimConfig",
]


class _Kwargs:
    def kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments."""
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class LearnConfig(_Kwargs):
    """How :meth:`TaskModel.learn <tadmp.model.TaskModel.learn>` fits the three parts.

    Attributes
    ----------
    n_basis, alpha, scaled_forcing
        The DMP (paper eq. 1-3): basis functions per axis, the gain ``alpha`` (``beta = alpha/4``),
        and whether the forcing term scales with ``g - y0``.
    reg_param, temporal_filter, phases
        The QDA stage classifier: covariance regularisation, the forward filter over stages, and
        the Gaussians per stage (one per ``1/phases`` of its duration; the paper: 1).
    n_sigma, noise_floor_n, min_sigma_d, statistics, shrinkage, transition_tolerant
        The failure detector (paper eq. 4-5): the threshold ``mean + n_sigma * std`` of the
        demonstrated distances (the paper's 6 sigma), the force noise floor (N) added to each
        stage covariance (and ``noise_floor_nm``, N m, the torque's for a detector on the
        wrench), the smallest std of the distance, per-stage or pooled statistics,
        covariance shrinkage, and tolerance of the stage at a stage change.
    persistence, force_margin, sustained_s
        tadmp's additions to the paper's detector: consecutive samples over the threshold that
        make a failure (the paper: 1), the multiple of the demonstration's largest ``|F|`` a
        failure must also exceed (``None``: the distance alone, the paper), and how long (s) the
        distance alone must stay over the threshold to make a failure under the margin
        (``None``: never).
    held_out_statistics
        With several demonstrations, the detector's ``mu_d`` and ``sigma_d`` are at least those
        of each demonstration's distances under the Gaussians of the others (leave one out).
    recovery_strategy
        Name of the recovery strategy (:data:`tadmp.core.recovery.STRATEGIES`).
    """

    n_basis: int = 200
    alpha: float = 48.0
    scaled_forcing: bool = False
    reg_param: float = 0.01
    temporal_filter: bool = False
    phases: int = 3
    n_sigma: float = 6.0
    noise_floor_n: float = 1.0
    noise_floor_nm: float = 0.05
    min_sigma_d: float = 1.0
    statistics: str = "per_stage"
    shrinkage: float = 0.0
    transition_tolerant: bool = True
    persistence: int = 10
    force_margin: float | None = 1.25
    sustained_s: float | None = 2.0
    held_out_statistics: bool = True
    recovery_strategy: str = "spiral"


@dataclass(frozen=True)
class ExecutorConfig(_Kwargs):
    """How :class:`~tadmp.executor.Executor` runs a model online; the Executor documents each."""

    tau: float = 1.0
    recovery: bool = True
    sensor_timeout_s: float = 0.02
    resume_timeout_s: float = 0.5
    force_limit_n: float = 60.0
    max_speed: float = 0.1
    goal_tolerance_m: float = 1e-3
    lateral_tolerance_m: float = 3e-3
    done_speed: float = 5e-3
    settle_s: float = 5.0
    retract_m: float = 0.02
    retract_speed: float = 0.01
    max_recoveries: int = 3
    grace_s: float = 0.5
    goal_ramp_s: float | None = None
    strategy: str = "auto"
    max_angular_speed: float = 1.0
    follow_orientation: bool = True


@dataclass(frozen=True)
class SimConfig(_Kwargs):
    """The simulated set-up (MuJoCo): sliding friction, force and torque sensor noise (N and N m,
    std), noise seed,
    and the physics and publishing rate (Hz)."""

    friction: float = 0.3
    noise_n: float = 0.05
    torque_noise_nm: float = 0.003
    seed: int = 1
    rate_hz: float = 1000.0


@dataclass(frozen=True)
class NodeConfig(_Kwargs):
    """The ROS 2 node around the executor (:mod:`tadmp.ros2.node`): the command topic (``pose``
    or ``twist``), the control rate (Hz), the sensor subscriptions' QoS (``reliable`` or
    ``best_effort``), the ticks behind its rate and latency statistics, the wrench's frame
    (``world`` or ``tool``, :mod:`tadmp.data.wrench`), the window of the tare and the start check
    (s), how far (m) the tool may move during it and still count as standing still, whether
    the wrench's torque (about the TCP) goes to the executor, and the velocity controller's
    command timeout (s: a twist older than this stops the controller's setpoint). The executor's
    parameters come from :data:`EXECUTOR`."""

    command_mode: str = "pose"
    rate_hz: float = 1000.0
    sensor_qos: str = "reliable"
    stats_window: int = 4096
    wrench_frame: str = "world"
    tare_s: float = 0.2
    still_m: float = 5e-4
    use_torque: bool = False
    twist_timeout_s: float = 0.05


LEARN = LearnConfig()
EXECUTOR = ExecutorConfig()
SIM = SimConfig()
NODE = NodeConfig()
