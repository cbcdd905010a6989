"""The supervisor's rules, each on its own: the force limit, a failure's three outcomes, the
grace period, recovery off, and the table's refusal of a transition it does not hold."""

import numpy as np
import pytest

from tadmp import Executor
from tadmp.executor.perception import Percept


def _started(model, **kw):
    ex = Executor(model, fast=False, **kw)
    p0 = model.dmp.start_
    from tadmp import Observation

    ex.step(Observation(0.0, p0, np.zeros(3), np.zeros(3)))
    return ex, ex.supervisor


def _percept(failure=False, force=1.0, stage=1):
    return Percept(np.array([0.0, 1.0, 0.0]), stage, 50.0, 10.0, failure, force)


def _into_contact(ex, seconds):
    """Move the replay's phase to ``seconds`` of the demonstration; past the demonstrated
    contact, the tool touched where it is."""
    dmp = ex.motion.dmp
    dmp.set_online_state(time=seconds * ex.tau, x=dmp.position, v=dmp.velocity)
    if seconds >= ex.contact.phase_s:
        ex.contact.touched(float(ex.motion.cmd[2]))


def test_the_force_limit_aborts_and_retracts(model):
    ex, sup = _started(model, force_limit_n=30.0)
    p = ex.motion.cmd.copy()
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=29.9), None)
    assert sup.mode == "replay"
    sup.act(1.5e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=30.0), None)
    assert sup.mode == "replay"  # at the limit: not over it
    sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=30.1), None)
    assert sup.status.abort_reason == "force_limit"
    assert sup.status.message == "force 30.1 N exceeded the limit of 30 N: retracting"
    np.testing.assert_allclose(
        ex.motion.retract_target, p + np.array([0.0, 0.0, ex.config.retract_m])
    )


def test_a_failure_in_free_space_holds_without_a_search(model):
    ex, sup = _started(model)
    _into_contact(ex, 0.5 * float(model.stage_starts[1]))
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.abort_reason == "free_space_failure"
    assert ex.motion.retract_target is None  # holds
    assert "free space" in sup.status.message and sup.status.recovery_attempts == 0
    m = sup.status.message
    assert f"still in free space ({model.stage_names[0]}, " in m
    assert "jam: check the force sensor (tare, bias, frame) or look for a collision; " in m
    assert m.endswith("holding")


def test_free_space_ends_where_the_second_stage_starts(model):
    """The rule is the demonstration's first stage: up to, not at, the second stage's start."""
    start = float(model.stage_starts[1])
    for phase, free in ((start - 1e-3, True), (start, False)):
        ex, sup = _started(model)
        _into_contact(ex, phase)
        assert ex.motion.phase_s == phase
        sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
        assert (sup.status.abort_reason == "free_space_failure") is free, phase


def test_a_failure_in_contact_starts_the_models_search_or_the_rotational_with_a_torque(model):
    for torque, strategy in ((None, "spiral"), (np.zeros(3), "rotational")):
        ex, sup = _started(model)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True),
                torque)  # fmt: skip
        assert sup.mode == "recovery" and sup.status.recovery_strategy == strategy
        assert ex.motion.dmp.paused and sup.status.recovery_attempts == 1
        assert sup.status.detection_time_s == pytest.approx(1e-3)


def test_failures_beyond_max_recoveries_abort(model):
    ex, sup = _started(model, max_recoveries=0)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.abort_reason == "repeated_failure" and ex.motion.retract_target is not None


def test_with_recovery_off_a_failure_is_said_once_and_the_replay_goes_on(model):
    ex, sup = _started(model, recovery=False)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    for i in range(3):
        sup.act(1e-3 * (i + 1), 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3),
                _percept(failure=True), None)  # fmt: skip
    assert sup.mode == "replay" and sup.status.failure_detected
    assert [e.kind for e in ex.log.events].count("failure") == 1


