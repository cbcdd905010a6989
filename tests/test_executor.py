import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fake_robot import FakeRobot, run
from synthetic import with_orientation
from tadmp import ConfigError, DataError, Executor, Observation


def execute(model, demo, offset=(0.0, 0.0), **kw):
    ex = Executor(model, **kw)
    robot = FakeRobot(demo.position[0], hole_offset=offset)
    cmds = run(ex, robot)
    return ex, robot, cmds


def check_commands(ex, cmds):
    P = np.array([c.position for c in cmds])
    assert np.all(np.isfinite(P))
    steps = np.linalg.norm(np.diff(P, axis=0), axis=1)
    assert steps.max() <= ex.max_step * (1 + 1e-9)


def test_nominal_run_completes(model, demo):
    ex, robot, cmds = execute(model, demo)
    assert ex.status.mode == "done"
    assert not ex.status.failure_detected
    assert robot.p[2] == pytest.approx(demo.goal[2], abs=1e-3)
    check_commands(ex, cmds)
    acc = np.mean(ex.log["stage"][: demo.n_samples] == demo.labels[: len(ex.log)])
    assert acc > 0.95


def test_three_mm_offset_jams_is_detected_recovered_and_completes(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.003, 0.0))
    st_ = ex.status
    assert st_.failure_detected and st_.recovery_succeeded
    assert st_.mode == "done"
    assert robot.p[2] == pytest.approx(demo.goal[2], abs=1e-3)
    assert 1e-3 < st_.recovery_radius_m < 5e-3
    modes = ex.log.mode_names_per_tick()
    assert "recovery" in modes
    check_commands(ex, cmds)
    assert any("spiral search found the hole" in e.message for e in ex.log.events)


def test_same_offset_without_recovery_jams_until_the_force_limit(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.003, 0.0), recovery=False)
    assert ex.status.failure_detected and ex.status.recovery_attempts == 0
    failures = [e for e in ex.log.events if e.kind == "failure"]
    assert len(failures) == 1  # said once, not every tick: at the first detection
    assert "recovery is off, continuing the DMP" in failures[0].message
    first_flag = ex.log["t"][np.argmax(ex.log["failure"] > 0)]
    assert failures[0].t == first_flag and ex.status.detection_time_s == pytest.approx(first_flag)
    assert ex.status.mode == "aborted" and ex.status.abort_reason == "force_limit"
    assert robot.p[2] > demo.goal[2] + 0.02  # stuck on the rim


def test_a_goal_not_reached_settle_s_after_the_motion_aborts_and_retracts(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.003, 0.0), recovery=False, force_limit_n=100.0)
    assert ex.status.mode == "aborted" and ex.status.abort_reason == "goal_not_reached"
    assert robot.p[2] > demo.goal[2] + 0.02  # stuck on the rim
    # the abort comes settle_s after the phase ran out, then the tool retracts
    i_abort = next(i for i, c in enumerate(cmds) if c.mode == "aborted")
    assert cmds[i_abort].t == pytest.approx(model.dmp.duration_ + ex.config.settle_s, abs=2e-3)
    assert cmds[-1].position[2] == pytest.approx(cmds[i_abort].position[2] + ex.config.retract_m, abs=1e-4)


def test_nine_mm_offset_exhausts_radius_and_retracts(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.0, -0.009))
    assert ex.status.mode == "aborted"
    assert ex.status.abort_reason == "radius_exhausted"
    assert ex.status.error is not None and ex.status.error.radius_m > 8e-3
    # the status tells what the search did, in numbers and in words
    assert ex.status.recovery_succeeded is False and ex.status.recovery_attempts == 1
    assert ex.status.recovery_radius_m == pytest.approx(ex.status.error.radius_m)
    assert "radius" in ex.status.message and ex.status.message.endswith(": retracting")
    i_abort = next(i for i, c in enumerate(cmds) if c.mode == "aborted")
    assert cmds[-1].position[2] == pytest.approx(cmds[i_abort].position[2] + ex.config.retract_m, abs=1e-4)
    check_commands(ex, cmds)


def _drive_until(ex, robot, t_end):
    obs = robot.observe()
    while robot.t < t_end:
        cmd = ex.step(obs)
        obs = robot.apply(cmd.position)
    return cmd


