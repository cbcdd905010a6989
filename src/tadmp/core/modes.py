"""The executor's modes and every transition between them, in one table.

An execution runs ``replay -> recovery -> replay (resumed) -> done``, or ends ``aborted`` with a reason.
:data:`TRANSITIONS` is the whole machine: each row names the transition (its reason), the modes it
leaves, the mode it enters, the guard (in words: the code that evaluates it is
:class:`tadmp.executor.Executor`) and whether the tool retracts. Within one tick the rows are
checked in the order of the table. ``docs/architecture.md`` prints the table.

The compiled steady tick (:mod:`tadmp.core.tick`) evaluates no transition itself: when a guard
may hold it hands the tick back to the Python executor with a :class:`HandBack` code that says
which rows to check.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

__all__ = [
    "ABORT_REASONS",
    "MODES",
    "OLD_MODE_NAMES",
    "RETRACT_REASONS",
    "TRANSITIONS",
    "HandBack",
    "Mode",
    "Transition",
    "markdown_table",
    "transition",
]


class Mode(IntEnum):
    """Executor modes; the value is the mode's code in the execution log."""

    REPLAY = 0
    """The DMP replays the demonstrated motion (it was named ``dmp`` before 0.2)."""
    RECOVERY = 1
    DONE = 2
    ABORTED = 3

    @property
    def label(self) -> str:
        """The name users see (``status.mode``, the log, the ROS 2 status): ``"replay"``, ..."""
        return self.name.lower()


MODES: tuple[str, ...] = tuple(m.label for m in Mode)
"""Mode names in the order of their codes in the log."""

OLD_MODE_NAMES = {"dmp": Mode.REPLAY.label}
"""Mode names of earlier releases, as logs written then carry them."""


@dataclass(frozen=True)
class Transition:
    """One row of the mode machine."""

    reason: str
    """Its name: the abort reason for a transition into ``aborted``, else the event kind."""
    source: frozenset[Mode]
    target: Mode
    guard: str
    """When it fires, in words."""
    retract: bool = False
    """Into ``aborted``: back off ``retract_m`` along +z (else hold position)."""


_D, _R, _A = Mode.REPLAY, Mode.RECOVERY, Mode.ABORTED
_RUNNING = frozenset({_D, _R})

TRANSITIONS: tuple[Transition, ...] = (
    Transition("workspace", frozenset({_D}), _A,
               "first tick: the goal lies outside the workspace"),
    Transition("sensor_timeout", _RUNNING, _A,
               "the streams are silent for more than resume_timeout_s: a finite sample arrives "
               "that late, or the adapter's watchdog (Executor.silent) says so. A shorter stall "
               "beyond sensor_timeout_s holds position and then resumes where it held"),
    Transition("sensor_fault", _RUNNING, _A,
               "samples stay non-finite for more than sensor_timeout_s (shorter: hold position)"),
    Transition("force_limit", _RUNNING, _A,
               "|F| > force_limit_n (the executor's limit, or the recovery strategy's own)",
               retract=True),
    Transition("part_dropped", frozenset({_D}), _A,
               "before any contact, the tared force points up by drop_force_n or more and stays "
               "steady for drop_hold_s (within 15 mm above the demonstrated contact's height, "
               "where a raised fixture under a setpoint at rest reads the same, once the "
               "replay paused and a probe down to contact_tolerance_m under that height met "
               "nothing), or after a contact the tool reads that much lighter at the goal and "
               "the probe probe_depth_m below it meets nothing: the tool grew lighter, the part "
               "left the gripper (or the sensor drifted); no contact search starts",
               retract=True),
    Transition("fixture_displaced", frozenset({_D}), _A,
               "the first contact (|F| over the contact force) is more than "
               "contact_tolerance_m higher than the demonstrated contact's height above the "
               "goal (within 15 mm: beyond, it is left to the detector): the fixture is "
               "displaced or an obstacle is in the way; no contact search starts",
               retract=True),
    Transition("no_contact", frozenset({_D}), _A,
               "the detector or the progress watch flags a failure before any contact, "
               "(contact_wait_s set) no contact that long after the phase passed the "
               "demonstrated contact, or no seat found by the probe probe_depth_m below the goal "
               "(nothing touched before, or a first contact lower than demonstrated): the part "
               "is missing or the fixture is lower than demonstrated; no contact search starts",
               retract=True),
    Transition("part_slipped", _RUNNING, _A,
               "in the replay or a search, the tool goes more than slip_depth_m down while it "
               "presses straight down (F_z over the contact force, at least 0.9 |F|) on every "
               "tick: the part slid up in the gripper (or what it rests on gave way); no contact "
               "search starts, and a running one ends",
               retract=True),
    Transition("free_space_failure", frozenset({_D}), _A,
               "the detector flags a failure while the replay is in the demonstration's first "
               "stage (free flight), recovery on: a biased sensor or a collision, not a jam; no "
               "contact search starts, the setpoint holds"),
    Transition("blocked", frozenset({_D}), _A,
               "the detector or the progress watch flags a failure outside the grace period "
               "with the tool more than jam_depth_m below its first contact and above the goal, "
               "going down no faster than done_speed, recovery on, and no side force of "
               "wedge_ratio |F| (or a rule that frees no wedge): a jam inside the hole (blocked "
               "by debris); no search starts. A tool still going down there is no jam: the "
               "replay goes on (a part sliding in the gripper; part_slipped names it)",
               retract=True),
    Transition("repeated_failure", frozenset({_D}), _A,
               "the detector flags a failure outside the grace period after max_recoveries "
               "recoveries", retract=True),
    Transition("failure", frozenset({_D}), _R,
               "the detector flags a failure outside the grace period, or the progress watch "
               "does (the phase more than progress_slack_s past the demonstrated end of the "
               "sensed stage), recovery on: the DMP "
               "pauses and the recovery strategy starts (recovery off: an event, the DMP goes on); "
               "also settle_s after the phase ran out short of the goal: a part more than "
               "jam_depth_m below its first contact pressing with a side force of wedge_ratio "
               "|F| or more is wedged, and the auto rule starts the tilt search (so does a "
               "wedged part flagged deep in the hole)"),
    Transition("recovered", frozenset({_R}), _D,
               "the strategy ends 'aligned': the resume policy restarts the DMP and a grace "
               "period starts"),
    Transition("radius_exhausted", frozenset({_R}), _A,
               "the strategy ends 'radius_exhausted': the search covered its whole range",
               retract=True),
    Transition("search_bound", frozenset({_R}), _A,
               "the strategy ends 'search_bound': its setpoint or the measured position left the "
               "travel bound around where it started (a force bias or an obstacle)",
               retract=True),
    Transition("sweep_exhausted", frozenset({_R}), _A,
               "the strategy ends 'sweep_exhausted': the rotational search swept its whole yaw "
               "range, centred by the contact torque, without the part dropping in",
               retract=True),
    Transition("timeout", frozenset({_R}), _A,
               "the strategy ends 'timeout': its time budget ran out", retract=True),
    Transition("done", frozenset({_D}), Mode.DONE,
               "the phase has run out, the depth is short of the goal by less than "
               "goal_tolerance_m (or past it), the lateral position within "
               "lateral_tolerance_m and the speed under 5 mm/s"),
    Transition("goal_not_reached", frozenset({_D}), _A,
               "settle_s after the phase ran out, not done, and no wedged part to free (see "
               "failure), or no recovery left", retract=True),
    Transition("stopped", _RUNNING, _A,
               "halt() from outside the loop (the ROS 2 stop service)"),
)  # fmt: skip

