"""The seat probe's rules, each on its own: it starts only at a goal reached with nothing
touched, goes down at probe_speed along z alone, stops at probe_depth_m (no_contact, retract),
releases the press where it touched, and ends done only once released and at rest; the
replay's failure rows do not act while it runs."""

import numpy as np
import pytest

from tadmp import Executor, Observation
from tadmp.config import EXECUTOR
from tadmp.executor.perception import Percept
from tadmp.executor.probe import SeatProbe


def _at_goal(model, **kw):
    """An executor whose phase has run out with the tool at rest at the goal, nothing touched."""
    ex = Executor(model, fast=False, **kw)
    ex.step(Observation(0.0, model.dmp.start_, np.zeros(3), np.zeros(3)))
    dmp = ex.motion.dmp
    dmp.set_online_state(time=ex.tau * dmp.duration_ + 0.1, x=dmp.goal, v=np.zeros(3))
    ex.motion.cmd = ex.motion.feature_goal.copy()
    return ex


def _tick(ex, t, p, v=None, force=0.0):
    """One observation at ``p`` with ``force`` N pushing the tool up."""
    f = np.array([0.0, 0.0, force])
    return ex.step(Observation(t, p, np.zeros(3) if v is None else v, f))


def _down_to(ex, floor, t, p):
    """Tick from ``t`` with the tool following the setpoint down to a surface at ``floor`` (m),
    a 2000 N/m spring there, until the probe has touched; the last time, position, command and
    press (N)."""
    cmd, press = None, 0.0
    while ex.probe.seat_z is None:
        t += ex.dt_nominal
        press = max(0.0, 2000.0 * (floor - (cmd.position[2] if cmd else p[2])))
        cmd = _tick(ex, t, p, force=press)
        p = cmd.position.copy()
        p[2] = max(p[2], floor)
        assert t < 5.0
    return t, p, cmd, press