@pytest.mark.parametrize("fault", ["nan", "gap"])
def test_sensor_faults_hold_then_abort(model, demo, fault):
    ex = Executor(model)
    robot = FakeRobot(demo.position[0])
    cmd = _drive_until(ex, robot, 5.0)
    held = cmd.position.copy()
    if fault == "nan":
        bad = robot.observe()
        first = ex.step(
            Observation(bad.t + 1e-3, bad.position, bad.velocity, np.array([np.nan, 0, 0]))
        )
        np.testing.assert_array_equal(first.position, held)
        assert ex.status.mode == "replay" and "NaN" in ex.status.message  # a hold, not yet an abort
        for i in range(2, 40):
            out = ex.step(
                Observation(bad.t + i * 1e-3, bad.position, bad.velocity, np.full(3, np.nan))
            )
        assert ex.status.abort_reason == "sensor_fault"
    else:
        obs = robot.observe()
        out = ex.step(Observation(obs.t + 0.6, obs.position, obs.velocity, obs.force))
        assert ex.status.abort_reason == "sensor_timeout"  # over resume_timeout_s (0.5 s)
    np.testing.assert_array_equal(out.position, held)
    assert ex.status.mode == "aborted"
    assert np.all(np.isfinite(out.position))


@pytest.mark.parametrize("fast", [True, False])
def test_a_stall_holds_then_resumes_where_it_held(model, demo, fast):
    ex = Executor(model, fast=fast)
    robot = FakeRobot(demo.position[0])
    cmd = _drive_until(ex, robot, 5.0)
    held = cmd.position.copy()
    for gap in (0.01, 0.05, 0.149):  # the adapter's watchdog while nothing arrives
        ex.silent(gap, "wrench messages")
    time_before = ex.dmp.time  # silent() took the state back from the compiled tick
    assert ex.status.mode == "replay" and ex.status.message.startswith("no wrench messages for 50 ms")
    assert [e.kind for e in ex.log.events] == ["hold"]  # said once
    robot.t += 0.149  # the robot held the last command meanwhile: 150 ms between samples
    out = ex.step(robot.observe())
    assert ex.status.mode == "replay" and ex.status.stalls == 1
    assert ex.status.message == "resumed after a 150 ms gap in the sensor data (limit 500 ms)"
    assert np.linalg.norm(out.position - held) <= ex.max_step + 1e-12  # no jump
    assert ex.dmp.time - time_before == pytest.approx(1e-3, abs=1e-9)  # one nominal tick
    cmd = _drive_until(ex, robot, 60.0)
    assert ex.status.mode == "done" and ex.status.stalls == 1


def test_a_stall_longer_than_the_resume_timeout_ends_the_execution(model, demo):
    ex = Executor(model, resume_timeout_s=0.2)
    robot = FakeRobot(demo.position[0])
    held = _drive_until(ex, robot, 5.0).position.copy()
    ex.silent(0.19)
    assert ex.status.mode == "replay"
    ex.silent(0.21, "pose messages")
    assert ex.status.abort_reason == "sensor_timeout"
    assert ex.status.message == ("no pose messages for 210 ms (limit 200 ms to resume): holding "
                                 "position")  # fmt: skip
    robot.t += 0.21
    np.testing.assert_array_equal(ex.step(robot.observe()).position, held)  # holds
    with pytest.raises(ConfigError, match="resume_timeout_s"):
        Executor(model, sensor_timeout_s=0.1, resume_timeout_s=0.05)


def test_stale_observation_is_ignored(model, demo):
    ex = Executor(model)
    robot = FakeRobot(demo.position[0])
    cmd = _drive_until(ex, robot, 1.0)
    n = len(ex.log)
    old = Observation(robot.t - 0.5, robot.p, robot.v, np.array([0, 0, 500.0]))
    again = ex.step(old)
    assert len(ex.log) == n and ex.status.mode == "replay"
    np.testing.assert_array_equal(again.position, cmd.position)


def test_force_over_limit_aborts_and_retracts(model, demo):
    ex = Executor(model, force_limit_n=30.0)
    robot = FakeRobot(demo.position[0])
    before = _drive_until(ex, robot, 2.0).position.copy()
    cmd = ex.step(Observation(robot.t + 1e-3, robot.p, robot.v, np.array([0, 0, 45.0])))
    assert ex.status.abort_reason == "force_limit"
    for _ in range(3000):  # 20 mm at 10 mm/s: 2 s
        cmd = ex.step(robot.apply(cmd.position))
    np.testing.assert_allclose(cmd.position[:2], before[:2], atol=ex.max_step)
    assert cmd.position[2] == pytest.approx(before[2] + ex.config.retract_m, abs=ex.max_step)


def test_first_observation_must_be_finite(model, demo):
    with pytest.raises(DataError, match="first observation"):
        Executor(model).step(Observation(0.0, np.full(3, np.nan), np.zeros(3), np.zeros(3)))


def test_goal_outside_workspace_aborts(model, demo):
    ws = np.array([[-1.0, -1.0, 0.25], [1.0, 1.0, 1.0]])
    ex = Executor(model, workspace=ws)
    ex.step(FakeRobot(demo.position[0]).observe())
    assert ex.status.abort_reason == "workspace"