def test_the_grace_period_ignores_failures_until_it_ends(model):
    ex, sup = _started(model)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.grace_until = 0.5
    sup.act(0.499, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.mode == "replay" and not sup.status.failure_detected
    sup.act(0.5, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.mode == "recovery"


def test_a_goal_outside_the_workspace_aborts_at_the_first_tick(model):
    box = np.array([[-2.0, -2.0, 10.0], [2.0, 2.0, 20.0]])
    ex, sup = _started(model, workspace=box)
    assert sup.status.abort_reason == "workspace" and "outside the workspace" in sup.status.message


def test_the_table_refuses_a_transition_from_a_mode_it_does_not_leave(model):
    _, sup = _started(model)
    with pytest.raises(RuntimeError, match="'done' from mode 'recovery'"):
        sup.status.mode = "recovery"
        sup.go(0.0, "done", "")


def test_a_stream_that_comes_back_resumes_the_replay_from_rest_or_the_search_past_the_stall(model):
    ex, sup = _started(model)
    dmp = ex.motion.dmp
    for _ in range(50):  # let the replay pick up speed
        ex.motion.target(1e-3)
    assert np.linalg.norm(dmp.velocity) > 0.0
    sup.grace_until = 1.0
    sup.resumed(2.0, gap=0.15, lost=0.149, resume_timeout_s=0.5)
    np.testing.assert_array_equal(dmp.velocity, 0.0)  # the DMP restarts from rest
    np.testing.assert_allclose(dmp.position, ex.motion.cmd - ex.motion.frame)  # where it held
    assert sup.grace_until == pytest.approx(1.149) and sup.status.stalls == 1
    assert ex.log.events[-1].kind == "resumed" and "150 ms gap" in ex.log.events[-1].message
    # while searching, the search's clock skips the stall and the replay stays paused
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(3.0, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    search = ex.recovery.strategy
    t0 = search.t0
    sup.resumed(3.2, gap=0.2, lost=0.199, resume_timeout_s=0.5)
    assert dmp.paused and sup.mode == "recovery"
    assert search.t0 == pytest.approx(t0 + 0.199)  # the search's clock skipped the stall


class _ScriptedSearch:
    """A search that ends as told: the supervisor's bookkeeping of a search's end on its own."""

    name = "scripted"

    def __init__(self, reason, offset=(0.003, -0.004), yaw=0.25, elapsed=1.5, radius=0.007):
        self.reason, self.offset, self.yaw, self.elapsed = reason, np.array(offset), yaw, elapsed
        self.radius = radius
        self.done = False

    def step(self, t, p, f, torque):
        from tadmp.core.recovery.base import RecoveryStep

        self.torque = torque  # what the supervisor handed on
        return RecoveryStep(p + 1e-3, self.done, self.reason if self.done else None, self.yaw)

    def evidence(self):
        return {"radius_m": self.radius} if self.radius is not None else {}

    def describe(self, reason):
        return f"scripted search ended: {reason}"

    def failure(self, reason):
        from tadmp.errors import RecoveryFailed

        return RecoveryFailed(reason, duration_s=self.elapsed, force_n=0.0, strategy=self.name)


def _searching(model, search):
    ex, sup = _started(model)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.mode == "recovery"
    ex.recovery.strategy = search
    return ex, sup


def test_a_search_that_goes_on_commands_its_setpoint_and_aims_the_tool(model):
    search = _ScriptedSearch("aligned")
    ex, sup = _searching(model, search)
    p = ex.motion.cmd.copy()
    torque = np.array([0.1, -0.2, 0.3])
    target = sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(), torque)
    np.testing.assert_allclose(target, p + 1e-3)
    assert sup.mode == "recovery" and sup.status.recovery_duration_s == 0.0
    np.testing.assert_array_equal(search.torque, torque)  # the search sees the torque


def test_a_search_that_finds_the_hole_records_where_and_resumes_the_replay(model):
    search = _ScriptedSearch("aligned")
    ex, sup = _searching(model, search)
    sup.status.recovery_duration_s = 0.5  # an earlier search's
    search.done = True
    p = ex.motion.cmd.copy()
    goal0 = ex.motion.dmp.goal.copy()
    target = sup.act(2.0, 1e-3, p, np.zeros(3), np.zeros(3), _percept(), None)
    st = sup.status
    np.testing.assert_array_equal(target, p)
    # the replay goes on above where the peg is: the goal moved under it, its height kept
    p_dmp = ex.motion.in_dmp_frame(p)
    np.testing.assert_allclose(ex.motion.dmp.goal[:2], p_dmp[:2], atol=1e-12)
    assert ex.motion.dmp.goal[2] == goal0[2]
    assert sup.mode == "replay" and st.recovery_succeeded and not ex.motion.dmp.paused
    assert st.recovery_duration_s == pytest.approx(2.0)  # the searches' times add up
    assert st.recovery_radius_m == pytest.approx(0.005)
    assert st.recovery_offset_m == pytest.approx([0.003, -0.004])
    assert st.recovery_yaw_deg == pytest.approx(np.degrees(0.25))
    assert sup.grace_until > 2.0
    msg = ex.log.events[-1]
    assert msg.kind == "recovered"
    assert msg.message.startswith("scripted search ended: aligned; resuming the demonstrated ")
    assert msg.message.split()[-1] in model.stage_names


@pytest.mark.parametrize(
    ("reason", "said"), [("sweep_exhausted", "sweep_exhausted"), (None, "timeout")]
)
def test_a_search_that_fails_retracts_with_its_reason(model, reason, said):
    search = _ScriptedSearch(reason, radius=0.012)
    ex, sup = _searching(model, search)
    search.done = True
    p = ex.motion.cmd.copy()
    target = sup.act(2.0, 1e-3, p, np.zeros(3), np.zeros(3), _percept(), None)
    st = sup.status
    assert sup.mode == "aborted" and st.abort_reason == said and st.recovery_succeeded is False
    assert st.recovery_radius_m == pytest.approx(0.012) and st.recovery_duration_s == 1.5
    assert st.error is not None and str(said) in str(st.error)
    assert st.message == f"scripted search ended: {said}: retracting"
    np.testing.assert_allclose(target, ex.motion.cmd)
    assert ex.motion.retract_target is not None  # backs off from the setpoint
    search2 = _ScriptedSearch("sweep_exhausted", radius=None)
    ex, sup = _searching(model, search2)
    search2.done = True
    sup.act(2.0, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.status.recovery_radius_m == 0.0  # a search that reports no radius


def test_a_stall_holds_until_its_limit_then_times_out(model):
    _, sup = _started(model)
    assert not sup.stalled(1.0, 0.5, 0.5, "force")  # at the limit: still holding
    assert sup.mode == "replay"
    assert sup.stalled(1.0, 0.6, 0.5, "force")
    assert sup.status.abort_reason == "sensor_timeout"
    assert sup.status.message == "no force for 600 ms (limit 500 ms to resume): holding position"
    _, sup = _started(model)
    assert sup.stalled(1.0, 2.5, 2.0, "pose")  # milliseconds, not a near multiple
    assert sup.status.message == "no pose for 2500 ms (limit 2000 ms to resume): holding position"


def test_each_resumption_counts_and_says_its_gap_and_limit(model):
    ex, sup = _started(model)
    for i in range(2):
        sup.resumed(1.0 + i, gap=0.15, lost=0.1, resume_timeout_s=0.5)
    assert sup.status.stalls == 2
    assert (
        ex.log.events[-1].message == "resumed after a 150 ms gap in the sensor data (limit 500 ms)"
    )
    assert sup.status.message == ex.log.events[-1].message
    sup.resumed(4.0, gap=1.5, lost=1.4, resume_timeout_s=2.0)
    assert ex.log.events[-1].message == (
        "resumed after a 1500 ms gap in the sensor data (limit 2000 ms)"
    )


# ------------------------------------------------------------------ the contact watch's rows
def test_the_first_contact_off_the_demonstrated_height_aborts_and_retracts(model):
    ex, sup = _started(model)
    _into_contact(ex, 0.9 * float(model.stage_starts[1]))  # before the demonstrated contact
    w = ex.contact
    p = ex.motion.cmd.copy()
    p[2] = w.expected_z + 0.001
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=0.99 * w.force_n), None)
    assert sup.mode == "replay" and w.watching  # under the contact force: not yet a contact
    p[2] = w.expected_z + 0.004  # touched 4 mm higher than demonstrated
    sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=w.force_n), None)
    assert sup.status.abort_reason == "fixture_displaced"
    assert "4.0 mm higher than demonstrated" in sup.status.message
    assert sup.status.failure_detected and sup.status.detection_time_s == pytest.approx(2e-3)
    assert ex.motion.retract_target is not None  # backs off from the setpoint