_BY_REASON = {tr.reason: tr for tr in TRANSITIONS}

ABORT_REASONS: tuple[str, ...] = tuple(tr.reason for tr in TRANSITIONS if tr.target is _A)
RETRACT_REASONS: frozenset[str] = frozenset(tr.reason for tr in TRANSITIONS if tr.retract)


def transition(reason: str) -> Transition:
    """The row named ``reason``; a ``KeyError`` names the valid ones."""
    try:
        return _BY_REASON[reason]
    except KeyError:
        raise KeyError(f"no transition {reason!r}; transitions: {list(_BY_REASON)}") from None


def markdown_table() -> str:
    """:data:`TRANSITIONS` as the Markdown table of ``docs/architecture.md``."""
    rows = ["| reason | from | to | retract | when |", "|---|---|---|---|---|"]
    for tr in TRANSITIONS:
        source = ", ".join(m.label for m in Mode if m in tr.source)
        guard = tr.guard.replace("|", "\\|")
        retract = "yes" if tr.retract else "no"
        rows.append(f"| `{tr.reason}` | {source} | {tr.target.label} | {retract} | {guard} |")
    return "\n".join(rows)


class HandBack(IntEnum):
    """Why the compiled steady tick handed a tick back to the Python executor (its negative
    return codes), and which rows of :data:`TRANSITIONS` the Python tick then checks."""

    INPUT = -1
    """Stale, non-finite or late sample; nothing changed yet: ignore it, hold, or
    ``sensor_timeout`` / ``sensor_fault``."""
    FORCE_LIMIT = -2
    """After perception: ``|F|`` over the executor's limit: ``force_limit``."""
    FAILURE = -3
    """After perception: a failure outside the grace period, the detector's or the progress
    watch's (the phase past the sensed stage's limit): ``failure``, ``repeated_failure``,
    ``no_contact``, ``blocked`` (or an event with recovery off)."""
    SEARCH_END = -4
    """After perception: the recovery strategy's step would end the search (its state is left
    untouched): ``recovered`` or the strategy's end reason."""
    PHASE_END = -5
    """After the DMP step: the phase has run out: ``done``, or settling towards
    ``goal_not_reached``."""
    CONTACT = -6
    """After perception, while the contact watch waits for the first contact: ``|F|`` reached
    the contact force or the payload watch's force, or the phase passed the contact's deadline:
    ``part_dropped``, ``fixture_displaced``, ``no_contact``, or the watch ends."""
    STAGE_BACK = -7
    """After perception: the sequenced stage went back (:mod:`tadmp.core.sequence`): the event
    ``stage_back``, then the rest of the tick."""
    SLIPPED = -8
    """After perception, in the replay or a search: the tool went down ``slip_depth_m`` under a
    press straight down (:mod:`tadmp.executor.slip`): ``part_slipped``."""
    ENTERED = -9
    """After perception, in the replay: the part stayed low in the hole's mouth without a press
    before the demonstrated insertion (:mod:`tadmp.executor.entry`): ``entered``."""