@settings(max_examples=25, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.floats(0.0, 0.06),  # time step, s
            st.sampled_from(["ok", "nan", "inf", "spike"]),
            st.floats(-5.0, 5.0),
            st.floats(-5.0, 5.0),  # a side force: upward ticks that do and do not read lighter
        ),
        min_size=5,
        max_size=60,
    )
)
def test_random_faulty_streams_never_emit_nan_or_jumps(model, demo, events):
    ex = Executor(model)
    t = 0.0
    p = demo.position[0].copy()
    prev = ex.step(Observation(t, p, np.zeros(3), np.zeros(3))).position
    for dt, kind, val, side in events:
        t += dt
        f = np.array([side, 0.0, val])
        if kind == "nan":
            f[0] = np.nan
        elif kind == "inf":
            p = p.copy()
            p[1] = np.inf
        elif kind == "spike":
            f[2] = 1e4
        cmd = ex.step(Observation(t, p, np.zeros(3), f))
        p = demo.position[0].copy()
        assert np.all(np.isfinite(cmd.position)) and np.all(np.isfinite(cmd.velocity))
        if prev is not None:
            assert np.linalg.norm(cmd.position - prev) <= ex.max_step * (1 + 1e-9)
        prev = cmd.position
    assert ex.status.mode in ("replay", "aborted", "done")
    if ex.status.mode == "aborted":
        assert ex.status.abort_reason


# ------------------------------------------------------------------ decisions of the mode machine
class Pushed(FakeRobot):
    """FakeRobot whose force reading gets ``push`` (N) added from ``t_from`` for ``length`` s."""

    def __init__(self, *a, push=(25.0, 0.0, 0.0), **kw):
        super().__init__(*a, **kw)
        self.push, self.t_from, self.length = np.asarray(push, dtype=float), np.inf, 0.0

    def observe(self):
        obs = super().observe()
        if self.t_from <= obs.t < self.t_from + self.length:
            obs = obs._replace(force=obs.force + self.push)
        return obs


def _push_after_recovery(model, demo, delay, length=0.1, **kw):
    """A 3 mm jam and its search; ``delay`` s after the hole is found, a 25 N lateral push
    (under the force limit, far outside every stage's force model) for ``length`` s. The push
    comes with the part inside the hole: no failure is judged a jam there (``jam_depth_m``
    none), so that the rule under test decides."""
    kw.setdefault("jam_depth_m", None)
    ex = Executor(model, **kw)
    robot = Pushed(demo.position[0], hole_offset=(0.003, 0.0))
    obs = robot.observe()
    while robot.t < 90.0 and not ex.finished:
        was = ex.status.recovery_succeeded
        cmd = ex.step(obs)
        if ex.status.recovery_succeeded and not was:
            robot.t_from, robot.length = obs.t + delay, length
        obs = robot.apply(cmd.position)
    return ex


def test_failures_are_ignored_for_the_grace_period_after_a_search(model, demo):
    inside = _push_after_recovery(model, demo, delay=0.2)  # within grace_s = 0.5 s
    assert inside.status.recovery_attempts == 1 and inside.status.mode == "done"
    no_grace = _push_after_recovery(model, demo, delay=0.2, grace_s=0.0)
    assert no_grace.status.recovery_attempts == 2


def test_a_failure_after_max_recoveries_aborts_with_repeated_failure(model, demo):
    ex = _push_after_recovery(model, demo, delay=1.0, max_recoveries=1)  # after the grace
    assert ex.status.recovery_attempts == 1
    assert ex.status.mode == "aborted" and ex.status.abort_reason == "repeated_failure"
    assert "after 1 recoveries" in ex.status.message and "retracting" in ex.status.message
    again = _push_after_recovery(model, demo, delay=1.0, max_recoveries=2)
    assert again.status.recovery_attempts == 2


def test_max_recoveries_zero_never_searches(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.003, 0.0), max_recoveries=0)
    assert ex.status.abort_reason == "repeated_failure" and ex.status.recovery_attempts == 0
    assert "recovery" not in ex.log.mode_names_per_tick()


def test_done_needs_the_lateral_position_within_tolerance(model, demo):
    ex, robot, _ = execute(model, demo)
    miss = float(np.hypot(*(robot.p[:2] - model.goal[:2])))
    assert ex.status.mode == "done" and miss > 5e-5
    tight, robot, _ = execute(model, demo, lateral_tolerance_m=miss / 2, recovery=False)
    assert tight.status.abort_reason == "goal_not_reached"


@pytest.mark.parametrize(("bias_mm", "mode"), [((0.0, 4.0, 0.0), "aborted"), ((0.0, 2.0, 0.0), "done"),
                                              ((4.0, 0.0, 0.0), "aborted")])  # fmt: skip