def test_a_contact_at_the_demonstrated_height_lets_the_replay_go_on(model):
    ex, sup = _started(model)
    _into_contact(ex, 0.9 * float(model.stage_starts[1]))
    p = ex.motion.cmd.copy()
    p[2] = ex.contact.expected_z - 0.001
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=3.0), None)
    assert sup.mode == "replay" and not ex.contact.watching
    assert ex.contact.contact_z == pytest.approx(p[2]) and not sup.status.failure_detected


def test_no_contact_past_the_deadline_aborts_without_a_search(model):
    ex, sup = _started(model, contact_wait_s=2.0)
    dmp = ex.motion.dmp
    dmp.set_online_state(time=ex.contact.deadline - 1e-3, x=dmp.position, v=dmp.velocity)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(force=0.1), None)
    assert sup.mode == "replay"
    dmp.set_online_state(time=ex.contact.deadline, x=dmp.position, v=dmp.velocity)
    sup.act(2e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(force=0.1), None)
    assert sup.status.abort_reason == "no_contact" and sup.status.recovery_attempts == 0
    assert ex.motion.retract_target is not None


def test_a_failure_flagged_before_any_contact_is_no_contact_not_a_search(model):
    ex, sup = _started(model)
    dmp = ex.motion.dmp
    t = ex.tau * (float(model.stage_starts[1]) + 0.5)  # in the contact stage, nothing touched
    dmp.set_online_state(time=t, x=dmp.position, v=dmp.velocity)
    ex.contact.force_n = 1e9  # the failure comes from the distance alone, under any contact
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.abort_reason == "no_contact" and sup.status.recovery_attempts == 0


def test_a_failure_deep_in_the_hole_is_blocked_and_one_near_the_rim_searches(model):
    for depth, outcome in ((0.006, "aborted"), (0.004, "recovery")):
        ex, sup = _started(model)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        p = ex.motion.cmd.copy()
        p[2] = ex.contact.contact_z - depth
        sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(failure=True), None)
        assert sup.mode == outcome
        if outcome == "aborted":
            assert sup.status.abort_reason == "blocked" and sup.status.recovery_attempts == 0
            assert "6.0 mm below the first contact" in sup.status.message


def test_a_failure_deep_in_the_hole_waits_while_the_tool_still_goes_down(model):
    """A jam needs a tool that has stopped: going down faster than done_speed, the failure waits
    and the replay goes on (a part sliding in the gripper); slower, or going up, it is blocked."""
    for vz, outcome in ((-0.010, "replay"), (-0.004, "aborted"), (0.010, "aborted")):
        ex, sup = _started(model)
        assert ex.motion.done_speed == pytest.approx(0.005)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        p = ex.motion.cmd.copy()
        p[2] = ex.contact.contact_z - 0.008
        v = np.array([0.0, 0.0, vz])
        sup.act(1e-3, 1e-3, p, v, np.array([0.0, 0.0, 6.0]), _percept(failure=True), None)
        assert sup.mode == outcome, vz
        if outcome == "replay":
            assert sup.status.detection_time_s is None and sup.status.recovery_attempts == 0
        else:
            assert sup.status.abort_reason == "blocked"