def test_the_probe_goes_down_at_its_speed_and_stops_at_its_depth(model):
    ex = _at_goal(model)
    goal = ex.motion.feature_goal.copy()
    _tick(ex, 0.001, goal)
    assert [e.kind for e in ex.log.events] == ["probe"] and ex.mode == "replay"
    dt = ex.dt_nominal
    t, p = 0.001, goal
    zs, xys = [], []
    while ex.mode == "replay":
        t += dt
        cmd = _tick(ex, t, p)
        p = cmd.position.copy()  # the tool follows the setpoint: nothing is there
        zs.append(cmd.position[2])
        xys.append(cmd.position[:2])
        assert t < 10.0
    steps = -np.diff(zs[: len(zs) // 2])
    np.testing.assert_allclose(steps, EXECUTOR.probe_speed * dt, rtol=1e-9)
    np.testing.assert_allclose(np.ptp(xys, axis=0), 0.0, atol=1e-12)  # along z alone
    st = ex.status
    assert st.abort_reason == "no_contact" and not st.recovery_attempts
    assert ex.probe.start_z - min(zs) == pytest.approx(EXECUTOR.probe_depth_m, abs=1e-9)
    assert ex.motion.retract_target is not None  # it retracts
    assert "nor by a probe 15 mm down past the goal" in st.message


def test_a_touch_releases_the_press_and_ends_done_once_at_rest(model):
    ex = _at_goal(model)
    goal = ex.motion.feature_goal.copy()
    force_n = ex.contact.force_n
    _tick(ex, 0.001, goal)
    dt = ex.dt_nominal
    floor = goal[2] - 0.003  # something 3 mm below the goal
    t, p, cmd, press = _down_to(ex, floor, 0.001, goal.copy())
    # the probe's touch is its own: the contact watch does not take it for a first contact
    assert ex.contact.watching and ex.contact.contact_z is None
    assert ex.probe.seat_z == pytest.approx(floor)
    assert press >= force_n
    lowest = cmd.position[2]
    # moving: not done yet, though the setpoint goes back up to where the tool touched
    for _ in range(200):
        t += dt
        cmd = _tick(ex, t, p, v=np.array([0.0, 0.0, 0.01]))
    assert ex.mode == "replay" and cmd.position[2] == pytest.approx(floor, abs=1e-12)
    assert lowest < floor - 0.5e-3
    t += dt
    _tick(ex, t, p)  # at rest
    assert ex.mode == "done" and not ex.status.recovery_attempts
    assert "nothing was felt until the probe touched 3.0 mm below the goal" in ex.status.message


def test_a_failure_flag_while_probing_starts_no_search(model):
    ex = _at_goal(model)
    goal = ex.motion.feature_goal.copy()
    _tick(ex, 0.001, goal)
    sup = ex.supervisor
    flag = Percept(np.array([0.0, 0.0, 1.0]), 2, 50.0, 10.0, True, 0.5)
    sup.act(0.002, 1e-3, goal, np.zeros(3), np.zeros(3), flag, None)
    assert ex.mode == "replay" and not ex.status.recovery_attempts
    assert not ex.status.failure_detected


def test_a_run_that_touched_where_demonstrated_or_with_the_probe_off_does_not_probe(model):
    tolerance = EXECUTOR.contact_tolerance_m
    ex = _at_goal(model)
    ex.contact.touched(ex.contact.expected_z - 0.99 * tolerance)  # within the tolerance
    _tick(ex, 0.001, ex.motion.feature_goal.copy())
    assert ex.mode == "done" and "probe" not in [e.kind for e in ex.log.events]
    ex = _at_goal(model)
    ex.contact.touched(ex.contact.expected_z + 0.005)  # higher (judged at the contact, not here)
    _tick(ex, 0.001, ex.motion.feature_goal.copy())
    assert ex.mode == "done" and "probe" not in [e.kind for e in ex.log.events]
    ex = _at_goal(model, probe_depth_m=None)
    _tick(ex, 0.001, ex.motion.feature_goal.copy())
    assert ex.mode == "done" and [e.kind for e in ex.log.events] == ["untouched", "done"]


def test_a_probe_steps_the_way_the_demonstration_went_in_and_none_without_travel():
    up = SeatProbe(0.01, 0.005, 1e-3, inward=1.0)
    up.begin(0.2)
    out = up.target(np.array([0.0, 0.0, 0.2]), np.zeros(3), touched=False)
    assert out[2] == pytest.approx(0.2 + 5e-6)
    assert up.floor_z == pytest.approx(0.21)
    assert not up.exhausted(0.2099) and up.exhausted(0.21)
    assert not SeatProbe(0.01, 0.005, 1e-3, inward=0.0).enabled
    assert not SeatProbe(None, 0.005, 1e-3, inward=-1.0).enabled
    down = SeatProbe(0.01, 0.005, 1e-3, inward=-1.0)
    down.begin(0.2)
    near = down.target(np.array([0.0, 0.0, 0.190002]), np.zeros(3), touched=False)
    assert near[2] == pytest.approx(0.19)  # never past its depth
    seat = down.target(np.array([0.0, 0.0, 0.195]), np.array([0.0, 0.0, 0.1955]), touched=True)
    again = down.target(np.array([0.0, 0.0, 0.1952]), np.array([0.0, 0.0, 0.1951]), touched=True)
    assert seat[2] == again[2] == pytest.approx(0.1955)  # the first touched tick's height
    assert down.released(0.1955) and not down.released(0.1952)


def test_a_new_or_reset_probe_runs_not_and_holds_no_seat():
    probe = SeatProbe(0.01, 0.005, 1e-3, inward=-1.0)
    assert not probe.active and probe.seat_z is None and not probe.released(0.2)
    probe.begin(0.2)
    probe.target(np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.0, 0.2]), touched=True)
    assert probe.active and probe.released(0.2)
    probe.reset()
    assert not probe.active and probe.seat_z is None and not probe.released(0.2)


def test_a_first_contact_lower_than_demonstrated_probes_at_the_goal(model):
    """A fixture lower than demonstrated, found by a part that missed the hole: once the replay
    reaches its goal the part may be short by the fixture's drop, so the probe feels for the
    seat; the seat ends done, saying both depths."""
    ex = _at_goal(model)
    low = 1.01 * EXECUTOR.contact_tolerance_m
    ex.contact.touched(ex.contact.expected_z - low)
    assert ex.contact.came_lower() == pytest.approx(low)
    goal = ex.motion.feature_goal.copy()
    _tick(ex, 0.001, goal)
    assert [e.kind for e in ex.log.events] == ["probe"]
    assert "the first contact 2.0 mm lower than demonstrated" in ex.log.events[0].message
    t, p, _cmd, _press = _down_to(ex, goal[2] - 0.004, 0.001, goal.copy())
    for _ in range(400):  # the press released, the tool at rest
        t += ex.dt_nominal
        _tick(ex, t, p)
        if ex.mode != "replay":
            break
    assert ex.mode == "done", ex.status.message
    assert ("after a first contact 2.0 mm lower than demonstrated, the probe touched 4.0 mm "
            "below the goal") in ex.status.message
    # nothing under it: no seat, no_contact, named after the low contact
    ex = _at_goal(model)
    ex.contact.touched(ex.contact.expected_z - 0.006)
    t, p = 0.001, ex.motion.feature_goal.copy()
    _tick(ex, t, p)
    while ex.mode == "replay":
        t += ex.dt_nominal
        p = _tick(ex, t, p).position.copy()
        assert t < 10.0
    assert ex.status.abort_reason == "no_contact"
    assert "after a first contact 6.0 mm lower than demonstrated" in ex.status.message


