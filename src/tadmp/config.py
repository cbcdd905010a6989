"""tadmp's settings, each declared once: its default, type, unit, bounds and help.

Every setting that more than one entry point offers is a field of a frozen dataclass: learning
(:class:`LearnConfig`), the online loop (:class:`ExecutorConfig`), the simulated set-up
(:class:`SimConfig`) and the ROS 2 node (:class:`NodeConfig`). Each field is declared with
:func:`setting`, which carries its help text, unit and bounds; :func:`settings` lists them, and
the command line's help, the ROS 2 node's parameters and the documentation's parameter tables are
generated from that list (:func:`markdown_table`). :meth:`TaskModel.learn
<tadmp.model.TaskModel.learn>`, :class:`~tadmp.executor.Executor`, the core estimators, the
``tadmp`` command, the ROS 2 nodes and the simulated cases read their defaults from the instances
:data:`LEARN`, :data:`EXECUTOR`, :data:`SIM` and :data:`NODE`; ``tests/test_config.py`` fails when
one of them drifts.

A configuration can be built and handed over whole::

    cfg = LearnConfig(n_basis=100, persistence=1, force_margin=None)   # the paper's detector
    model = TaskModel.learn(demo, config=cfg)
    ex = Executor(model, config=ExecutorConfig(force_limit_n=40.0), max_recoveries=1)

This module imports nothing of tadmp but its errors, so every layer may read it. The recovery
strategies own their parameters (:class:`~tadmp.core.recovery.SpiralSearch`), and their registry
validates a strategy's name (a name is no declared choice here, so a new strategy needs no edit).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import asdict, dataclass, field
from typing import Any

from tadmp.errors import ConfigError

__all__ = [
    "EXECUTOR",
    "LEARN",
    "NODE",
    "SIM",
    "ExecutorConfig",
    "LearnConfig",
    "NodeConfig",
    "Setting",
    "SimConfig",
    "check",
    "markdown_table",
    "setting",
    "settings",
    "with_overrides",
]


def setting(
    default: Any,
    help: str,
    *,
    unit: str = "",
    positive: bool = False,
    choices: tuple[str, ...] = (),
) -> Any:
    """A config field: ``default`` and what :class:`Setting` tells of it. ``positive``: only
    values > 0 are valid (``None`` too, where the default is ``None``); ``choices``: the valid
    strings."""
    meta = {"help": help, "unit": unit, "positive": positive, "choices": tuple(choices)}
    if isinstance(default, (list, dict)):
        raise TypeError("a setting's default must be immutable (a tuple)")
    return field(default=default, metadata=meta)


@dataclass(frozen=True)
class Setting:
    """One declared setting, as the help texts and tables show it."""

    name: str
    default: Any
    type: str
    """``bool``, ``int``, ``float``, ``str``, ``float | None``, ``tuple[float, ...]``, ..."""
    unit: str
    help: str
    positive: bool
    choices: tuple[str, ...]

    def default_text(self) -> str:
        """The default as the tables print it."""
        d = self.default
        if d is None:
            return "none"
        if isinstance(d, bool):
            return str(d).lower()
        if isinstance(d, tuple):
            return "[" + ", ".join(f"{v:g}" for v in d) + "]" if d else "[]"
        if isinstance(d, float):
            return f"{d:g}"
        return str(d) if d != "" else '""'

    def describe(self) -> str:
        """The help text with its unit, choices and default (for ``--help``)."""
        unit = f", {self.unit}" if self.unit else ""
        choices = f"; one of {', '.join(self.choices)}" if self.choices else ""
        return f"{self.help}{choices} (default {self.default_text()}{unit})"


def settings(config: type | object) -> tuple[Setting, ...]:
    """Every setting of a config class (or instance), in declaration order."""
    cls = config if isinstance(config, type) else type(config)
    out = []
    for f in dataclasses.fields(cls):
        m = f.metadata
        out.append(Setting(f.name, f.default, str(f.type), m.get("unit", ""), m.get("help", ""),
                           bool(m.get("positive", False)), tuple(m.get("choices", ()))))  # fmt: skip
    return tuple(out)


def check(config: object, what: str = "settings") -> None:
    """Refuse (:class:`~tadmp.errors.ConfigError`) the values of ``config`` that break their
    declared bounds, naming each with its value and the valid ones; ``what`` they are called in
    the message (``parameters`` for the ROS 2 node)."""
    bad: list[str] = []
    wrong: list[str] = []
    for s in settings(config):
        value = getattr(config, s.name)
        if s.positive and value is not None:
            ok = isinstance(value, numbers.Real) and not isinstance(value, bool)
            if not (ok and math.isfinite(float(value)) and value > 0):
                bad.append(f"{s.name} = {value}")
        if s.choices and value not in s.choices:
            wrong.append(f"{s.name} must be one of {list(s.choices)}, got {value!r}")
    if wrong:
        raise ConfigError("; ".join(wrong))
    if bad:
        raise ConfigError(f"these {what} must be positive: {', '.join(bad)}")


def with_overrides(config: Any, overrides: dict[str, Any], what: str, others: str = "") -> Any:
    """``config`` with the fields named in ``overrides`` replaced; a name that is no field is a
    :class:`~tadmp.errors.ConfigError` naming the ``what`` settings and the valid ones (and the
    ``others`` the entry point takes besides)."""
    fields = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - fields)
    if unknown:
        also = f" (and {others})" if others else ""
        raise ConfigError(f"unknown {what} settings {unknown}; settings: {sorted(fields)}{also}")
    return dataclasses.replace(config, **overrides)


def markdown_table(rows: tuple[Setting, ...] | list[Setting]) -> str:
    """Settings as the Markdown table of the documentation: name, default, unit, what it does."""
    lines = ["| name | default | unit | what it does |", "|---|---|---|---|"]
    for s in rows:
        text = s.help + (f" One of: {', '.join(f'`{c}`' for c in s.choices)}." if s.choices else "")
        text = text.replace("|", "\\|")
        lines.append(f"| `{s.name}` | `{s.default_text()}` | {s.unit or '-'} | {text} |")
    return "\n".join(lines)


class _Kwargs:
    def kwargs(self) -> dict[str, Any]:
        """The fields as keyword arguments."""
        return asdict(self)  # type: ignore[call-overload]


@dataclass(frozen=True)
class LearnConfig(_Kwargs):
    """How :meth:`TaskModel.learn <tadmp.model.TaskModel.learn>` fits the three parts (the DMP,
    paper eqs. 1-3; the QDA stage classifier; the failure detector, eqs. 4-5)."""

    n_basis: int = setting(200, "DMP basis functions per axis", positive=True)
    alpha: float = setting(48.0, "DMP gain alpha (beta = alpha / 4)", positive=True)
    scaled_forcing: bool = setting(False, "the forcing term scales with g - y0 (the paper: no)")
    reg_param: float = setting(0.01, "QDA covariance regularisation")
    temporal_filter: bool = setting(False, "forward-filter the stage posterior (left-to-right "
                                           "stages with a dwell prior)")  # fmt: skip
    phases: int = setting(3, "Gaussians per stage, one per 1/phases of its duration (the "
                             "paper: 1)", positive=True)  # fmt: skip
    n_sigma: float = setting(6.0, "failure threshold mu_d + n_sigma sigma_d of the demonstrated "
                                  "distances (the paper: 6)", positive=True)  # fmt: skip
    noise_floor_n: float = setting(1.0, "force noise floor added to each stage covariance",
                                   unit="N")  # fmt: skip
    noise_floor_nm: float = setting(0.05, "torque noise floor of a detector on the wrench",
                                    unit="N m")  # fmt: skip
    min_sigma_d: float = setting(1.0, "smallest std of the distance", positive=True)
    statistics: str = setting("per_stage", "distance statistics per stage or pooled",
                              choices=("per_stage", "pooled"))  # fmt: skip
    shrinkage: float = setting(0.0, "covariance shrinkage of the force Gaussians (0-1)")
    transition_tolerant: bool = setting(True, "at a stage change, judge the force under the "
                                              "neighbouring stage too")  # fmt: skip
    persistence: int = setting(10, "consecutive samples over the threshold that make a failure "
                                   "(the paper: 1)", positive=True)  # fmt: skip
    force_margin: float | None = setting(1.25, "a failure must also push harder than this many "
                                               "times the demonstration's largest |F| (none: the "
                                               "distance alone, the paper)", positive=True)  # fmt: skip
    sustained_s: float | None = setting(2.0, "with the force margin, the distance alone over its "
                                             "threshold this long is a failure too (none: off)",
                                        unit="s", positive=True)  # fmt: skip
    held_out_statistics: str = setting(
        "sustained",
        "with several demonstrations, what the distances of each under the others' "
        "Gaussians set (leave one out, never below in-sample): none; the sustained rule's "
        "threshold alone (the margin rule keeps another success quiet by the force); all "
        "thresholds (for force_margin none)",
        choices=("none", "sustained", "all"),
    )
    recovery_strategy: str = setting("spiral", "the model's recovery strategy: a name of "
                                               "tadmp.core.recovery.STRATEGIES (spiral, "
                                               "rotational)")  # fmt: skip


@dataclass(frozen=True)
class ExecutorConfig(_Kwargs):
    """How :class:`~tadmp.executor.Executor` runs a model online."""

    tau: float = setting(1.0, "temporal scale of the DMP (2: half speed)", positive=True)
    recovery: bool = setting(True, "run the recovery strategy on a detected failure (false: "
                                   "report it and go on)")  # fmt: skip
    sensor_timeout_s: float = setting(0.02, "longest gap between valid samples ridden out; "
                                            "longer holds position", unit="s", positive=True)  # fmt: skip
    resume_timeout_s: float = setting(0.5, "a stall shorter than this resumes where it held; "
                                           "longer ends sensor_timeout", unit="s",
                                      positive=True)  # fmt: skip
    force_limit_n: float = setting(60.0, "|F| over this aborts (force_limit) and retracts",
                                   unit="N", positive=True)  # fmt: skip
    max_speed: float = setting(0.1, "bound on the setpoint speed", unit="m/s", positive=True)
    goal_tolerance_m: float = setting(1e-3, "done: depth short of the goal by less than this "
                                            "(past it, the way the demonstration went, is in)",
                                      unit="m", positive=True)  # fmt: skip
    lateral_tolerance_m: float = setting(3e-3, "done: lateral position within this of the goal",
                                         unit="m", positive=True)  # fmt: skip
    done_speed: float = setting(5e-3, "done: the tool at rest, under this speed", unit="m/s",
                                positive=True)  # fmt: skip
    settle_s: float = setting(5.0, "time after the motion ends to reach the goal before "
                                   "goal_not_reached", unit="s")  # fmt: skip
    retract_m: float = setting(0.02, "how far to back off along +z after an abort that retracts",
                               unit="m")  # fmt: skip
    retract_speed: float = setting(0.01, "how fast to back off", unit="m/s", positive=True)
    max_recoveries: int = setting(3, "failures beyond this many recoveries abort "
                                     "(repeated_failure)")  # fmt: skip
    grace_s: float = setting(0.5, "after a search found the hole, failures are not acted on "
                                  "for this long", unit="s")  # fmt: skip
    goal_ramp_s: float | None = setting(None, "the replay's frame moves from the start's offset "
                                              "to the goal's over this time (none: 80 % of the "
                                              "first stage; 0: the paper's goal adaptation)",
                                        unit="s")  # fmt: skip
    stage_dwell_s: float = setting(0.02, "the most probable stage becomes the sensed one once it "
                                         "has held this long (0: every sample, the paper)",
                                   unit="s")  # fmt: skip
    stage_back_dwell_s: float = setting(0.2, "the same for the stage before the sensed one (going "
                                              "back is an event: stage_back; one stage at a time, "
                                              "a stage further back never counts)",
                                        unit="s")  # fmt: skip
    contact_tolerance_m: float | None = setting(
        0.002, "the first contact more than this higher than the demonstrated one's height "
        "above the goal aborts (fixture_displaced); none: not judged", unit="m",
        positive=True)  # fmt: skip
    jam_depth_m: float | None = setting(
        0.005, "a failure flagged this far below the first contact, and this far above the goal, "
        "with the tool at rest (under done_speed down) is a jam inside the hole: abort (blocked) "
        "without a lateral search; none: always search", unit="m",
        positive=True)  # fmt: skip
    insertion_alone_m: float | None = setting(
        0.005, "this far below the first contact, and this far above the goal, the failure "
        "detector judges the force under the insertion alone, whatever stage is sensed (a "
        "blocked hole is flagged at a lower press); none: the transition rule everywhere",
        unit="m", positive=True)  # fmt: skip
    wedge_ratio: float | None = setting(
        0.3, "a part held short of the goal jam_depth_m below the first contact whose side force "
        "is this share of |F| or more is wedged (a tilted grasp): the auto rule runs the tilt "
        "search instead of aborting (blocked, goal_not_reached); none: no part is judged wedged",
        positive=True)  # fmt: skip
    entry_depth_m: float | None = setting(
        0.0015, "in the replay between the demonstrated first contact and the insertion, the "
        "tool this far below its first contact (the contact watch's; before it, not judged) "
        "pressing nothing (|F| under half the contact force) for 0.2 s: the part entered the hole "
        "early, and the insertion replays from there (entered); none: the replay goes on",
        unit="m", positive=True)  # fmt: skip
    contact_wait_s: float | None = setting(
        None, "no contact this long after the phase passed the demonstrated contact aborts "
        "(no_contact; none: not judged, and an execution that never touched says so when done: "
        "a part that enters the hole without touching reads the same)", unit="s",
        positive=True)  # fmt: skip
    probe_depth_m: float | None = setting(
        0.015, "an execution at its goal with nothing touched, after a first contact more "
        "than contact_tolerance_m lower than demonstrated, or with the tool drop_force_n "
        "lighter, goes on down the way it went in, at probe_speed, until it touches (the part "
        "is seated: done) or has gone this far (no_contact; part_dropped for a lighter tool); "
        "none: no probe, and the end says that nothing was touched", unit="m",
        positive=True)  # fmt: skip
    probe_speed: float = setting(0.005, "how fast the probe of probe_depth_m goes down",
                                 unit="m/s", positive=True)  # fmt: skip
    contact_force_n: float | None = setting(
        None, "|F| that counts as the first contact (none: half the demonstrated contact "
        "stage's mean force)", unit="N", positive=True)  # fmt: skip
    progress_slack_s: float | None = setting(
        2.0, "the phase this long past the demonstrated end of the sensed stage (demonstration "
        "seconds), the stage sensed that long and the tool held progress_gap_m from the "
        "setpoint, is a task that stopped progressing: a failure, named by its cause (none: "
        "not judged)", unit="s", positive=True)  # fmt: skip
    progress_gap_m: float = setting(0.005, "how far the setpoint must have left the tool for a "
                                           "stage to have stalled (progress_slack_s)", unit="m",
                                    positive=True)  # fmt: skip
    drop_force_n: float | None = setting(
        1.0, "before any contact, a tared force this large pointing up, steady for "
        "drop_hold_s, is a tool grown lighter: the part left the gripper (part_dropped; none: "
        "not judged); at the goal, after a contact, it starts the probe of probe_depth_m",
        unit="N", positive=True)  # fmt: skip
    drop_hold_s: float = setting(0.5, "how long the upward force must stay steady for "
                                      "drop_force_n", unit="s", positive=True)  # fmt: skip
    slip_depth_m: float | None = setting(
        0.008, "in the replay or a search, the tool this far down while it presses straight "
        "down over the contact force on every tick is a part that slid up in the gripper "
        "(part_slipped; none: not judged)", unit="m", positive=True)  # fmt: skip
    strategy: str = setting("auto", "the recovery rule: auto (the tilt search for a wedged "
                                    "part, else the rotational search when the failure's sample "
                                    "has a torque, else the model's), model, or a name of "
                                    "tadmp.core.recovery.STRATEGIES")  # fmt: skip
    max_angular_speed: float = setting(1.0, "bound on the commanded orientation's rate",
                                       unit="rad/s", positive=True)  # fmt: skip
    follow_orientation: bool = setting(True, "command the learnt orientation (false: hold the "
                                             "first observed)")  # fmt: skip


@dataclass(frozen=True)
class SimConfig(_Kwargs):
    """The simulated set-up (MuJoCo)."""

    robot: str = setting("scene", "the simulated robot: tadmp's own floating wrist (scene), or a "
                                  "robosuite arm under robosuite's controller (the arm extra, "
                                  "docs/arms.md)", choices=("scene", "panda", "ur5e"))  # fmt: skip
    friction: float = setting(0.3, "sliding friction of peg and fixture", positive=True)
    noise_n: float = setting(0.05, "force sensor noise (std)", unit="N")
    torque_noise_nm: float = setting(0.003, "torque sensor noise (std)", unit="N m")
    seed: int = setting(1, "noise seed")
    rate_hz: float = setting(1000.0, "physics and publishing rate", unit="Hz", positive=True)
    fixture_dz_mm: float = setting(0.0, "the fixture's height from the demonstrated one "
                                        "(+ up, - down; the robot is not told)", unit="mm")  # fmt: skip
    debris_mm: float | None = setting(None, "debris blocks the hole this far below its top "
                                            "(none: a clear hole)", unit="mm", positive=True)  # fmt: skip
    peg: bool = setting(True, "the gripper holds the peg (off: an empty gripper)")
    roll_deg: float = setting(0.0, "grasp tilt of the peg about the tool's x axis", unit="deg")
    pitch_deg: float = setting(0.0, "grasp tilt of the peg about the tool's y axis", unit="deg")
    press_limit_n: float | None = setting(None, "the scene's controller clips its force along z "
                                                "at this (none: no limit); with a grasp offset "
                                                "past the clearance the part rests on the rim, "
                                                "pressing no harder", unit="N",
                                          positive=True)  # fmt: skip
    drop_s: float | None = setting(None, "the part drops from the gripper this long into the "
                                         "execution: its weight leaves the flange sensor and "
                                         "nothing touches it (none: it stays)", unit="s",
                                   positive=True)  # fmt: skip
    grip_n: float | None = setting(None, "the fingers hold the part along its axis against a "
                                         "push this large beyond its weight; a harder one slides "
                                         "it up in them (none: a rigid grasp)", unit="N",
                                   positive=True)  # fmt: skip


@dataclass(frozen=True)
class NodeConfig(_Kwargs):
    """The ROS 2 node around the executor (:mod:`tadmp.ros2.node`); its parameters are these
    and the executor settings named in :data:`tadmp.ros2.parameters.EXECUTOR_PARAMETERS`."""

    model_path: str = setting("", "the model file (tadmp ros2 run MODEL sets it)")
    goal: tuple[float, ...] = setting((), "goal x, y, z of this execution (empty: the model's)",
                                      unit="m")  # fmt: skip
    workspace: tuple[float, ...] = setting((), "allowed setpoints: x, y, z lower then upper "
                                               "bound (empty: none)", unit="m")  # fmt: skip
    command_mode: str = setting("pose", "the command topic: target_frame (pose) or target_twist "
                                        "(twist)", choices=("pose", "twist"))  # fmt: skip
    rate_hz: float = setting(1000.0, "control rate", unit="Hz", positive=True)
    autostart: bool = setting(False, "start at the first samples, without the start service")
    exit_on_finish: bool = setting(False, "end the node when the execution is done or aborted")
    frame_id: str = setting("", "the commands' frame_id (empty: the incoming pose's)")
    sensor_qos: str = setting("reliable", "the sensor subscriptions' QoS",
                              choices=("reliable", "best_effort"))  # fmt: skip
    stats_window: int = setting(4096, "ticks behind the rate and latency statistics",
                                positive=True)  # fmt: skip
    wrench_frame: str = setting("world", "the wrench's frame: world, or a sensor frame on the "
                                         "tool", choices=("world", "tool"))  # fmt: skip
    sensor_rotation: tuple[float, ...] = setting((0.0, 0.0, 0.0, 1.0), "the sensor frame's "
                                                 "orientation in the TCP frame, x, y, z, w")  # fmt: skip
    sensor_offset_m: tuple[float, ...] = setting((0.0, 0.0, 0.0), "the sensor origin in the TCP "
                                                 "frame: the torque is moved to the TCP",
                                                 unit="m")  # fmt: skip
    tool_mass_kg: float = setting(0.0, "mass below the sensor, compensated", unit="kg")
    tool_com_m: tuple[float, ...] = setting((0.0, 0.0, 0.0), "its centre of mass in the sensor "
                                            "frame", unit="m")  # fmt: skip
    tare_on_start: bool | None = setting(None, "tare the wrench while still before starting "
                                               "(none: with the tool frame)")  # fmt: skip
    tare_s: float = setting(0.2, "the tare's and the start check's window", unit="s",
                            positive=True)  # fmt: skip
    still_m: float = setting(5e-4, "how far the tool may move in that window and still count "
                                   "as standing still", unit="m", positive=True)  # fmt: skip
    use_torque: bool = setting(False, "hand the wrench's torque (about the TCP) to the executor "
                                      "(on by itself when the model needs it)")  # fmt: skip
    twist_timeout_s: float = setting(0.05, "the velocity controller's command timeout: a twist "
                                           "older than this stops its setpoint", unit="s",
                                     positive=True)  # fmt: skip


LEARN = LearnConfig()
EXECUTOR = ExecutorConfig()
SIM = SimConfig()
NODE = NodeConfig()