def test_a_part_in_the_hole_s_mouth_resumes_the_insertion_from_its_start_above_it(model):
    """Below the first contact without a press for the entry watch's hold, in the replay's
    alignment: the event entered, the DMP at the insertion's start from where the tool is, the
    lateral setpoint held there, a grace period; the mode stays replay. Off: nothing."""
    from tadmp.executor.entry import HOLD_S

    for depth in (0.0015, None):
        ex, sup = _started(model, entry_depth_m=depth)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        p = ex.motion.cmd.copy()
        p[2] = ex.contact.contact_z - 0.002
        t = 1e-3
        while t < HOLD_S + 0.01 and "entered" not in [e.kind for e in ex.log.events]:
            sup.act(t, 1e-3, p, np.zeros(3), np.zeros(3), _percept(force=0.1), None)
            t += 1e-3
        kinds = [e.kind for e in ex.log.events]
        assert sup.mode == "replay" and sup.status.recovery_attempts == 0
        if depth is None:
            assert "entered" not in kinds
            continue
        assert "entered" in kinds and t >= HOLD_S
        insertion = model.stage_names.index("insertion")
        assert ex.motion.dmp.time == pytest.approx(ex.tau * float(model.stage_starts[insertion]),
                                                   abs=2e-3)  # fmt: skip
        np.testing.assert_allclose(ex.motion.hold_xy, p[:2])
        assert sup.grace_until == pytest.approx(t - 1e-3 + 0.5, abs=1e-3)
        assert ex.progress.floor == insertion
        assert sup.status.message.endswith("resuming the demonstrated insertion")


def test_going_back_a_sensed_stage_is_an_event_that_keeps_the_message(model):
    ex, sup = _started(model)
    p = ex.motion.cmd.copy()
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=2), None)
    sup.status.message = "kept"
    sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=1), None)
    back = [e for e in ex.log.events if e.kind == "stage_back"]
    assert len(back) == 1 and "from insertion to alignment" in back[0].message
    assert sup.status.stage == "alignment" and sup.status.message == "kept"
    sup.act(3e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=2), None)  # forward: none
    assert len([e for e in ex.log.events if e.kind == "stage_back"]) == 1
    ex, sup = _started(model, stage_back_dwell_s=0.0)  # per sample: back and forth, no events
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=2), None)
    sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=1), None)
    assert not [e for e in ex.log.events if e.kind == "stage_back"]


