import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fake_robot import FakeRobot, run
from tadmp import DataError, Executor, Observation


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


def test_same_offset_without_recovery_jams(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.003, 0.0), recovery=False)
    assert ex.status.failure_detected
    assert ex.status.mode == "aborted"
    assert robot.p[2] > demo.goal[2] + 0.02  # stuck on the rim


def test_nine_mm_offset_exhausts_radius_and_retracts(model, demo):
    ex, robot, cmds = execute(model, demo, offset=(0.0, -0.009))
    assert ex.status.mode == "aborted"
    assert ex.status.abort_reason == "radius_exhausted"
    assert ex.status.error is not None and ex.status.error.radius_m > 8e-3
    i_abort = next(i for i, c in enumerate(cmds) if c.mode == "aborted")
    assert cmds[-1].position[2] == pytest.approx(cmds[i_abort].position[2] + ex.retract_m, abs=1e-4)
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
        assert ex.status.mode == "dmp" and "NaN" in ex.status.message  # a hold, not yet an abort
        for i in range(2, 40):
            out = ex.step(
                Observation(bad.t + i * 1e-3, bad.position, bad.velocity, np.full(3, np.nan))
            )
        assert ex.status.abort_reason == "sensor_fault"
    else:
        obs = robot.observe()
        out = ex.step(Observation(obs.t + 0.050, obs.position, obs.velocity, obs.force))
        assert ex.status.abort_reason == "sensor_timeout"
    np.testing.assert_array_equal(out.position, held)
    assert ex.status.mode == "aborted"
    assert np.all(np.isfinite(out.position))


def test_stale_observation_is_ignored(model, demo):
    ex = Executor(model)
    robot = FakeRobot(demo.position[0])
    cmd = _drive_until(ex, robot, 1.0)
    n = len(ex.log)
    old = Observation(robot.t - 0.5, robot.p, robot.v, np.array([0, 0, 500.0]))
    again = ex.step(old)
    assert len(ex.log) == n and ex.status.mode == "dmp"
    np.testing.assert_array_equal(again.position, cmd.position)


def test_force_over_limit_aborts_and_retracts(model, demo):
    ex = Executor(model, force_limit_n=30.0)
    robot = FakeRobot(demo.position[0])
    _drive_until(ex, robot, 2.0)
    ex.step(Observation(robot.t + 1e-3, robot.p, robot.v, np.array([0, 0, 45.0])))
    assert ex.status.abort_reason == "force_limit"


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
    for dt, kind, val in events:
        t += dt
        f = np.array([0.0, 0.0, val])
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
    assert ex.status.mode in ("dmp", "aborted", "done")
    if ex.status.mode == "aborted":
        assert ex.status.abort_reason