def test_a_lighter_tool_at_the_goal_after_a_contact_probes_and_meets_nothing_part_dropped(model):
    """A part lost after the first contact: the empty tool reaches the goal reading the part's
    weight, pointing up. Here a heavy part, whose weight passes the contact force: the probe's
    touch is that reading grown by drop_force_n, and the descent under it is no slip."""
    ex = _at_goal(model)
    ex.contact.touched(ex.contact.expected_z)  # touched where demonstrated
    weight = 1.2 * ex.contact.force_n
    t, p = 0.001, ex.motion.feature_goal.copy()
    _tick(ex, t, p, force=weight)
    assert [e.kind for e in ex.log.events] == ["probe"] and ex.mode == "replay"
    assert f"with the tool {weight:.1f} N lighter" in ex.log.events[0].message
    lowest = p[2]
    while ex.mode == "replay":
        t += ex.dt_nominal
        p = _tick(ex, t, p, force=weight).position.copy()  # nothing under it: the weight stays
        lowest = min(lowest, p[2])
        assert t < 10.0
    st = ex.status
    assert st.abort_reason == "part_dropped" and not st.recovery_attempts, st.message
    assert st.failure_detected and ex.motion.retract_target is not None
    assert f"the tool read {weight:.1f} N lighter at the goal and a probe 15 mm down met nothing" in st.message
    assert ex.probe.start_z - lowest == pytest.approx(EXECUTOR.probe_depth_m, abs=1e-9)  # its depth


def test_a_lighter_tool_at_the_goal_that_is_a_press_on_the_floor_ends_done(model):
    """The part pressed on the hole's floor at the goal reads the same as a part that left; the
    press grows as the probe goes down, by drop_force_n over the reading: done."""
    ex = _at_goal(model)
    ex.contact.touched(ex.contact.expected_z)
    goal = ex.motion.feature_goal.copy()
    floor = goal[2] + 0.00075  # the floor holds the tool 0.75 mm above its setpoint: 1.5 N
    p = goal.copy()
    p[2] = floor
    _tick(ex, 0.001, p, force=1.5)
    assert ex.probe.lighter_n == pytest.approx(1.5)
    t, p, cmd, press = _down_to(ex, floor, 0.001, p)
    rise = EXECUTOR.drop_force_n
    assert 1.5 + rise <= press < 1.5 + rise + 2000.0 * 2 * EXECUTOR.probe_speed * ex.dt_nominal
    for _ in range(400):
        t += ex.dt_nominal
        _tick(ex, t, p)
        if ex.mode != "replay":
            break
    st = ex.status
    assert st.mode == "done" and not st.failure_detected, st.message
    assert "the tool read 1.5 N lighter at the goal" in st.message
    assert f"the probe's press grew to |F| {1.5 + rise:.1f} N 0.8 mm above it: the part rests on what is under it (a press" in st.message


def test_a_lighter_tool_at_the_goal_with_the_payload_watch_off_or_a_small_reading_ends_done(model):
    for kw, force in (({"drop_force_n": None}, 1.8), ({}, 0.9 * EXECUTOR.drop_force_n)):
        ex = _at_goal(model, **kw)
        ex.contact.touched(ex.contact.expected_z)
        _tick(ex, 0.001, ex.motion.feature_goal.copy(), force=force)
        assert ex.mode == "done" and [e.kind for e in ex.log.events] == ["done"], kw


def test_a_probe_from_a_lighter_tool_touches_where_its_reading_has_grown():
    probe = SeatProbe(0.01, 0.005, 1e-3, inward=-1.0)
    probe.begin(0.2)
    assert probe.touched(2.5, 2.5, 1.0) and not probe.touched(2.49, 2.5, 1.0)  # the contact force
    probe.begin(0.2, lighter_n=1.8)
    assert probe.lighter_n == 1.8 and probe.touch_n(2.5, 1.0) == pytest.approx(2.8)
    assert probe.touched(2.8, 2.5, 1.0) and not probe.touched(2.79, 2.5, 1.0)
    probe.reset()
    assert probe.lighter_n is None and probe.touch_n(2.5, 1.0) == 2.5