def test_the_lateral_tolerance_takes_both_lateral_axes(model, demo, bias_mm, mode):
    """The peg measured 4 mm off the hole axis in y (or x) alone is not done; 2 mm is (3 mm)."""

    class Biased(FakeRobot):
        def observe(self):
            o = super().observe()
            return o._replace(position=o.position + 1e-3 * np.array(bias_mm))

    ex = Executor(model, recovery=False, settle_s=1.0)
    run(ex, Biased(demo.position[0]))
    assert ex.status.mode == mode
    if mode == "aborted":
        assert ex.status.abort_reason == "goal_not_reached"


def test_after_a_search_the_insertion_replays_from_its_start_and_holds_laterally(model, demo):
    """The resume policy: restart the phase at the demonstrated insertion, hold x-y where the
    search found the hole (the demonstration's lateral motion there would push the peg on a wall)."""
    ex = Executor(model)
    robot = FakeRobot(demo.position[0], hole_offset=(0.003, 0.0))
    obs, resumed_at, hold = robot.observe(), None, None
    while robot.t < 90.0 and not ex.finished:
        was = ex.status.recovery_succeeded
        cmd = ex.step(obs)
        if ex.status.recovery_succeeded and not was:
            resumed_at = ex.dmp.time
            hold = obs.position[:2].copy()
        obs = robot.apply(cmd.position)
    ins = model.stage_names.index("insertion")
    assert resumed_at == pytest.approx(model.stage_starts[ins], abs=1e-12)
    assert ex.status.mode == "done"
    found = next(e for e in ex.log.events if e.kind == "recovered")
    after = ex.log["t"] > found.t + 0.05
    np.testing.assert_allclose(ex.log["command_position"][after, :2], np.tile(hold, (after.sum(), 1)), atol=1e-12)


def test_time_scale_tau_slows_the_execution(model, demo):
    ex, robot, _ = execute(model, demo, tau=1.5)
    assert ex.status.mode == "done" and robot.p[2] == pytest.approx(demo.goal[2], abs=1e-3)
    done_t = ex.log.events[-1].t
    assert 1.5 * model.dmp.duration_ <= done_t < 1.5 * model.dmp.duration_ + 2.0
    assert np.mean(ex.log["stage"] == 0) == pytest.approx(np.mean(demo.labels == 0), abs=0.03)


def test_paper_goal_adaptation_without_the_moving_frame_reaches_a_shifted_goal(model, demo):
    shift = np.array([0.004, -0.003, 0.0])
    ex = Executor(model, goal=model.goal + shift, goal_ramp_s=0.0)
    robot = FakeRobot(demo.position[0], hole_offset=tuple(shift[:2]))
    run(ex, robot)
    assert ex.status.mode == "done" and not ex.motion.moving_frame
    np.testing.assert_allclose(robot.p, model.goal + shift, atol=1.5e-3)


def _relabelled(demo, names, labels):
    from tadmp.data import Demonstration

    return Demonstration(t=demo.t, position=demo.position, velocity=demo.velocity, force=demo.force,
                         labels=labels, stage_names=names, goal=demo.goal)  # fmt: skip


@pytest.mark.parametrize("n_stages", [2, 4])
def test_executor_runs_models_of_other_than_three_stages(demo, n_stages):
    from fake_robot import K as STIFFNESS
    from tadmp import TaskModel

    if n_stages == 2:  # free space, then everything in contact; no "insertion": resume next stage
        d = _relabelled(demo, ("free", "contact"), (demo.labels >= 1).astype(np.int64))
    else:  # the insertion split in two
        late = (demo.labels == 2) & (demo.t > 35.5)
        d = _relabelled(demo, ("approach", "alignment", "insertion", "seating"), demo.labels + late)
    model = TaskModel.learn(d, stiffness=STIFFNESS)
    ex, robot, _ = execute(model, d)
    assert ex.status.mode == "done" and ex.log["posterior"].shape[1] == n_stages
    assert np.mean(ex.log["stage"][: d.n_samples] == d.labels[: len(ex.log)]) > 0.9
    jam, robot, _ = execute(model, d, offset=(0.003, 0.0))
    assert jam.status.recovery_succeeded and jam.status.mode == "done"


@pytest.mark.parametrize("fast", [True, False])
def test_the_grace_period_holds_in_both_back_ends(model, demo, fast):
    inside = _push_after_recovery(model, demo, delay=0.2, fast=fast)
    assert inside.status.recovery_attempts == 1
    no_grace = _push_after_recovery(model, demo, delay=0.2, grace_s=0.0, fast=fast)
    assert no_grace.status.recovery_attempts == 2


class Shaking(FakeRobot):
    """FakeRobot that reports an extra 20 mm/s in z once ``after`` s have passed."""

    def __init__(self, *a, after=38.0, **kw):
        super().__init__(*a, **kw)
        self.after = after

    def observe(self):
        obs = super().observe()
        if obs.t > self.after:
            obs = obs._replace(velocity=obs.velocity + np.array([0.0, 0.0, 0.02]))
        return obs