def test_without_recovery_the_first_failure_is_said_once_with_its_time_into_the_execution(model):
    from tadmp import Observation

    ex = Executor(model, fast=False, recovery=False)
    ex.step(Observation(100.0, model.dmp.start_, np.zeros(3), np.zeros(3)))  # started at 100 s
    sup = ex.supervisor
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    n = len(ex.log.events)
    for t in (102.5, 102.6, 103.0):
        sup.act(t, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.mode == "replay"  # recovery off: the DMP goes on
    said = ex.log.events[n:]
    assert [e.kind for e in said] == ["failure"]
    assert said[0].message == (
        f"contact failure detected 2.5 s into the execution during {model.stage_names[1]} "
        "(force distance 50.0 > threshold 10.0); recovery is off, continuing the DMP"
    )
    assert sup.packed_state()["failure_quiet"] == 1.0  # the compiled tick need not hand back


def test_a_failure_stays_acted_on_with_recovery_on_or_before_it_is_said(model):
    from tadmp import Observation

    for recovery in (True, False):
        ex = Executor(model, fast=False, recovery=recovery)
        ex.step(Observation(100.0, model.dmp.start_, np.zeros(3), np.zeros(3)))
        sup = ex.supervisor
        assert sup.packed_state()["failure_quiet"] == 0.0  # nothing said yet
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        sup.act(102.5, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
        assert sup.status.failure_detected
        assert sup.packed_state()["failure_quiet"] == float(not recovery)


def test_the_end_says_how_long_the_insertion_took_and_how_far_from_the_goal_it_ended(model):
    from tadmp import Observation

    ex = Executor(model, fast=False)
    ex.step(Observation(5.0, model.dmp.start_, np.zeros(3), np.zeros(3)))  # started at t = 5 s
    sup = ex.supervisor
    _into_contact(ex, float(model.stage_starts[2]))  # touched: the end says nothing of the watch
    goal = ex.motion.feature_goal.copy()
    sup.check_end(17.3, goal + np.array([0.0, 0.0, 4e-4]), np.zeros(3), np.zeros(3))
    assert sup.mode == "done"
    assert sup.status.message == "insertion complete 12.3 s after the start (0.4 mm from the goal)"
    # nothing touched, ever, and no probe: the end says so, and an event of its own
    ex, sup = _started(model, probe_depth_m=None)
    assert ex.contact.watching
    sup.check_end(12.3, ex.motion.feature_goal.copy(), np.zeros(3), np.zeros(3))
    note = [e for e in ex.log.events if e.kind == "untouched"]
    assert sup.mode == "done" and len(note) == 1 and note[0].t == 12.3 and note[0].message
    assert sup.status.message == ("insertion complete 12.3 s after the start (0.0 mm from the goal)"
                                  "; but " + note[0].message)  # fmt: skip
    ex, sup = _started(model, settle_s=2.0)
    _into_contact(ex, float(model.stage_starts[2]))
    dmp = ex.motion.dmp
    dmp.set_online_state(time=ex.tau * (model.dmp.duration_ + 2.5), x=dmp.position, v=dmp.velocity)
    sup.check_end(40.0, ex.motion.feature_goal + np.array([0.0, 0.0, 0.01]), np.zeros(3), np.zeros(3))
    assert sup.status.abort_reason == "goal_not_reached"
    assert sup.status.message.startswith("the goal was not reached: 10.0 mm away 2 s after")


def test_a_new_supervisor_starts_replaying_in_the_first_stage_with_the_model_s_search(model):
    from tadmp import Observation

    ex = Executor(model, fast=False)
    sup = ex.supervisor
    st = sup.status
    assert (st.mode, st.stage, st.recovery_strategy) == ("replay", model.stage_names[0],
                                                         ex.recovery.strategy.name)  # fmt: skip
    assert st.message == "waiting for the first observation" and not sup.finished
    assert sup.grace_until == -np.inf and sup.packed_state() == {"grace": -np.inf, "mode": 0.0,
                                                            "failure_quiet": 0.0}
    ex.step(Observation(7.0, model.dmp.start_, np.zeros(3), np.zeros(3)))
    assert sup.t0 == 7.0 and st.message == "executing the demonstrated motion"


def test_a_transition_into_a_running_mode_is_an_event_and_one_into_aborted_says_why(model):
    ex, sup = _started(model)
    n = len(ex.log.events)
    sup.status.mode = "recovery"
    sup.go(1.0, "recovered", "found it")
    assert sup.mode == "replay" and sup.status.abort_reason is None
    assert sup.status.message == "found it"
    assert [(e.t, e.kind, e.message) for e in ex.log.events[n:]] == [(1.0, "recovered", "found it")]
    assert sup.packed_state()["mode"] == 0.0
    # into aborted: the reason, the message, an "aborted" event; a row that holds does not retract
    sup.go(2.0, "stopped", "halted from outside")
    assert sup.finished and sup.status.abort_reason == "stopped"
    assert sup.status.message == "halted from outside" and ex.motion.retract_target is None
    assert (ex.log.events[-1].kind, ex.log.events[-1].message) == ("aborted", "halted from outside")
    assert sup.packed_state()["mode"] == 3.0
    # a row that retracts backs off retract_m from the setpoint
    ex, sup = _started(model)
    sup.go(3.0, "goal_not_reached", "short")
    np.testing.assert_allclose(ex.motion.retract_target,
                               ex.motion.cmd + np.array([0.0, 0.0, ex.config.retract_m]))  # fmt: skip
    with pytest.raises(RuntimeError) as err:
        sup.go(4.0, "recovered", "")
    assert str(err.value) == ("transition 'recovered' from mode 'aborted' is not in the mode "
                              "table (it leaves ['recovery'])")  # fmt: skip


def test_the_goal_on_the_workspace_s_bound_is_inside_it(model):
    goal = model.goal
    on = np.array([goal - 0.1, goal.copy()])  # the goal is the upper bound itself
    _, sup = _started(model, workspace=on)
    assert sup.mode == "replay"
    below = np.array([goal.copy(), goal + 0.1])  # ... the lower bound
    _, sup = _started(model, workspace=below)
    assert sup.mode == "replay"
    past = np.array([goal - 0.1, goal - np.array([0.0, 1e-4, 0.0])])
    _, sup = _started(model, workspace=past)
    assert sup.status.abort_reason == "workspace"
    assert sup.status.message == (f"the goal {np.round(goal, 4).tolist()} m is outside the "
                                  f"workspace {past.tolist()}")  # fmt: skip


def test_the_first_failure_s_time_is_kept_through_later_ones(model):
    ex, sup = _started(model, recovery=False)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    for t in (0.25, 0.5, 0.75):
        sup.act(t, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.detection_time_s == pytest.approx(0.25)


def test_a_failure_in_contact_says_when_where_and_what_it_starts(model):
    ex, sup = _started(model)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(1.25, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True, stage=2),
            None)  # fmt: skip
    assert sup.status.message == (
        f"contact failure detected 1.2 s into the execution during {model.stage_names[2]} "
        "(force distance 50.0 > threshold 10.0); pausing the DMP and starting a spiral search"
    )
    assert ex.log.events[-1].kind == "failure"
    ex, sup = _started(model, max_recoveries=2)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.status.recovery_attempts = 2
    sup.act(3.0, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.message == (
        f"contact failure detected 3.0 s into the execution during {model.stage_names[1]} "
        "(force distance 50.0 > threshold 10.0) after 2 recoveries: retracting"
    )
    assert sup.status.recovery_attempts == 2


def test_a_stage_back_says_from_which_to_which_and_when(model):
    from tadmp import Observation

    ex = Executor(model, fast=False)
    ex.step(Observation(10.0, model.dmp.start_, np.zeros(3), np.zeros(3)))
    sup = ex.supervisor
    p = ex.motion.cmd.copy()
    sup.act(11.0, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=2), None)
    sup.act(12.5, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=0), None)
    back = [e for e in ex.log.events if e.kind == "stage_back"]
    names = model.stage_names
    assert [(e.t, e.message) for e in back] == [
        (12.5, f"the sensed stage went back from {names[2]} to {names[0]} 2.5 s into the execution")
    ]
    sup.act(13.0, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=0), None)  # the same: none
    assert len([e for e in ex.log.events if e.kind == "stage_back"]) == 1