def _hovering(model, height_m, press_n=0.0, paused=True):
    """An executor in its approach, the setpoint at rest ``height_m`` above the demonstrated
    contact's height, less ``press_n`` over a 2000 N/m stiffness (the DMP paused there, as a
    hover would hold it)."""
    ex = Executor(model, fast=False)
    ex.step(Observation(0.0, model.dmp.start_, np.zeros(3), np.zeros(3)))
    dmp = ex.motion.dmp
    x = np.array([*model.goal[:2], ex.contact.expected_z + height_m - press_n / 2000.0])
    dmp.set_online_state(time=ex.tau * 0.8 * model.stage_starts[1], x=x - ex.motion.frame,
                         v=np.zeros(3))  # fmt: skip
    ex.motion.cmd = x.copy()
    if paused:
        ex.motion.pause()
    return ex


def _hover(ex, surface_z=None, weight=None, max_s=6.0):
    """Tick until the execution leaves the replay or ``max_s`` s pass: a support at
    ``surface_z`` (a 2000 N/m spring under the tool, which rests on it) or, with ``weight``, a
    part that left (the tool 0.9 mm above its setpoint, reading the weight); the setpoints."""
    t, zs, ex.phase_times = 0.0, [], []
    while ex.mode == "replay" and t < max_s:
        ex.phase_times.append(ex.motion.dmp.time)
        t += ex.dt_nominal
        cmd = ex.motion.cmd.copy()
        if surface_z is not None:
            p, force = np.array([*cmd[:2], surface_z]), max(0.0, 2000.0 * (surface_z - cmd[2]))
        else:
            p, force = cmd + np.array([0.0, 0.0, 0.0009]), weight
        zs.append(_tick(ex, t, p, force=force).position[2])
    return np.array(zs)


def test_a_lighter_tool_hovering_near_the_fixture_probes_and_a_raised_fixture_is_named(model):
    """A fixture 5 mm higher holds the part up, under a setpoint at rest, as a lighter tool
    reads: the replay pauses, the probe presses down, and the contact watch names the fixture
    (it used to be part_dropped)."""
    ex = _hovering(model, 0.005, press_n=1.4)  # resting on it at 1.4 N
    surface = ex.contact.expected_z + 0.005
    _hover(ex, surface_z=surface)
    st = ex.status
    assert st.abort_reason == "fixture_displaced", st.message
    assert "first contact 5.0 mm higher than demonstrated" in st.message
    kinds = [e.kind for e in ex.log.events if e.kind != "stage_back"]
    assert kinds == ["probe", "aborted"] and "the replay paused, probing 7.0 mm down" in ex.log.events[0].message
    assert not ex.probe.active and not st.recovery_attempts


def test_a_lighter_tool_hovering_near_the_fixture_that_meets_nothing_dropped_its_part(model):
    ex = _hovering(model, 0.010, paused=False)  # the approach going on down
    zs = _hover(ex, weight=1.8)
    st = ex.status
    assert st.abort_reason == "part_dropped" and st.failure_detected, st.message
    assert "met nothing: no raised fixture holds it up" in st.message
    assert [e.kind for e in ex.log.events if e.kind != "stage_back"] == ["probe", "aborted"]
    flag = next(e.t for e in ex.log.events if e.kind == "probe")
    times = np.array(ex.phase_times)
    # the phase ran until the flag, then stood still while the probe went down
    assert times[-1] == pytest.approx(times[0] + flag, abs=2 * ex.dt_nominal)
    assert times[-1] == times[-100]
    # the tool (0.9 mm over its setpoint) down to contact_tolerance_m under the demonstrated
    # contact's height, the replay paused all the while
    lowest = ex.contact.expected_z - EXECUTOR.contact_tolerance_m - 0.0009
    assert zs.min() == pytest.approx(lowest, abs=1e-9)
    assert st.detection_time_s < 0.6  # flagged at the watch's flag, before the probe


def test_a_lighter_tool_hovering_on_a_contact_within_the_tolerance_goes_on(model):
    ex = _hovering(model, 0.001, press_n=1.4)
    surface = ex.contact.expected_z + 0.001
    _hover(ex, surface_z=surface, max_s=1.5)
    assert ex.mode == "replay" and not ex.probe.active, ex.status.message
    assert not ex.motion.dmp.paused  # the replay goes on from the setpoint
    assert ex.contact.contact_z == pytest.approx(surface)
    said = [e.message for e in ex.log.events if e.kind == "probe"]
    assert len(said) == 2 and "a contact +1.0 mm from the demonstrated contact's height" in said[1]


def test_a_lighter_tool_far_above_the_fixture_dropped_its_part_at_once(model):
    ex = _hovering(model, 0.030)  # past the range of a displaced fixture
    _hover(ex, weight=1.8)
    st = ex.status
    assert st.abort_reason == "part_dropped" and "probe" not in [e.kind for e in ex.log.events]
    assert st.detection_time_s < 0.6