def test_done_needs_the_tool_at_rest(model, demo):
    ex = Executor(model, recovery=False)
    run(ex, Shaking(demo.position[0], after=model.dmp.duration_ - 0.5))
    assert ex.status.abort_reason == "goal_not_reached"
    ex = Executor(model, recovery=False)
    run(ex, Shaking(demo.position[0], after=1e9))
    assert ex.status.mode == "done"


def test_a_failure_after_the_resume_stage_continues_with_the_goal_moved_to_the_hole(model, demo):
    """The resume policy's other branch: the failure came after the stage to replay, so the DMP
    continues where it paused, its goal moved by the offset the search found, with no hold."""
    import dataclasses

    early = dataclasses.replace(model, resume_stage="approach")
    ex, robot, _ = execute(early, demo, offset=(0.003, 0.0))
    assert ex.status.recovery_succeeded and ex.status.mode == "done"
    assert ex.motion.hold_xy is None  # no lateral hold in this branch
    # the goal moved with the hole: the setpoint ends in it, 3 mm from the demonstrated goal (an
    # unmoved goal would leave the peg in the hole, but pressed on its wall by the setpoint)
    hole = demo.goal[:2] + np.array([0.003, 0.0])
    np.testing.assert_allclose(robot.p[:2], hole, atol=1.2e-3)
    np.testing.assert_allclose(ex.log["command_position"][-1, :2], hole, atol=1.2e-3)
    assert robot.p[2] == pytest.approx(demo.goal[2], abs=1e-3)


def test_a_failure_in_free_flight_is_no_jam_and_starts_no_search(model, demo):
    """A sensor biased by 12 N from the start: the classifier reads contact, but the demonstration
    was in free space there. No spiral (it would climb away from a part that is not there): the
    execution aborts with free_space_failure and holds, saying what to check."""

    class Biased(FakeRobot):
        def observe(self):
            o = super().observe()
            return o._replace(force=o.force + np.array([3.0, -2.0, 12.0]))

    ex = Executor(model)
    cmds = run(ex, Biased(demo.position[0]), max_time=30.0)
    assert ex.status.mode == "aborted" and ex.status.abort_reason == "free_space_failure"
    assert "recovery" not in ex.log.mode_names_per_tick() and ex.status.recovery_attempts == 0
    assert "check the force sensor" in ex.status.message and "holding" in ex.status.message
    assert ex.status.detection_time_s < model.stage_starts[1]
    assert ex.motion.retract_target is None
    i = next(i for i, c in enumerate(cmds) if c.mode == "aborted")
    np.testing.assert_allclose([c.position for c in cmds[i:]], np.tile(cmds[i].position, (len(cmds) - i, 1)))


class TurningRobot(FakeRobot):
    """The fake robot with an orientation (it follows the commanded one at once) and a torque
    about the TCP: the peg rests on the side of the rim away from the hole when blocked."""

    def __init__(self, *a, q0=(0.0, 0.0, 0.0, 1.0), torque=True, **kw):
        super().__init__(*a, **kw)
        self.q = np.array(q0, dtype=float)
        self.with_torque = torque

    def apply(self, setpoint, q=None):
        if q is not None:
            self.q = np.array(q, dtype=float)
        return super().apply(setpoint)

    def observe(self):
        obs = super().observe()
        tau = None
        if self.with_torque:
            # on the rim: the centre of pressure 16 mm from the TCP, away from the hole's axis
            away = self.p[:2] - self.hole
            n = np.linalg.norm(away)
            c = 0.016 * away / n if n > 1e-9 and obs.force[2] > 2.0 else np.zeros(2)
            tau = np.array([c[1] * obs.force[2], -c[0] * obs.force[2], 0.0])
        return obs._replace(orientation=self.q.copy(), torque=tau)


def run_turning(ex, robot, max_time=90.0):
    obs, cmds = robot.observe(), []
    while robot.t < max_time and not ex.finished:
        cmd = ex.step(obs)
        cmds.append(cmd)
        obs = robot.apply(cmd.position, cmd.orientation)
    return cmds


def _yaw(q):
    x, y, z, w = q
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_commands_carry_no_orientation_unless_the_observations_do(model, demo):
    _ex, _robot, cmds = execute(model, demo)
    assert all(c.orientation is None and c.angular_velocity is None for c in cmds)