def test_the_end_s_distances_are_in_millimetres(model):
    ex, sup = _started(model, goal_tolerance_m=0.2, lateral_tolerance_m=0.2)
    _into_contact(ex, float(model.stage_starts[2]))
    sup.check_end(9.0, ex.motion.feature_goal + np.array([0.0, 0.0, 0.15]), np.zeros(3), np.zeros(3))
    assert sup.status.message == "insertion complete 9.0 s after the start (150.0 mm from the goal)"
    ex, sup = _started(model, settle_s=2.0)
    _into_contact(ex, float(model.stage_starts[2]))
    dmp = ex.motion.dmp
    dmp.set_online_state(time=ex.tau * (model.dmp.duration_ + 2.5), x=dmp.position, v=dmp.velocity)
    sup.check_end(40.0, ex.motion.feature_goal + np.array([0.0, 0.0, 0.1]), np.zeros(3), np.zeros(3))
    assert sup.status.message == ("the goal was not reached: 100.0 mm away 2 s after the motion "
                                  "ended: retracting")  # fmt: skip


def test_a_failure_in_free_space_says_all_of_why_it_holds(model):
    ex, sup = _started(model)
    _into_contact(ex, 0.5 * float(model.stage_starts[1]))
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    free = float(model.stage_starts[1])
    assert sup.status.message == (
        f"contact failure detected 0.0 s into the execution during {model.stage_names[1]} "
        f"(force distance 50.0 > threshold 10.0): the demonstration was still in free space "
        f"({model.stage_names[0]}, until {free:.1f} s; the replay is at {0.5 * free:.1f} s), so "
        "this is no jam: check the force sensor (tare, bias, frame) or look for a collision; "
        "holding"
    )


def test_a_jam_says_how_far_below_the_first_contact_it_is(model):
    ex, sup = _started(model)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    p = ex.motion.cmd.copy()
    p[2] = ex.contact.contact_z - 0.012449  # 12.449 mm: "12.4", where a slip of scale says 12.5
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.status.message == (
        f"contact failure detected 0.0 s into the execution during {model.stage_names[1]} "
        "(force distance 50.0 > threshold 10.0), 12.4 mm below the first contact: a jam inside "
        "the hole (blocked under the part, which presses straight down), which no lateral "
        "search frees: retracting"
    )
    # without the wedge rule a wedge reads the same: the message says both
    for off in ({"wedge_ratio": None}, {"strategy": "spiral"}):
        ex, sup = _started(model, **off)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        p = ex.motion.cmd.copy()
        p[2] = ex.contact.contact_z - 0.012449
        sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(failure=True), None)
        assert "a jam inside the hole (blocked, or the part wedged)" in sup.status.message


def test_each_search_counts_one_more_attempt_and_the_detection_time_runs_from_the_start(model):
    from tadmp import Observation

    ex = Executor(model, fast=False, max_recoveries=3)
    ex.step(Observation(100.0, model.dmp.start_, np.zeros(3), np.zeros(3)))  # started at 100 s
    sup = ex.supervisor
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.status.recovery_attempts = 1  # one search before
    sup.act(102.5, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert sup.mode == "recovery" and sup.status.recovery_attempts == 2
    assert sup.status.detection_time_s == pytest.approx(2.5)


def test_a_hole_found_after_the_resume_stage_shifts_the_goal_by_the_search_s_offset(model):
    import dataclasses

    m = dataclasses.replace(model, resume_stage=model.stage_names[1])
    search = _ScriptedSearch("aligned", offset=(0.003, -0.004))
    ex, sup = _started(m)
    _into_contact(ex, float(m.stage_starts[2]) + 0.5)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True, stage=2),
            None)  # fmt: skip
    ex.recovery.strategy = search
    search.done = True
    goal0 = ex.motion.dmp.goal.copy()
    t = ex.motion.dmp.time
    sup.act(2.0, 1e-3, ex.motion.cmd.copy(), np.zeros(3), np.zeros(3), _percept(stage=2), None)
    assert sup.mode == "replay"
    np.testing.assert_allclose(ex.motion.dmp.goal, goal0 + np.array([0.003, -0.004, 0.0]),
                               atol=1e-12)  # fmt: skip
    assert ex.motion.dmp.time == pytest.approx(t) and ex.motion.hold_xy is None


