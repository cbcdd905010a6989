"""The supervisor: the one place where the execution's mode changes.

Every transition of :data:`tadmp.core.modes.TRANSITIONS` is taken here, by :meth:`Supervisor.go`,
which checks it against the table. The guards are evaluated in the order of the table's rows: the
force limit, the payload (``part_dropped``), the first contact (``fixture_displaced``,
``no_contact``), the slip (``part_slipped``), then a failure, flagged
by the detector or by the progress watch (a stage that outlasts the demonstrated one on the DMP's
clock), and named by its cause (``free_space_failure``, ``no_contact`` before any contact,
``blocked``, ``repeated_failure``, or ``failure`` and a search), then the mode's own rows (the
search's end, the done test). The parts report; the supervisor decides.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from tadmp.core.modes import Mode, transition
from tadmp.core.recovery import ALIGNED, ResumePlan, ResumePolicy
from tadmp.executor.contact import ContactWatch
from tadmp.executor.entry import EntryWatch
from tadmp.executor.logwriter import LogWriter
from tadmp.executor.motion import Motion
from tadmp.executor.orientation import OrientationCommander
from tadmp.executor.payload import PayloadWatch
from tadmp.executor.perception import Percept
from tadmp.executor.probe import SeatProbe
from tadmp.executor.progress import ProgressWatch
from tadmp.executor.recovery import Recovery
from tadmp.executor.slip import SlipWatch
from tadmp.types import ExecutorStatus

if TYPE_CHECKING:
    from tadmp.model import TaskModel

__all__ = ["Supervisor"]

FloatArray = NDArray[np.float64]

REPLAY, RECOVERY, DONE, ABORTED = (m.label for m in Mode)
_MODE = {m.label: m for m in Mode}


class Supervisor:
    """Decides every mode transition of one execution and keeps its status.

    Parameters
    ----------
    model : TaskModel
    motion, orientation, recovery, writer
        The parts it drives: the setpoint retracts, the DMP pauses and resumes, a search starts
        and turns the tool, events go to the log.
    contact : ContactWatch
        Where the first contact should come; the supervisor asks it on a due tick.
    progress : ProgressWatch
        Whether the sensed stage has outlasted the demonstrated one; told the sensed stage each
        tick, asked with the detector's flag.
    payload : PayloadWatch
        Whether the part has left the gripper; asked while the contact watch waits.
    slip : SlipWatch
        Whether the part has slid in the gripper; told every tick whether the replay runs.
    probe : SeatProbe
        The guarded move down from a goal reached with nothing touched, or after a first
        contact lower than demonstrated; started by the done test.
    recover : bool
        Run a recovery strategy on a failure (else the failure is an event and the DMP goes on).
    force_limit_n, max_recoveries, retract_m, grace_s
        As :class:`~tadmp.executor.Executor` documents them.
    stage_events : bool
        Going back a sensed stage is the event ``stage_back`` (off where the sensed stage is the
        classifier's of each sample, which goes back and forth).
    entry : EntryWatch or None
        Whether the part entered the hole before the demonstrated insertion; told every replay
        tick (None: no such rule).
    """

    def __init__(
        self,
        model: TaskModel,
        motion: Motion,
        orientation: OrientationCommander,
        recovery: Recovery,
        writer: LogWriter,
        contact: ContactWatch,
        progress: ProgressWatch,
        payload: PayloadWatch,
        slip: SlipWatch,
        probe: SeatProbe,
        *,
        recover: bool,
        force_limit_n: float,
        max_recoveries: int,
        retract_m: float,
        grace_s: float,
        stage_events: bool = True,
        entry: EntryWatch | None = None,
    ) -> None:
        self._stage_events = stage_events
        self._motion = motion
        self._orientation = orientation
        self._recovery = recovery
        self._writer = writer
        self._contact = contact
        self._progress = progress
        self._payload = payload
        self._slip = slip
        self._probe = probe
        self._entry = entry
        self._hover_note = ""  # the payload watch's words when it began a probe in flight
        self._names = model.stage_names
        self._stage_starts = model.stage_starts
        self._recover = recover
        self._force_limit_n = force_limit_n
        self._max_recoveries = max_recoveries
        self._retract_m = retract_m
        self._resume_policy = ResumePolicy(model.resume_stage, grace_s)
        self.status = ExecutorStatus(stage=model.stage_names[0],
                                     recovery_strategy=recovery.strategy.name)  # fmt: skip
        self.t0 = 0.0
        """When the execution started (s)."""
        self.grace_until = -math.inf
        """Failures before this time (s) are not acted on (after a search found the hole)."""
        self._failure_stage = 0
        self._failure_said = False  # with recovery off, the first failure's event

    # ------------------------------------------------------------------ the mode machine
    @property
    def mode(self) -> str:
        return self.status.mode

    @property
    def finished(self) -> bool:
        return self.status.mode in (DONE, ABORTED)

    def go(self, t: float, reason: str, message: str) -> None:
        """Take the transition ``reason`` of :data:`tadmp.core.modes.TRANSITIONS` now."""
        tr = transition(reason)
        mode = _MODE[self.status.mode]
        if mode not in tr.source:
            raise RuntimeError(f"transition {reason!r} from mode {mode.label!r} is not in the mode "
                               f"table (it leaves {sorted(m.label for m in tr.source)})")  # fmt: skip
        self.status.mode = tr.target.label
        if tr.target is not Mode.ABORTED:
            self.event(t, reason, message)
            return
        self._probe.reset()  # an abort ends a probe that runs
        self.status.abort_reason = reason
        self.status.message = message
        if tr.retract:
            self._motion.retract(self._retract_m)
        self._writer.event(t, "aborted", message)

    def event(self, t: float, kind: str, message: str) -> None:
        """Something to say that changes no mode: the status's message and a log event."""
        self.status.message = message
        self._writer.event(t, kind, message)

    def begin(self, t: float, goal: FloatArray, workspace: FloatArray | None) -> None:
        """The first observation at ``t`` (s): the execution starts, unless ``goal`` (P,) lies
        outside the ``workspace`` (2, P)."""
        self.t0 = t
        self.status.message = "executing the demonstrated motion"
        if workspace is not None:
            lo, hi = workspace
            if np.any(goal < lo) or np.any(goal > hi):
                self.go(t, "workspace", f"the goal {np.round(goal, 4).tolist()} m is outside "
                        f"the workspace {workspace.tolist()}")  # fmt: skip

    # ---------------------------------------------------------------------- one tick
    def act(
        self,
        t: float,
        dt: float,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        percept: Percept,
        torque: FloatArray | None,
    ) -> FloatArray:
        """The tick after perception: the rows of the table in their order; the target (P,)."""
        self._sense_stage(t, percept.stage)
        dmp_time = self._motion.dmp.time
        self._progress.note(percept.stage, dmp_time)
        if self.status.mode in (REPLAY, RECOVERY) and percept.force_norm > self._force_limit_n:
            self.go(t, "force_limit", f"force {percept.force_norm:.1f} N exceeded the limit of "
                    f"{self._force_limit_n:.0f} N: retracting")  # fmt: skip
        if self.status.mode == REPLAY and self._contact.watching and not self._probe.active:
            note = self._payload.judge(t, dt, f)
            if note is not None:
                self._detected(t)
                self._on_lighter(t, p, f, note)
        at_goal_probe = self._probe.active and self._motion.dmp.finished  # its touch is its own
        if (self.status.mode == REPLAY and not at_goal_probe
                and self._contact.due(self._motion.dmp.time, percept.force_norm)):  # fmt: skip
            verdict = self._contact.judge(float(p[2]), percept.force_norm, self._motion.phase_s)
            if verdict is not None:
                self._detected(t)
                self.go(t, *verdict)
        note = self._slip.note(  # not while the probe goes down under a lighter tool's reading
            self.status.mode in (REPLAY, RECOVERY) and not self._probe.active,
            float(p[2]) if p.shape[0] >= 3 else 0.0,
            f,
        )
        if note is not None:
            self._detected(t)
            self.go(t, "part_slipped", note)
        entry = self._entry
        if (entry is not None and self.status.mode == REPLAY and self._motion.following
                and not self._probe.active
                and entry.note(t, dmp_time, float(p[2]), percept.force_norm)):  # fmt: skip
            self._on_entry(t, p, entry.entered(float(p[2])))
        if self.status.mode == REPLAY and t >= self.grace_until and not self._probe.active:
            # the replay's failures (the probe's contact is its own: the done test judges it)
            gap, stalled = None, False  # the tool's distance from the setpoint, once due on time
            if not self._motion.dmp.finished and self._progress.due(percept.stage, dmp_time):
                gap = float(np.linalg.norm(self._motion.cmd - p))
                stalled = self._progress.held(gap)
            if percept.failure or stalled:
                self._on_failure(t, p, v, f, percept, torque, gap)
        mode = self.status.mode
        if mode == REPLAY:
            target = self._motion.target(dt)
            if self._motion.dmp.finished:
                if self._probe.active:
                    touched = self._probe.touched(percept.force_norm, self._contact.force_n,
                                                  self._payload.force_n or 0.0)  # fmt: skip
                    target = self._probe.target(self._motion.cmd, p, touched)
                self.check_end(t, p, v, f, torque)
            elif self._probe.active:  # in flight, the DMP paused: what holds the tool up
                target = self._hover_tick(t, p)
            return target
        if mode == RECOVERY:
            return self._recovery_tick(t, p, f, torque)
        return self._motion.cmd

    def _on_entry(self, t: float, p: FloatArray, note: str) -> None:
        """The part entered the hole before the demonstrated insertion (:mod:`tadmp.executor.entry`;
        ``note``, the watch's words): the insertion replays from its start right above where the
        part is, holding x-y there, as after a search that found the hole (no offset: nothing was
        searched)."""
        plan = self._resume(t, p, np.zeros(2), self._contact.stage or 0)
        self.event(t, "entered", f"{note}: resuming the demonstrated {self._names[plan.stage]}")

    def _resume(
        self,
        t: float,
        p: FloatArray,
        offset: FloatArray,
        failure_stage: int,
        seated_at: float | None = None,
    ) -> ResumePlan:
        """The replay resumes as the resume policy plans it, the tool at ``p`` (3,) (m) in the
        hole, ``offset`` (2,) (m) from where the replay paused: the DMP, the progress watch's
        stage and a grace period; the plan."""
        motion = self._motion
        p_dmp = motion.in_dmp_frame(p)
        plan = self._resume_policy.plan(
            stage_names=self._names, stage_starts=self._stage_starts,
            failure_stage=failure_stage, p_dmp=p_dmp, dmp_goal=motion.dmp.goal,
            p_world=p, offset=offset, seated_at=seated_at,
        )  # fmt: skip
        motion.resume(p_dmp, plan)
        self._progress.resumed(plan.stage)
        self.grace_until = t + plan.grace_s
        return plan

    def _on_lighter(self, t: float, p: FloatArray, f: FloatArray, note: str) -> None:
        """The payload watch's flag in flight, nothing touched yet (``note``, its words): near
        the demonstrated contact's height a fixture set higher, under a setpoint at rest, holds
        the tool up as much as a part that left makes it lighter, so the DMP pauses and the
        probe goes down to ``contact_tolerance_m`` under that height (:meth:`_hover_tick`);
        elsewhere the part dropped."""
        contact, probe = self._contact, self._probe
        z = float(p[2])
        above, near = contact.height_above(z), contact.near_fixture(z)
        if above is None or not probe.enabled or contact.tolerance_m is None:
            self.go(t, "part_dropped", f"{note}{near}: retracting")
            return
        reach = above + contact.tolerance_m
        self._motion.pause()
        probe.begin(float(self._motion.cmd[2]), self._payload.lighter(f), reach)
        self._hover_note = note
        self.event(t, "probe", f"{note}{near}: the replay paused, probing {1e3 * reach:.1f} mm "
                   f"down, to {1e3 * contact.tolerance_m:.0f} mm under that height, for what "
                   "holds it up")  # fmt: skip

    def _hover_tick(self, t: float, p: FloatArray) -> FloatArray:
        """A tick of the probe in flight (the DMP paused); the target (P,). The contact watch
        judges a contact that comes (``fixture_displaced`` higher than the tolerance; within
        it the replay goes on from the setpoint); nothing by the probe's reach: the part
        left the gripper."""
        probe, contact = self._probe, self._contact
        cmd = self._motion.cmd
        if not contact.watching:  # a contact came, within the tolerance: it held the tool up
            probe.reset()
            self._motion.continue_from_setpoint()
            self.event(t, "probe", f"a contact {1e3 * (float(p[2]) - contact.expected_z):+.1f} mm "
                       "from the demonstrated contact's height held the tool up: the replay "
                       "goes on")  # fmt: skip
            return cmd
        if probe.exhausted(float(cmd[2])):  # the abort ends the probe
            self.go(t, "part_dropped", f"{self._hover_note}; a probe {1e3 * probe.reach_m:.1f} mm down, "
                    f"to {1e3 * (contact.tolerance_m or 0.0):.0f} mm under the demonstrated "
                    "contact's height, met nothing: no raised fixture holds it up: "
                    "retracting")  # fmt: skip
            return cmd
        return probe.target(cmd, p, touched=False)

    def check_end(
        self,
        t: float,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        torque: FloatArray | None = None,
    ) -> None:
        """Once the phase has run out: ``done`` at the goal and at rest, or ``goal_not_reached``
        (a wedged part, recovery on and the rule freeing wedges: a tilt search first); at the
        goal with nothing touched, after a low first contact, or with the tared force ``f``
        (3+,) (N) reading a lighter tool, the probe first (:mod:`tadmp.executor.probe`). Not
        judged in the grace period after a search (one that left the part at the goal's depth
        ends the replay there, and its press on the hole's floor reads as a lighter tool)."""
        if self._probe.active:
            self._probe_end(t, p, v)
            return
        if t < self.grace_until:  # a search just ended here: its press is still on the part
            return
        end = self._motion.end_test(p, v)
        if end is None:
            return
        reason, err = end
        if reason == "done":
            done = (f"insertion complete {t - self.t0:.1f} s after the start ({1e3 * err:.1f} mm "
                    "from the goal)")  # fmt: skip
            probe, contact = self._probe, self._contact
            low = contact.came_lower()
            if probe.enabled and (contact.watching or low is not None):  # feel for the seat
                probe.begin(float(self._motion.cmd[2]))
                why = (f"nothing touched (|F| under {contact.force_n:.1f} N)" if low is None else
                       f"the first contact {1e3 * low:.1f} mm lower than demonstrated")  # fmt: skip
                self.event(t, "probe", f"at the goal {t - self.t0:.1f} s after the start with "
                           f"{why}: probing down for the part's seat, up to "
                           f"{1e3 * (probe.depth_m or 0.0):.0f} mm")  # fmt: skip
                return
            lighter = self._payload.lighter(f) if probe.enabled else None
            if lighter is not None:  # the part's weight gone, or a press on the floor
                probe.begin(float(self._motion.cmd[2]), lighter)
                self.event(t, "probe", f"at the goal {t - self.t0:.1f} s after the start with the "
                           f"tool {lighter:.1f} N lighter, pointing up: probing down, up to "
                           f"{1e3 * (probe.depth_m or 0.0):.0f} mm, for what it presses on, "
                           "else the part has left the gripper")  # fmt: skip
                return
            if self._contact.watching:  # nothing touched, ever, and no probe: say it
                note = self._contact.untouched()
                self._writer.event(t, "untouched", note)
                done += "; but " + note
            self.go(t, "done", done)
        else:
            short = (f"the goal was not reached: {1e3 * err:.1f} mm away "
                     f"{self._motion.settle_s:.0f} s after the motion ended")  # fmt: skip
            share = self._wedged(p, f)
            if (
                share is not None
                and self._recover
                and self.status.recovery_attempts < self._max_recoveries
            ):
                self._detected(t)
                self._start_search(t, p, torque, len(self._names) - 1, short + self._wedge_words(
                    p, f, share), wedged=True)  # fmt: skip
                return
            self.go(t, "goal_not_reached", short + ": retracting")

    def _probe_end(self, t: float, p: FloatArray, v: FloatArray) -> None:
        """The probe's tick: ``no_contact`` once it has gone its depth with nothing touched;
        ``done`` once it touched, the setpoint is back where it touched, and the tool is at
        rest."""
        probe, contact = self._probe, self._contact
        seat = probe.seat_z
        if seat is None:
            if probe.exhausted(float(self._motion.cmd[2])):
                lighter = probe.lighter_n
                probe.reset()
                self._detected(t)
                if lighter is None:
                    self.go(t, *contact.unseated(probe.depth_m or 0.0))
                else:
                    self.go(
                        t,
                        "part_dropped",
                        self._payload.left_after_contact(lighter, probe.depth_m or 0.0),
                    )
            return
        if not probe.released(float(self._motion.cmd[2])):
            return
        if math.sqrt(float(v @ v)) >= self._motion.done_speed:
            return
        lighter = probe.lighter_n
        touch = f"|F| {probe.touch_n(contact.force_n, self._payload.force_n or 0.0):.1f} N"
        probe.reset()
        below = self._motion.inward * (seat - float(self._motion.feature_goal[2]))
        low = contact.came_lower()
        if lighter is not None:  # a press read as a lighter tool: it grew as the probe went on
            self.go(t, "done", f"insertion complete {t - self.t0:.1f} s after the start; the tool "
                    f"read {lighter:.1f} N lighter at the goal, and the probe's press grew to "
                    f"{touch} {1e3 * abs(below):.1f} mm {'below' if below >= 0 else 'above'} it: "
                    "the part rests on what is under it (a press, not a part that left)")  # fmt: skip
            return
        before = ("nothing was felt until" if low is None else
                  f"after a first contact {1e3 * low:.1f} mm lower than demonstrated,")  # fmt: skip
        self.go(t, "done", f"insertion complete {t - self.t0:.1f} s after the start; {before} the "
                f"probe touched {1e3 * below:.1f} mm below the goal ({touch}): the part is seated "
                "there, on the hole's floor or on a fixture that much lower than "
                "demonstrated")  # fmt: skip

    def _on_failure(
        self,
        t: float,
        p: FloatArray,
        v: FloatArray,
        f: FloatArray,
        percept: Percept,
        torque: FloatArray | None,
        gap: float | None = None,
    ) -> None:
        """A failure outside the grace period, flagged by the detector (``percept.failure``) or
        else by the progress watch (the tool ``gap`` m from the setpoint): named by its cause,
        or an event with recovery off. A failure that would be a jam inside the hole with the
        tool still going down (:meth:`_going_down`) waits: the replay goes on."""
        if self._recover and self._going_down(p, v, f):
            return
        st = self.status
        k = percept.stage
        into = t - self.t0
        self._detected(t)
        if percept.failure:
            what = (f"contact failure detected {into:.1f} s into the execution during "
                    f"{self._names[k]} (force distance {percept.distance:.1f} > threshold "
                    f"{percept.threshold:.1f})")  # fmt: skip
        else:
            what = (f"{self._progress.describe(k, self._motion.dmp.time, gap or 0.0)}, {into:.1f} s "
                    f"into the execution, at |F| {percept.force_norm:.1f} N")  # fmt: skip
        if not self._recover:
            if not self._failure_said:
                self.event(t, "failure", what + "; recovery is off, continuing the DMP")
                self._failure_said = True
            return
        phase_s = self._motion.phase_s
        free_until = float(self._stage_starts[1])  # a model has two stages or more
        if phase_s < free_until:  # nothing was touched here, whatever a biased force says
            self.go(t, "free_space_failure",
                    what + f": the demonstration was still in free space ({self._names[0]}, "
                    f"until {free_until:.1f} s; the replay is at {phase_s:.1f} s), so this is no "
                    "jam: check the force sensor (tare, bias, frame) or look for a collision; "
                    "holding")  # fmt: skip
            return
        contact = self._contact
        z = float(p[2]) if p.shape[0] == 3 else math.nan
        if contact.watching and not percept.failure:  # held back under the contact force
            contact.touched(z)  # something holds the tool: a contact, if a light one
        if contact.watching:  # nothing touched yet: no contact search in empty space
            self.go(t, *contact.absent(phase_s))
            return
        share = self._wedged(p, f)
        if share is None and contact.jammed_inside(z):
            below = contact.depth_below_contact(z) or 0.0
            why = ("blocked under the part, which presses straight down" if self._judges_wedges
                   else "blocked, or the part wedged")  # fmt: skip
            self.go(t, "blocked",
                    what + f", {1e3 * below:.1f} mm below the first contact: a jam inside the "
                    f"hole ({why}), which no lateral search frees: retracting")  # fmt: skip
            return
        if st.recovery_attempts >= self._max_recoveries:
            self.go(t, "repeated_failure",
                    what + f" after {st.recovery_attempts} recoveries: retracting")  # fmt: skip
            return
        if share is not None:
            cause = self._wedge_words(p, f, share)
        elif percept.failure:
            cause = ""
        else:
            cause = (": the part rests on the fixture without going in, pressing no harder "
                     "than demonstrated (misaligned on the rim)")  # fmt: skip
        self._start_search(t, p, torque, k, what + cause, wedged=share is not None)

    def _going_down(self, p: FloatArray, v: FloatArray, f: FloatArray) -> bool:
        """A failure here would be a jam inside the hole (:meth:`ContactWatch.jammed_inside
        <tadmp.executor.contact.ContactWatch.jammed_inside>`, no wedge) but the tool still goes
        down, faster than ``done_speed``: nothing stops it, so it is no jam. A part sliding up in
        the gripper under the press reads so (the slip watch names it); a blocked part stops."""
        if p.shape[0] != 3 or not self._contact.jammed_inside(float(p[2])):
            return False
        return float(v[2]) < -self._motion.done_speed and self._wedged(p, f) is None

    def _wedged(self, p: FloatArray, f: FloatArray) -> float | None:
        """The side force's share of ``|F|`` of a wedged part (:meth:`ContactWatch.wedged`),
        where the recovery rule frees wedges; else None."""
        if not self._recovery.frees_wedges or p.shape[0] != 3:
            return None
        return self._contact.wedged(float(p[2]), f)

    @property
    def _judges_wedges(self) -> bool:
        """A wedged part is told from a blocked one: the rule frees wedges and the contact watch
        judges them (``wedge_ratio``)."""
        return self._recovery.frees_wedges and self._contact.wedge_ratio is not None

    def _wedge_words(self, p: FloatArray, f: FloatArray, share: float) -> str:
        """What a wedged part's flag says: how deep, and the side force."""
        below = self._contact.depth_below_contact(float(p[2])) or 0.0
        return (f", {1e3 * below:.1f} mm below the first contact with a side force of "
                f"{math.hypot(float(f[0]), float(f[1])):.1f} N ({100 * share:.0f} % of |F|): the "
                "part is wedged between the walls (a tilted grasp), not blocked under it")  # fmt: skip

    def _start_search(
        self,
        t: float,
        p: FloatArray,
        torque: FloatArray | None,
        stage: int,
        what: str,
        *,
        wedged: bool,
    ) -> None:
        """The DMP pauses and the strategy the rule chooses starts (the failure in ``stage``,
        ``what`` its words)."""
        self.status.recovery_attempts += 1
        self._motion.pause()
        self._failure_stage = stage
        strategy = self._recovery.choose(torque is not None, wedged=wedged)
        self.status.recovery_strategy = strategy.name
        self._orientation.start_search()
        strategy.start(t, p, float(self._motion.cmd[2]))
        self.go(t, "failure", what + f"; pausing the DMP and starting a {strategy.name} search")

    def _sense_stage(self, t: float, k: int) -> None:
        """The sensed stage is ``k``: going back a stage is the event ``stage_back`` (the
        status's message stays what it was)."""
        st = self.status
        name = self._names[k]
        if self._stage_events and st.stage in self._names and k < self._names.index(st.stage):
            self._writer.event(t, "stage_back", f"the sensed stage went back from {st.stage} to "
                               f"{name} {t - self.t0:.1f} s into the execution")  # fmt: skip
        st.stage = name

    def _detected(self, t: float) -> None:
        """A failure at ``t`` (s): the status says when the first was found."""
        st = self.status
        if not st.failure_detected:
            st.failure_detected = True
            st.detection_time_s = t - self.t0

    def _recovery_tick(
        self, t: float, p: FloatArray, f: FloatArray, torque: FloatArray | None
    ) -> FloatArray:
        """One tick of the recovery strategy; its end takes ``recovered`` or its end reason."""
        strategy = self._recovery.strategy
        res = strategy.step(t, p, f, torque)
        self._orientation.aim(res.yaw, res.tilt)
        if not res.done:
            return res.position
        st = self.status
        st.recovery_duration_s += strategy.elapsed
        motion = self._motion
        if res.reason == ALIGNED:
            offset = strategy.offset
            st.recovery_radius_m = float(np.hypot(*offset))
            st.recovery_succeeded = True
            st.recovery_offset_m = [float(offset[0]), float(offset[1])]
            st.recovery_yaw_deg = math.degrees(res.yaw)
            seated = motion.dmp.duration_ if motion.at_depth(p) else None
            plan = self._resume(t, p, offset, self._failure_stage, seated)
            then = (f"resuming the demonstrated {self._names[plan.stage]}" if seated is None else
                    "the part is at the goal's depth: the replay ends there")  # fmt: skip
            self.go(t, "recovered", f"{strategy.describe(ALIGNED)}; {then}")
            return p.copy()
        reason = res.reason or "timeout"
        st.recovery_radius_m = float(strategy.evidence().get("radius_m", 0.0))
        st.recovery_succeeded = False
        st.error = strategy.failure(reason)
        self.go(t, reason, f"{strategy.describe(reason)}: retracting")
        return motion.cmd

    # ---------------------------------------------------------------- the streams
    def stalled(self, t: float, gap_s: float, resume_timeout_s: float, what: str) -> bool:
        """No sample for ``gap_s`` (s) beyond the sensor timeout: ``sensor_timeout`` past
        ``resume_timeout_s`` (True), else the status says the execution holds (False)."""
        if gap_s > resume_timeout_s:
            self.go(t, "sensor_timeout", f"no {what} for {1e3 * gap_s:.0f} ms (limit "
                    f"{1e3 * resume_timeout_s:.0f} ms to resume): holding position")  # fmt: skip
            return True
        return False

    def resumed(self, t: float, gap: float, lost: float, resume_timeout_s: float) -> None:
        """The streams came back after ``gap`` (s): the DMP or the search goes on from where it
        held, ``lost`` (s) of the search's clock and of the grace period skipped."""
        if self.status.mode == REPLAY:
            self._motion.resume_after_stall()
        elif self.status.mode == RECOVERY:
            self._recovery.strategy.skip(lost)
        self.grace_until += lost
        self.status.stalls += 1
        self.event(t, "resumed", f"resumed after a {1e3 * gap:.0f} ms gap in the sensor data "
                   f"(limit {1e3 * resume_timeout_s:.0f} ms)")  # fmt: skip

    # ------------------------------------------------------------ the fused tick's slots
    def packed_state(self) -> dict[str, float]:
        """The inputs of the fused tick that the supervisor holds: the grace period's end, the
        mode's log code, and whether a failure is still acted on (``failure_quiet`` 1: recovery
        is off and the first failure's event is said, so :meth:`_on_failure` does nothing more)."""
        quiet = not self._recover and self._failure_said
        return {"grace": self.grace_until, "mode": float(_MODE[self.status.mode].value),
                "failure_quiet": float(quiet)}  # fmt: skip