@pytest.mark.parametrize("fast", [True, False])
def test_the_rule_picks_the_rotational_search_when_torque_is_measured(model, demo, fast):
    q0 = (0.0, 0.0, np.sin(0.2), np.cos(0.2))  # the TCP turned 23 deg about z at the start
    ex = Executor(model, fast=fast)
    robot = TurningRobot(demo.position[0], hole_offset=(0.003, 0.0), q0=q0)
    cmds = run_turning(ex, robot)
    st_ = ex.status
    assert st_.recovery_strategy == "rotational" and st_.recovery_succeeded and st_.mode == "done"
    # it centred on the hole from the torque: the offset it found is the hole's, within 1 mm
    assert st_.recovery_offset_m[0] == pytest.approx(0.003, abs=1e-3)
    Q = np.array([c.orientation for c in cmds])
    np.testing.assert_allclose(np.linalg.norm(Q, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(Q[0], q0, atol=1e-12)  # the first observed orientation
    yaw = np.unwrap(_yaw(Q.T)) - 0.4
    # only about +z: x and y of the turned quaternion stay as q0's (zero)
    np.testing.assert_allclose(Q[:, :2], 0.0, atol=1e-12)
    assert np.abs(np.diff(yaw)).max() <= ex.config.max_angular_speed * ex.dt_nominal * (1 + 1e-9)
    W = np.array([c.angular_velocity for c in cmds])
    np.testing.assert_allclose(W[1:, 2], np.diff(yaw) / ex.dt_nominal, atol=1e-9)
    # the yaw found is held after the search: constant from the recovery to the end
    k = next(i for i, c in enumerate(cmds) if c.mode == "recovery")
    k_end = max(i for i, c in enumerate(cmds) if c.mode == "recovery")
    assert np.ptp(yaw[k_end + 1 :]) < 1e-12 and abs(yaw[k_end + 1]) > 0.0
    np.testing.assert_allclose(yaw[:k], 0.0, atol=1e-12)  # nothing turns before the failure
    assert abs(float(np.degrees(yaw[-1])) - st_.recovery_yaw_deg) <= 0.1


def test_without_torque_or_with_rule_model_the_spiral_runs(model, demo):
    for kw, torque in (({}, False), ({"strategy": "model"}, True), ({"strategy": "spiral"}, True)):
        ex = Executor(model, **kw)
        robot = TurningRobot(demo.position[0], hole_offset=(0.003, 0.0), torque=torque)
        run_turning(ex, robot)
        assert ex.status.recovery_strategy == "spiral" and ex.status.mode == "done", kw
        assert ex.status.recovery_yaw_deg == 0.0


def test_bad_rules_and_orientations_are_refused(model, demo):
    with pytest.raises(ConfigError, match="unknown recovery strategy 'wiggle'"):
        Executor(model, strategy="wiggle")
    with pytest.raises(ConfigError, match="max_angular_speed"):
        Executor(model, max_angular_speed=0.0)
    obs = TurningRobot(demo.position[0], q0=(0.0, 0.0, 0.0, 0.0)).observe()
    with pytest.raises(DataError, match="finite unit quaternion"):
        Executor(model).step(obs)


def test_a_non_finite_orientation_is_a_sensor_fault(model, demo):
    ex = Executor(model)
    robot = TurningRobot(demo.position[0])
    obs = robot.observe()
    for _ in range(100):
        obs = robot.apply(ex.step(obs).position)
    for i in range(40):  # NaN orientation for 40 ms: hold, then sensor_fault
        cmd = ex.step(obs._replace(t=obs.t + (i + 1) * 1e-3, orientation=np.full(4, np.nan)))
    assert ex.status.abort_reason == "sensor_fault"
    assert np.isfinite(cmd.orientation).all()


def test_the_commanded_yaw_rate_is_bounded_by_max_angular_speed(model, demo):
    # the sweep asks for up to 0.9 rad/s; a 0.2 rad/s bound must hold it back
    ex = Executor(model, max_angular_speed=0.2, strategy="rotational")
    robot = TurningRobot(demo.position[0], hole_offset=(0.003, 0.0), torque=False)
    cmds = run_turning(ex, robot, max_time=40.0)
    yaw = np.unwrap(_yaw(np.array([c.orientation for c in cmds]).T))
    steps = np.abs(np.diff(yaw))
    assert steps.max() <= 0.2 * ex.dt_nominal * (1 + 1e-9)
    assert steps.max() == pytest.approx(0.2 * ex.dt_nominal, rel=1e-6)  # the bound was reached


# ------------------------------------------------------------- following the learnt orientation
@pytest.fixture(scope="module")
def short_demo():
    """The synthetic demonstration in 19 s instead of 38 (the numpy back end's runs take half)."""
    from synthetic import synthetic_demo

    return synthetic_demo(0, duration=19.0)


@pytest.fixture(scope="module")
def model6_short(short_demo):
    from fake_robot import K
    from tadmp import TaskModel

    return TaskModel.learn(with_orientation(short_demo), stiffness=K)


@pytest.fixture(scope="module")
def model6(demo):
    from fake_robot import K
    from tadmp import TaskModel

    return TaskModel.learn(with_orientation(demo), stiffness=K)


def _angles_deg(Q, q):
    from scipy.spatial.transform import Rotation

    return np.degrees((Rotation.from_quat(Q) * Rotation.from_quat(q).inv()).magnitude())


def test_the_learnt_orientation_is_followed_from_the_observed_start(model6, demo):
    from scipy.spatial.transform import Rotation

    q_demo = with_orientation(demo).orientation
    q0 = (Rotation.from_rotvec([0.0, 0.1, 0.0]) * Rotation.from_quat(q_demo[0])).as_quat()
    ex = Executor(model6)  # both back ends: test_both_back_ends_command_and_log_the_same_pose
    cmds = run_turning(ex, TurningRobot(demo.position[0], q0=q0, torque=False))
    assert ex.status.mode == "done" and not ex.status.failure_detected
    Q = np.array([c.orientation for c in cmds])
    W = np.array([c.angular_velocity for c in cmds])
    assert _angles_deg(Q[0], q0) < 1e-9  # no jump at the start: the observed orientation
    goal = model6.orientation_dmp.goal_orientation_
    assert _angles_deg(Q[-1], goal) < 0.5  # the demonstrated goal orientation at the end
    # the same motion as the orientation DMP's rollout from that start, on the position's clock
    ro = model6.orientation_dmp.rollout(start_orientation=q0, dt=ex.dt_nominal)
    n = len(ro.t)
    assert _angles_deg(Q[:n], ro.orientation[: len(Q[:n])]).max() < 1e-6
    # the angular velocity is the orientation's rate (finite differences, world frame)
    rel = Rotation.from_quat(Q[2:]) * Rotation.from_quat(Q[:-2]).inv()
    fd = rel.as_rotvec() / (2 * ex.dt_nominal)
    np.testing.assert_allclose(W[1:-1], fd, atol=2e-3)
    assert np.abs(W).max() > 0.02  # it did turn
    steps = np.radians(_angles_deg(Q[1:], Q[:-1]))
    assert steps.max() <= ex.config.max_angular_speed * ex.dt_nominal * (1 + 1e-9)


def test_both_back_ends_command_and_log_the_same_pose(model, model6_short, short_demo):
    out = []
    for fast in (True, False):
        ex = Executor(model6_short, fast=fast)
        cmds = run_turning(ex, TurningRobot(short_demo.position[0], hole_offset=(0.003, 0.0)))
        assert ex.status.recovery_succeeded and ex.status.mode == "done"
        out.append((np.array([c.orientation for c in cmds]),
                    np.array([c.angular_velocity for c in cmds])))  # fmt: skip
        # the log keeps the pose of every tick it logs
        log = ex.log
        assert log.pose
        by_t = {c.t: c for c in cmds}
        rows = [by_t[t] for t in log["t"]]
        np.testing.assert_array_equal(log["command_orientation"], [c.orientation for c in rows])
        np.testing.assert_array_equal(log["command_angular_velocity"],
                                      [c.angular_velocity for c in rows])  # fmt: skip
        np.testing.assert_allclose(np.linalg.norm(log["orientation"], axis=1), 1.0, atol=1e-9)
        tq = log["torque"]
        assert np.isfinite(tq).all() and np.abs(tq[:, :2]).max() > 0.01  # the rim's torque
    (q1, w1), (q2, w2) = out
    assert q1.shape == q2.shape
    np.testing.assert_allclose(q1, q2, atol=1e-9)
    np.testing.assert_allclose(w1, w2, atol=1e-6)
    assert not Executor(model).log.pose  # a position-only model logs as before
    assert Executor(model, log_pose=True).log.pose
    _search_holds_the_learnt_orientation(ex, cmds, model6_short)


def _search_holds_the_learnt_orientation(ex, cmds, model6):
    """In a search the orientation at the failure turns about world z only; after it, the learnt
    orientation turned by the yaw found."""
    from scipy.spatial.transform import Rotation

    st_ = ex.status
    assert st_.recovery_strategy == "rotational" and st_.recovery_succeeded
    modes = [c.mode for c in cmds]
    k, k_end = modes.index("recovery"), len(modes) - 1 - modes[::-1].index("recovery")
    Q = np.array([c.orientation for c in cmds])
    rel = Rotation.from_quat(Q[k : k_end + 1]) * Rotation.from_quat(Q[k - 1]).inv()
    np.testing.assert_allclose(rel.as_rotvec()[:, :2], 0.0, atol=1e-9)
    assert np.abs(rel.as_rotvec()[:, 2]).max() > np.radians(0.3)  # it did turn
    W = np.array([c.angular_velocity for c in cmds])
    np.testing.assert_allclose(W[k + 1 : k_end + 1, :2], 0.0, atol=1e-9)
    yaw = np.radians(st_.recovery_yaw_deg)
    goal = (Rotation.from_rotvec([0, 0, yaw]) * Rotation.from_quat(
        model6.orientation_dmp.goal_orientation_)).as_quat()  # fmt: skip
    assert _angles_deg(Q[-1], goal) < 0.5


def test_a_new_goal_orientation_is_reached_and_the_rate_is_bounded(model6, demo):
    from scipy.spatial.transform import Rotation

    goal = (Rotation.from_rotvec([0.0, 0.0, np.radians(30)]) * Rotation.from_quat(
        model6.orientation_dmp.goal_orientation_)).as_quat()  # fmt: skip
    ex = Executor(model6, goal_orientation=goal, max_angular_speed=0.05)
    cmds = run_turning(ex, TurningRobot(demo.position[0], q0=(0.0, 0.0, 0.0, 1.0), torque=False))
    Q = np.array([c.orientation for c in cmds])
    assert _angles_deg(Q[-1], goal) < 0.5
    steps = np.radians(_angles_deg(Q[1:], Q[:-1]))
    assert steps.max() <= 0.05 * ex.dt_nominal * (1 + 1e-9)
    assert steps.max() == pytest.approx(0.05 * ex.dt_nominal, rel=1e-6)  # the bound acted


def test_follow_orientation_off_holds_the_first_and_bad_goals_are_refused(model, model6, demo):
    q0 = np.array([0.0, 0.0, np.sin(0.2), np.cos(0.2)])
    ex = Executor(model6, follow_orientation=False)
    cmds = run_turning(ex, TurningRobot(demo.position[0], q0=q0, torque=False), max_time=20.0)
    np.testing.assert_allclose([c.orientation for c in cmds], np.tile(q0, (len(cmds), 1)), atol=1e-12)
    with pytest.raises(ConfigError, match="goal_orientation needs a model with an orientation"):
        Executor(model, goal_orientation=(0.0, 0.0, 0.0, 1.0))
    with pytest.raises(ConfigError, match="unit quaternion"):
        Executor(model6, goal_orientation=(0.0, 0.0, 0.0, 2.0))


def _torque_model(demo, features):
    from fake_robot import K
    from tadmp import TaskModel

    rng = np.random.default_rng(1)
    torque = np.column_stack([0.016 * demo.force[:, 1], -0.016 * demo.force[:, 0],
                              rng.normal(0.0, 0.002, demo.n_samples)])  # fmt: skip
    d6 = with_orientation(demo).replace(torque=torque)
    return d6, TaskModel.learn(d6, stiffness=K, features=features)


def test_a_model_with_more_features_builds_them_online_as_it_learnt_them(short_demo):
    from tadmp.core.features import angular_velocity
    from tadmp.model.classify import classify_recording

    d6, m = _torque_model(short_demo, "all")
    ex = Executor(m)
    assert not ex.fast  # the reference tick builds the extra features
    w = angular_velocity(d6.t, d6.orientation)
    for i in range(d6.n_samples):  # the demonstration's own samples, as observations
        ex.step(Observation(d6.t[i], d6.position[i], d6.velocity[i], d6.force[i], d6.orientation[i],
                            d6.torque[i], w[i]))  # fmt: skip
        if ex.finished:
            break
    # the online posterior (one tick behind the first sample) is the offline one
    offline = classify_recording(m, d6).predicted
    online = ex.log["stage"].astype(int)
    assert np.mean(online == offline[1 : len(online) + 1]) > 0.99


def test_a_model_with_more_features_needs_them_in_every_observation(demo):
    _d6, m = _torque_model(demo, "paper+torque")
    robot = TurningRobot(demo.position[0], torque=False)
    with pytest.raises(DataError, match="need the torque in every observation"):
        Executor(m).step(robot.observe())
    ex = Executor(m)
    robot = TurningRobot(demo.position[0])
    obs = robot.observe()
    obs = obs._replace(torque=np.zeros(3))
    for _ in range(100):
        obs = robot.apply(ex.step(obs).position)
    for i in range(40):  # no torque for 40 ms: hold, then sensor_fault, as for a NaN force
        ex.step(obs._replace(t=obs.t + (i + 1) * 1e-3, torque=None))
    assert ex.status.abort_reason == "sensor_fault"


def test_a_detector_on_force_and_torque_runs_in_the_reference_tick(short_demo):
    from fake_robot import K
    from tadmp import TaskModel

    demo = short_demo
    d6, _ = _torque_model(demo, "paper")
    m = TaskModel.learn(d6, stiffness=K, detector_features="force+torque")
    ex = Executor(m)
    assert not ex.fast
    cmds = run_turning(ex, TurningRobot(demo.position[0], hole_offset=(0.003, 0.0)))
    assert ex.status.failure_detected and ex.status.recovery_succeeded and ex.status.mode == "done"
    assert np.isfinite([c.position for c in cmds]).all()
    with pytest.raises(DataError, match="judges force and torque"):
        Executor(m).step(TurningRobot(demo.position[0], torque=False).observe())