def test_a_supervisor_built_on_its_own_says_a_stage_back_by_default(model):
    from tadmp.executor.supervisor import Supervisor

    ex = Executor(model, fast=False, strategy="rotational")
    sup = Supervisor(model, ex.motion, ex.orientation, ex.recovery, ex.writer, ex.contact,
                     ex.progress, ex.payload, ex.slip, ex.probe, recover=True, force_limit_n=60.0, max_recoveries=1, retract_m=0.02,
                     grace_s=0.5)  # fmt: skip
    assert sup.status.recovery_strategy == "rotational"  # the strategy that would run
    p = ex.motion.cmd.copy()
    sup.act(1e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=2), None)
    sup.act(2e-3, 1e-3, p, np.zeros(3), np.zeros(3), _percept(stage=1), None)
    assert [e.kind for e in ex.log.events].count("stage_back") == 1


def test_the_grace_period_after_a_found_hole_is_grace_s_long(model):
    search = _ScriptedSearch("aligned")
    ex, sup = _started(model, grace_s=1.7)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    ex.recovery.strategy = search
    search.done = True
    sup.act(2.0, 1e-3, ex.motion.cmd.copy(), np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.mode == "replay" and sup.grace_until == pytest.approx(3.7)


def test_a_goal_outside_the_workspace_is_said_to_the_tenth_of_a_millimetre(model):
    goal = model.goal + np.array([1.23456e-3, 0.0, 0.0])
    box = np.array([[-2.0, -2.0, 10.0], [2.0, 2.0, 20.0]])
    ex, sup = _started(model, workspace=box, goal=goal)
    assert sup.status.message == (f"the goal {np.round(goal, 4).tolist()} m is outside the "
                                  f"workspace {box.tolist()}")  # fmt: skip
    assert np.round(goal, 4).tolist() != np.round(goal, 5).tolist()


def _stalled_in_alignment(model, **kw):
    """An execution in alignment, sensed since the contact, the phase past the progress
    watch's limit; the tool where the setpoint was."""
    ex, sup = _started(model, **kw)
    start, end = (float(v) for v in model.stage_starts[1:3])
    _into_contact(ex, start)
    ex.progress.note(1, ex.motion.dmp.time)
    _into_contact(ex, end + 2.01)  # the default slack: 2 s
    return ex, sup


def test_a_stage_the_phase_outran_with_the_tool_held_back_starts_a_search(model):
    held = np.array([0.0, 0.0, 0.006])  # the tool held 6 mm above the setpoint (gap 5 mm)
    ex, sup = _stalled_in_alignment(model)
    sup.act(1e-3, 1e-3, ex.motion.cmd + held, np.zeros(3), np.zeros(3), _percept(force=3.0), None)
    assert sup.mode == "recovery" and sup.status.failure_detected
    m = sup.status.message
    assert m.startswith("no progress in alignment for ")
    assert "the tool held 6.0 mm from the setpoint" in m and "at |F| 3.0 N" in m
    assert "misaligned on the rim" in m
    # the tool follows the setpoint: the stage lags, the task does not
    ex, sup = _stalled_in_alignment(model)
    sup.act(1e-3, 1e-3, ex.motion.cmd + held / 2, np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.mode == "replay" and not sup.status.failure_detected
    # the rule off
    ex, sup = _stalled_in_alignment(model, progress_slack_s=None)
    sup.act(1e-3, 1e-3, ex.motion.cmd + held, np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.mode == "replay"


def test_a_stalled_stage_deep_in_the_hole_is_blocked_and_one_held_before_any_contact_searches(model):
    ex, sup = _stalled_in_alignment(model)
    deep = ex.motion.cmd + np.array([0.0, 0.0, 0.006])
    ex.contact.touched(float(deep[2]) + 0.008)  # first touched 8 mm higher: inside the hole
    sup.act(1e-3, 1e-3, deep, np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.status.abort_reason == "blocked" and sup.status.recovery_attempts == 0
    assert sup.status.message.startswith("no progress in alignment")
    # held back with |F| under the contact force: something holds the tool, a light contact
    ex, sup = _stalled_in_alignment(model)
    ex.contact.reset()
    held = ex.motion.cmd + np.array([0.0, 0.0, 0.006])
    sup.act(1e-3, 1e-3, held, np.zeros(3), np.zeros(3), _percept(force=0.5), None)
    assert sup.mode == "recovery" and ex.contact.contact_z == pytest.approx(held[2])


def test_a_found_hole_resumes_the_progress_watch_at_the_resumed_stage(model):
    """After the search, the stages before the one the replay resumed at are not judged."""
    search = _ScriptedSearch("aligned")
    ex, sup = _started(model)
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    sup.act(1e-3, 1e-3, ex.motion.cmd, np.zeros(3), np.zeros(3), _percept(failure=True), None)
    assert ex.progress.floor == 0
    ex.recovery.strategy = search
    search.done = True
    sup.act(2.0, 1e-3, ex.motion.cmd.copy(), np.zeros(3), np.zeros(3), _percept(), None)
    assert sup.mode == "replay" and "resuming the demonstrated insertion" in sup.status.message
    assert ex.progress.floor == model.stage_names.index("insertion")


def test_a_failure_deep_in_the_hole_with_a_side_force_is_a_wedge_that_the_tilt_search_frees(model):
    side, straight = np.array([-2.0, 0.5, 3.0]), np.array([-0.3, 0.2, 3.0])
    for wedge_ratio, force, outcome in ((0.3, side, "recovery"), (0.3, straight, "aborted"),
                                        (None, side, "aborted")):  # fmt: skip
        ex, sup = _started(model, wedge_ratio=wedge_ratio, tilt_params={"max_tilt": 0.05})
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        p = ex.motion.cmd.copy()
        p[2] = ex.contact.contact_z - 0.012
        sup.act(1e-3, 1e-3, p, np.zeros(3), force, _percept(failure=True), None)
        assert sup.mode == outcome
        if outcome == "recovery":
            assert sup.status.recovery_strategy == "tilt" and sup.status.recovery_attempts == 1
            assert ex.recovery.strategy.max_tilt == 0.05  # the executor's tilt_params
            assert "12.0 mm below the first contact with a side force of 2.1 N (57 % of |F|): " \
                   "the part is wedged" in sup.status.message
            assert sup.status.message.endswith("starting a tilt search")
        else:
            assert sup.status.abort_reason == "blocked"
    # a named strategy other than the tilt search keeps its own answer: blocked
    ex, sup = _started(model, strategy="spiral")
    _into_contact(ex, float(model.stage_starts[1]) + 1.0)
    p = ex.motion.cmd.copy()
    p[2] = ex.contact.contact_z - 0.012
    sup.act(1e-3, 1e-3, p, np.zeros(3), side, _percept(failure=True), None)
    assert sup.status.abort_reason == "blocked"


def test_a_goal_not_reached_by_a_wedged_part_starts_the_tilt_search_instead(model):
    side = np.array([3.0, 0.0, 2.0])
    for wedge_ratio, recovery, left, outcome in ((0.3, True, 1, "recovery"),
                                                 (None, True, 1, "aborted"),
                                                 (0.3, False, 1, "aborted"),
                                                 (0.3, True, 0, "aborted")):  # fmt: skip
        ex, sup = _started(model, settle_s=2.0, wedge_ratio=wedge_ratio, recovery=recovery,
                           max_recoveries=left)  # fmt: skip
        _into_contact(ex, float(model.stage_starts[2]))
        dmp = ex.motion.dmp
        dmp.set_online_state(time=ex.tau * (model.dmp.duration_ + 2.5), x=dmp.position,
                             v=dmp.velocity)  # fmt: skip
        p = ex.motion.feature_goal + np.array([0.0, 0.0, 0.002])
        ex.contact.touched(float(p[2]) + 0.02)
        sup.check_end(40.0, p, np.zeros(3), side)
        assert sup.mode == outcome
        if outcome == "recovery":
            assert sup.status.recovery_strategy == "tilt" and sup.status.failure_detected
            assert sup.status.message.startswith("the goal was not reached: 2.0 mm away 2 s "
                                                 "after the motion ended, 20.0 mm below")  # fmt: skip
        else:
            assert sup.status.abort_reason == "goal_not_reached"


def test_a_wedge_freed_at_the_goal_s_depth_ends_the_replay_and_one_freed_higher_replays(model):
    side = np.array([3.0, 0.0, 2.0])
    for depth_after, seated in ((-0.0005, True), (0.008, False)):
        ex, sup = _started(model, wedge_ratio=0.3)
        _into_contact(ex, float(model.stage_starts[1]) + 1.0)
        goal_z = float(ex.motion.feature_goal[2])
        p = ex.motion.cmd.copy()
        p[2] = goal_z + 0.01  # flagged wedged 10 mm above the goal
        ex.contact.touched(goal_z + 0.03)
        sup.act(1e-3, 1e-3, p, np.zeros(3), side, _percept(failure=True), None)
        assert sup.mode == "recovery" and sup.status.recovery_strategy == "tilt"
        p2 = p.copy()
        p2[2] = goal_z + depth_after  # it slid on down, the walls' turn gone
        t = 1e-3
        while sup.mode == "recovery" and t < 1.0:
            t += 1e-3
            sup.act(t, 1e-3, p2, np.zeros(3), np.array([0.0, 0.0, 3.0]), _percept(), np.zeros(3))
        assert sup.mode == "replay" and sup.status.recovery_succeeded
        dmp = ex.motion.dmp
        if seated:
            assert dmp.time == pytest.approx(ex.tau * dmp.duration_)
            assert sup.status.message.endswith("the part is at the goal's depth: the replay ends "
                                               "there")  # fmt: skip
            # the search's press still on the hole's floor reads as a lighter tool: the end
            # waits out the grace period, then says done without a probe
            press = np.array([0.0, 0.0, 4.8])
            sup.check_end(t + 0.1, p2, np.zeros(3), press)
            assert sup.mode == "replay" and not ex.probe.active
            sup.check_end(sup.grace_until + 0.01, p2, np.zeros(3), np.zeros(3))
            assert sup.mode == "done" and not any(e.kind == "probe" for e in ex.log.events)
        else:
            assert dmp.time == pytest.approx(ex.tau * float(model.stage_starts[-1]))
            assert sup.status.message.endswith(f"resuming the demonstrated {model.stage_names[-1]}")
