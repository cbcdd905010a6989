"""The fused steady tick (tadmp.core.tick) gives the same execution as the Python executor.

Two executors run the same scenario: the fused tick (default) and the numpy reference
(``fast=False``); their logs, events and status must agree. The scenarios reach every hand-back of
the fused tick (tadmp.core.modes.HandBack): a sensor gap, NaN and stale samples (INPUT), a force
spike (FORCE_LIMIT), a jam (FAILURE), each end of a spiral search (SEARCH_END), the end of the phase
(PHASE_END), and the re-packing into a search, after it (held lateral setpoint, grace period) and
during a moving goal frame.
"""

from collections import Counter

import numpy as np
import pytest

from fake_robot import FakeRobot, run
from tadmp import Executor
from tadmp.config import EXECUTOR
from tadmp.core import kernels, tick
from tadmp.core.modes import HandBack

pytestmark = pytest.mark.skipif(not kernels.AVAILABLE, reason="numba is not installed")


class Faulty(FakeRobot):
    """FakeRobot whose observations are damaged at given times (s): kind in nan/stale/spike/gap."""

    def __init__(self, *a, faults=(), **kw):
        super().__init__(*a, **kw)
        self.faults = list(faults)
        self.last = None

    def observe(self):
        obs = super().observe()
        for t0, t1, kind in self.faults:
            if t0 <= obs.t < t1:
                if kind == "nan":
                    obs = obs._replace(force=np.full(3, np.nan))
                elif kind == "stale" and self.last is not None:
                    obs = self.last
                elif kind == "spike":
                    obs = obs._replace(force=np.array([0.0, 0.0, 100.0]))
                elif kind == "gap":
                    obs = obs._replace(t=obs.t + 0.03)
                elif kind == "stall":
                    obs = obs._replace(t=obs.t + 0.6)
                elif kind == "push":  # a light sideways push, under the force margin
                    obs = obs._replace(force=obs.force + np.array([4.5, 0.0, 0.0]))
        self.last = obs
        return obs


def _count_codes(ex):
    codes = Counter()
    fused, C, S = ex._fused_tick, ex._fused.C, ex._fused.S

    def counting(*obs):
        searching = S[tick.SF_MODE] == C[tick.CF_RECOVERY_CODE]
        k = fused(*obs)
        codes[HandBack(k) if k < 0 else ("search" if searching else "tick")] += 1
        return k

    ex._fused_tick = counting
    return codes


def _run_two(model, make_robot, max_time=45.0, **kw):
    out = []
    for fast in (True, False):
        ex = Executor(model, fast=fast, **kw)
        codes = _count_codes(ex) if fast else None
        run(ex, make_robot(), max_time=max_time)
        out.append((ex, codes))
    return out


def _assert_same(results):
    (a, codes), (b, _) = results
    la, lb = a.log.array(), b.log.array()
    assert la.shape == lb.shape
    np.testing.assert_allclose(la, lb, atol=1e-9)
    ev = [[(round(e.t, 6), e.kind, e.message) for e in x.log.events] for x in (a, b)]
    assert ev[0] == ev[1]
    sa, sb = a.status.as_dict(), b.status.as_dict()
    for key in ("recovery_duration_s", "recovery_radius_m", "detection_time_s", "recovery_offset_m"):
        assert sa.pop(key) == pytest.approx(sb.pop(key), abs=1e-9)
    assert sa == sb
    return codes


def test_nominal_run_is_fused_and_equal(model, demo):
    codes = _assert_same(_run_two(model, lambda: FakeRobot(demo.position[0])))
    assert codes[HandBack.PHASE_END] == 1  # the phase ran out once; the settling tail in Python
    assert codes["tick"] > 0.9 * demo.n_samples


def test_jam_recovery_and_resume_are_equal(model, demo):
    robot = lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0))
    results = _run_two(model, robot, max_time=90.0)
    codes = _assert_same(results)
    ex = results[0][0]
    assert ex.status.recovery_succeeded and ex.status.mode == "done"
    assert codes[HandBack.FAILURE] == 1 and codes[HandBack.SEARCH_END] == 1
    assert codes["tick"] > 0.5 * demo.n_samples
    assert codes["search"] > 0.9 * 1e3 * ex.status.recovery_duration_s


def test_with_recovery_off_a_failure_hands_back_once_and_stays_equal(model, demo):
    """A 3 mm jam without recovery: the first flagged tick says the failure in Python; from
    then on a failure is not acted on, so the compiled tick goes on with it flagged."""
    robot = lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0))
    results = _run_two(model, robot, max_time=60.0, recovery=False)
    codes = _assert_same(results)
    ex = results[0][0]
    log = ex.log
    flagged = int(np.count_nonzero(log["failure"] > 0))
    assert ex.status.failure_detected and flagged > 1000
    assert codes[HandBack.FAILURE] == 1
    assert [e.kind for e in log.events].count("failure") == 1


@pytest.mark.parametrize(
    ("scene", "reason"),
    [({}, None), ({"fixture_dz": 0.005}, "fixture_displaced"), ({"fixture_dz": -0.008}, "no_contact"),
     ({"peg": False}, "no_contact"), ({"debris": 0.015}, "blocked")],
)  # fmt: skip
def test_the_contact_watch_hands_back_once_and_stays_equal(model, demo, scene, reason):
    """The first contact (or its deadline, the missing-contact rule on) hands back once (the
    payload watch off: with it, each tick over its lower force is handed back too); the watch
    ends or aborts alike."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], **scene), max_time=60.0,
                       contact_wait_s=2.0, drop_force_n=None)  # fmt: skip
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.abort_reason == reason
    assert codes[HandBack.CONTACT] == 1
    assert codes["tick"] > 0.5 * 1e3 * float(model.stage_starts[1])  # fused until the contact


@pytest.mark.parametrize("drop_at", [3.0, 9.0, 13.0])
def test_a_dropped_part_aborts_alike_in_both_back_ends(model, demo, drop_at):
    """The tool grows lighter in free space: the compiled tick hands the ticks over the payload
    watch's force back, and both back ends abort part_dropped on the same tick. Within reach of
    a raised fixture (13 s: 6 mm above the demonstrated contact), the replay pauses and the probe
    goes down first, in Python, in both."""
    # 1.5 N: under the contact force (2 N), which the noise's peaks would otherwise reach
    results = _run_two(model, lambda: FakeRobot(demo.position[0], drop_at=drop_at, weight=1.5),
                       max_time=30.0)  # fmt: skip
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.abort_reason == "part_dropped"
    assert drop_at + EXECUTOR.drop_hold_s <= st.detection_time_s <= drop_at + 0.6
    assert codes[HandBack.CONTACT] >= 1e3 * EXECUTOR.drop_hold_s  # each tick of the span
    assert codes["tick"] > 0.9e3 * drop_at  # fused until the drop
    probed = [e for e in results[0][0].log.events if e.kind == "probe"]
    assert len(probed) == (drop_at == 13.0), probed
    if probed:
        assert "no raised fixture holds it up" in st.message


def test_deep_in_the_hole_the_insertion_alone_is_judged_alike(model, demo):
    """With insertion_alone_m, that far below the first contact (and above the goal) the
    detector judges the last stage alone (no neighbour), whatever stage is sensed: the logged
    distance and threshold are the insertion's there, in both back ends alike, and the blocked
    hole is named."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], debris=0.015), max_time=60.0,
                       insertion_alone_m=0.005)  # fmt: skip
    _assert_same(results)
    ex = results[0][0]
    log = ex.log
    z, f = log["position"][:, 2], log["force"]
    deep = ex.contact.deep_mask(z, np.linalg.norm(f, axis=1))
    det, K = model.detector, len(model.stage_names)
    assert deep.sum() > 100 and ex.status.abort_reason == "blocked", ex.status.message
    np.testing.assert_allclose(log["threshold"].ravel()[deep], det.thresholds_[K - 1])
    np.testing.assert_allclose(log["distance"].ravel()[deep], det.distance(f[deep], K - 1),
                               rtol=1e-9)  # fmt: skip
    shallow = ~deep & (log["stage"].ravel() == K - 1)  # the insertion or the stage before it
    best = np.min(det.distances(f[shallow])[:, K - 2 :] / det.thresholds_[K - 2 :], axis=1)
    np.testing.assert_allclose((log["distance"] / log["threshold"]).ravel()[shallow], best,
                               rtol=1e-9)  # fmt: skip


def test_a_part_that_slips_on_the_rim_aborts_alike_in_both_back_ends(model, demo):
    """A grip weaker than the press on the rim: the tool goes on down; the compiled tick keeps
    the slip watch's span and hands the slip back once."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0),
                                                grip=3.0), max_time=60.0)  # fmt: skip
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.abort_reason == "part_slipped" and codes[HandBack.SLIPPED] == 1
    assert "slid up in the gripper" in st.message


def test_a_part_that_slips_during_the_search_aborts_alike_in_both_back_ends(model, demo):
    """A grip that holds the replay's press on the rim (the detector flags first) but not the
    search's harder one: the tool goes down under the search's press, and the slip watch,
    judging the search too, ends it: part_slipped, handed back once from the compiled search."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0),
                                                grip=8.5), max_time=90.0,
                       strategy="spiral", recovery_params={"contact_force_n": 10.0})  # fmt: skip
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.abort_reason == "part_slipped" and st.recovery_attempts == 1, st.message
    assert codes[HandBack.SLIPPED] == 1 and codes["search"] > 100


def test_a_part_lost_after_the_first_contact_is_found_at_the_goal_alike(model, demo):
    """The payload watch judges flight only while nothing has touched (past the first contact
    the force may be a press); the empty tool reaches the goal lighter, and the probe below it
    (Python's, after the phase) meets nothing: part_dropped, in both back ends alike."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], drop_at=24.0, weight=1.5),
                       max_time=60.0)  # fmt: skip
    _assert_same(results)
    ex = results[0][0]
    st = ex.status
    assert ex.contact.contact_z is not None and st.abort_reason == "part_dropped", st.message
    assert st.detection_time_s > ex.tau * model.dmp.duration_  # at the goal, not in flight
    assert "lighter at the goal and a probe 15 mm down met nothing" in st.message
    assert [e.kind for e in ex.log.events if e.kind not in ("stage_back", "recovery", "resume")][-2:] == [
        "probe", "aborted"]


def test_an_execution_that_never_touched_probes_below_its_goal_alike(model, demo):
    """An empty gripper reaches the goal with nothing touched (the progress watch sees the tool
    follow the setpoint, as it does when a part enters the hole without touching, and says
    nothing): the probe goes probe_depth_m further down, touches nothing, and aborts
    no_contact. The compiled tick runs the whole replay; the probe runs after the phase."""
    from tadmp.config import EXECUTOR

    results = _run_two(model, lambda: FakeRobot(demo.position[0], peg=False), max_time=60.0)
    codes = _assert_same(results)
    # the sensed stage lags the phase here, but the tool follows the setpoint: the compiled tick
    # hands nothing back for the progress watch, and runs the whole replay
    assert codes[HandBack.FAILURE] == 0 and codes["tick"] > 0.9 * demo.n_samples
    ex = results[0][0]
    st, log = ex.status, ex.log
    assert st.abort_reason == "no_contact" and "nor by a probe 15 mm" in st.message
    assert [e.kind for e in log.events if e.kind != "stage_back"] == ["probe", "aborted"]
    probe_t = next(e.t for e in log.events if e.kind == "probe")
    end_t = next(e.t for e in log.events if e.kind == "aborted")
    # the setpoint went the whole depth at the probe's speed, along z only, then aborted
    assert end_t - probe_t == pytest.approx(EXECUTOR.probe_depth_m / EXECUTOR.probe_speed, abs=0.05)
    t, cmd = log["t"].ravel(), log["command_position"]
    at = np.searchsorted(t, [probe_t, end_t])
    drop = cmd[at[0], :] - cmd[at[1], :]
    assert drop[2] == pytest.approx(EXECUTOR.probe_depth_m, abs=1e-4)
    np.testing.assert_allclose(drop[:2], 0.0, atol=1e-9)
    assert not st.recovery_attempts  # no contact search in empty space
    # the probe off: the end says that nothing was touched, done
    off = _run_two(model, lambda: FakeRobot(demo.position[0], peg=False), max_time=60.0,
                   probe_depth_m=None)  # fmt: skip
    _assert_same(off)
    st, log = off[0][0].status, off[0][0].log
    assert st.mode == "done" and "no contact was felt at any time" in st.message
    assert [e.kind for e in log.events if e.kind != "stage_back"] == ["untouched", "done"]
    ex, _ = _run_two(model, lambda: FakeRobot(demo.position[0]), max_time=60.0)[0]
    assert {"untouched", "probe"}.isdisjoint(e.kind for e in ex.log.events)  # a run that touched


def test_a_part_that_went_in_untouched_is_seated_by_the_probe_alike(model, demo):
    """A fixture 4 mm lower than demonstrated, the part over the hole: nothing touches on the
    way, and the part stops 4 mm above the hole's bottom. The probe goes down until it touches
    the bottom, releases the press, and ends done, saying how far below the goal."""
    results = _run_two(model, lambda: FakeRobot(demo.position[0], fixture_dz=-0.004),
                       max_time=60.0)  # fmt: skip
    _assert_same(results)
    ex = results[0][0]
    st, log = ex.status, ex.log
    assert st.mode == "done" and not st.recovery_attempts
    assert [e.kind for e in log.events if e.kind != "stage_back"] == ["probe", "done"]
    assert "nothing was felt until the probe touched" in st.message
    below = float(st.message.split("probe touched ")[1].split(" mm")[0])
    assert 4.0 <= below <= 5.5, st.message  # the bottom, and the spring's lag to the contact force
    z = log["position"][:, 2]
    from synthetic import GOAL

    assert z[-1] == pytest.approx(GOAL[2] - 0.004, abs=3e-4)  # at rest on the bottom
    # the last setpoint is where the tool touched (the probe's seat; the contact watch does not
    # take the probe's touch for a first contact): the press released
    seat = log["command_position"][-1, 2]
    assert ex.contact.contact_z is None and abs(seat - z[-1]) < 3e-4
    assert log["command_position"][:, 2].min() < seat - 0.5e-3  # it pressed


def test_a_stage_that_outlasts_the_demonstrated_one_fails_alike(model, demo):
    """The progress watch (on by default): the phase past the sensed stage's demonstrated end by
    progress_slack_s, the tool held from the setpoint, is a failure; on the rim, pressing no
    harder than the force margin lets the detector see: a search. Both back ends alike."""
    scene, searched, stage = {"hole_offset": (0.003, 0.0), "press_limit": 7.5}, True, 1
    results = _run_two(model, lambda: FakeRobot(demo.position[0], **scene), max_time=90.0)
    codes = _assert_same(results)
    ex = results[0][0]
    st = ex.status
    assert st.failure_detected
    name = model.stage_names[stage]
    first = next(e for e in ex.log.events if e.kind in ("failure", "aborted"))
    assert f"no progress in {name}" in first.message
    end = float(model.stage_starts[stage + 1])
    slack = EXECUTOR.progress_slack_s
    # past the stage's end by the slack, and sensed for the slack (a stage sensed again restarts it)
    assert end + slack < st.detection_time_s <= end + 2 * slack + 0.05
    assert codes[HandBack.FAILURE] == 1
    assert st.recovery_attempts == int(searched)
    assert "the tool held" in first.message
    # the rule off: the same runs end otherwise, unflagged until then
    off = Executor(model, progress_slack_s=None)
    run(off, FakeRobot(demo.position[0], **scene), max_time=90.0)
    assert off.status.detection_time_s is None or off.status.detection_time_s > st.detection_time_s + 1.0


@pytest.mark.parametrize(
    ("spiral", "reason"),
    [({"pattern": "constant_speed"}, None), ({"max_radius": 1.5e-3}, "radius_exhausted"),
     ({"timeout_s": 2.0}, "timeout"), ({"descent_bound_m": 1e-3}, "search_bound")],
)  # fmt: skip
def test_search_variants_and_their_ends_are_equal(model, demo, spiral, reason):
    robot = lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0))
    results = _run_two(model, robot, max_time=90.0, recovery_params=spiral)
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.abort_reason == reason and codes["search"] > 1000
    if reason is not None:
        assert str(st.error) == str(results[1][0].status.error)


def test_moving_goal_frame_is_equal(model, demo):
    shift = np.array([0.004, -0.003, 0.0])
    results = _run_two(
        model,
        lambda: FakeRobot(demo.position[0], hole_offset=tuple(shift[:2])),
        goal=model.goal + shift,
    )
    codes = _assert_same(results)
    assert results[0][0].status.mode == "done" and codes["tick"] > 0.9 * demo.n_samples


@pytest.mark.parametrize(
    ("faults", "mode"),
    [
        ([(5.0, 5.005, "nan"), (6.0, 6.01, "stale")], "done"),  # ridden out
        ([(5.0, 5.001, "gap")], "done"),  # held, resumed
        ([(5.0, 5.001, "stall")], "aborted"),  # sensor_timeout
        ([(5.0, 5.1, "nan")], "aborted"),  # sensor_fault
        ([(5.0, 5.001, "spike")], "aborted"),  # force_limit
    ],
)
def test_faults_hand_back_and_stay_equal(model, demo, faults, mode):
    results = _run_two(model, lambda: Faulty(demo.position[0], faults=faults))
    codes = _assert_same(results)
    assert results[0][0].status.mode == mode
    assert codes[HandBack.INPUT] + codes[HandBack.FORCE_LIMIT] >= 1


def test_a_sustained_light_push_fails_in_both_back_ends_alike(model, demo):
    """The sustained rule: a push under the force margin, abnormal for ``sustain`` samples, is a
    failure; the compiled tick counts that run as the reference does."""
    det = model.detector
    assert det.sustain == 2000 and det.min_failure_force_n_ > 0.0
    results = _run_two(model, lambda: Faulty(demo.position[0], faults=[(22.0, 40.0, "push")]),
                       recovery=False)  # fmt: skip
    codes = _assert_same(results)
    st = results[0][0].status
    assert st.failure_detected and codes[HandBack.FAILURE] >= 1
    log = results[0][0].log
    t = log["t"] - log["t"][0]
    i = int(np.argmax(log["failure"] > 0))  # the first flagged tick
    over = log["distance"][: i + 1] > log["threshold"][: i + 1]
    run_len = i + 1 - (np.flatnonzero(~over)[-1] + 1 if (~over).any() else 0)
    assert run_len == det.sustain and t[i] >= 22.0 + 2.0  # flagged on the sustain-th sample
    assert np.max(np.linalg.norm(log["force"][: i + 1], axis=1)) < det.min_failure_force_n_


def test_the_scaled_sustained_rule_counts_alike_in_both_back_ends(model, demo):
    """The sustained rule counts distances over ``sustain_scale_`` times the threshold: the
    light push of the test above, under a scale over its largest ratio, fails in neither back
    end, and both run alike."""
    import copy

    from tadmp import FailureDetector

    def pushed(m):
        return _run_two(m, lambda: Faulty(demo.position[0], faults=[(22.0, 40.0, "push")]),
                        recovery=False)  # fmt: skip

    log = pushed(model)[1][0].log
    t = log["t"] - log["t"][0]
    during = (t > 22.0) & (t < 40.0)
    ratio = float(np.max(log["distance"][during] / log["threshold"][during]))
    det = model.detector
    scaled = copy.copy(model)
    scaled.detector = FailureDetector.from_arrays(
        det.get_params(), {**det.fitted_arrays(), "sustain_scale": np.array([1.5 * ratio])})
    assert scaled.detector.sustain_scale_ == pytest.approx(1.5 * ratio) and ratio > 1.0
    results = pushed(scaled)
    codes = _assert_same(results)
    assert not results[0][0].status.failure_detected
    assert codes[HandBack.FAILURE] == 0  # the compiled count never flagged either


def test_workspace_clip_is_equal(model, demo):
    lo = demo.position.min(axis=0) - 0.01
    hi = demo.position.max(axis=0) + 0.01
    hi[0] = np.percentile(demo.position[:, 0], 60)  # the setpoint must be clipped in x
    results = _run_two(model, lambda: FakeRobot(demo.position[0]), max_time=10.0,
                         workspace=np.array([lo, hi]), sensor_timeout_s=1.0,
                         resume_timeout_s=1.0)  # fmt: skip
    _assert_same(results)
    cmd = results[0][0].log["command_position"]
    assert cmd[:, 0].max() <= hi[0] + 1e-12 and np.isclose(cmd[:, 0].max(), hi[0])


def _drive(model, demo, ticks):
    """An executor and its robot after ``ticks`` fused ticks; the last observation."""
    ex = Executor(model)
    robot = FakeRobot(demo.position[0])
    obs = robot.observe()
    for _ in range(ticks):
        obs = robot.apply(ex.step(obs).position)
    return ex, robot, obs


def test_halt_while_fused_takes_the_state_back(model, demo):
    ex, robot, obs = _drive(model, demo, 2000)
    assert ex._packed
    before = ex.log["command_position"][-1].copy()
    ex.halt(obs.t, "stopped", "stop requested")
    cmd = ex.step(robot.apply(before))
    assert ex.status.mode == "aborted" and ex.status.abort_reason == "stopped"
    np.testing.assert_allclose(cmd.position, before, atol=1e-12)  # holds where it was


def test_fused_layout_round_trips(model, demo):
    """Pack then unpack leaves the executor's state as it was."""
    ex, _, _ = _drive(model, demo, 500)
    ex._unpack()
    detector = ex.perception.detector
    state = (ex._t_prev, ex.dmp.time, ex.motion.cmd.copy(), detector.get_online_state(),
             ex.dmp.position.copy())
    ex._pack()
    ex._unpack()
    assert ex._t_prev == state[0] and ex.dmp.time == state[1]
    assert detector.get_online_state() == state[3]
    for x, y in zip((ex.motion.cmd, ex.dmp.position), state[2:5:2], strict=True):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("searching", [False, True])
def test_every_packed_entry_is_handed_over(model, demo, searching):
    """The executor packs exactly the layout's "state" and "input" entries of S (and the spiral's
    while searching): an entry added to one side and not the other fails here."""
    ex = Executor(model)
    robot = FakeRobot(demo.position[0], hole_offset=(0.003, 0.0) if searching else (0.0, 0.0))
    obs = robot.observe()
    while ex.status.mode != ("recovery" if searching else "replay") or not ex._packed:
        obs = robot.apply(ex.step(obs).position)
    S = tick.LAYOUT.vectors["S"]
    expected = set(S.names("state")) | set(S.names("input"))
    if searching:
        expected |= set(S.names("spiral"))
    ex._unpack()
    packed = set(ex._packed_values())
    if searching:  # the strategy's state goes with it, under the layout's prefix
        packed |= {tick.SPIRAL + name for name in ex.strategy.get_state()}
    assert packed == expected
    C = tick.LAYOUT.vectors["C"]
    assert set(tick.SPIRAL_PARAMS) == set(ex.strategy.get_params())
    assert all(n in C.roles for n in ("w", "thr", "weights"))


def test_the_dimensions_come_from_the_model(demo):
    """A model with a fourth position axis (a rail coupled to z, say): the packed layout, the
    kernels, the reference and the log all take their widths from the model, and the fused tick
    stays equal to the reference."""
    from tadmp import Observation, TaskModel
    from tadmp.core import DMP, FailureDetector, StageClassifier
    from tadmp.core.features import stage_features

    t = demo.t - demo.t[0]
    pos = np.column_stack([demo.position, 0.5 * demo.position[:, 2]])
    vel = np.column_stack([demo.velocity, 0.5 * demo.velocity[:, 2]])
    goal = np.append(demo.goal, 0.5 * demo.goal[2])
    labels = demo.require_labels()
    clf = StageClassifier().fit(stage_features(pos, demo.force, vel, goal), labels,
                                dt=demo.sample_period)  # fmt: skip
    det = FailureDetector(persistence=10).fit(demo.force, labels, n_stages=3)
    first = np.array([np.argmax(labels == k) for k in range(3)])
    model = TaskModel(dmp=DMP().fit(t, pos), classifier=clf, detector=det,
                      stage_names=demo.stage_names, goal=goal, stage_starts=t[first],
                      stage_start_positions=pos[first], info={"sample_period_s": 1e-3})  # fmt: skip
    assert (model.position_dim, model.force_dim) == (4, 3)

    def replay(ex):
        """A robot that follows the setpoint with a lag and feels the demonstrated force."""
        p, obs = pos[0].copy(), None
        for i in range(int(40 / 1e-3)):
            force = demo.force[min(i, demo.n_samples - 1)]
            obs = Observation(i * 1e-3, p.copy(), np.zeros(4) if obs is None else
                              (p - obs.position) / 1e-3, force)  # fmt: skip
            cmd = ex.step(obs)
            if ex.finished:
                break
            p = p + 0.1 * (cmd.position - p)

    logs, codes = [], Counter()
    for fast in (True, False):
        ex = Executor(model, fast=fast, recovery=False)
        if fast:
            codes = _count_codes(ex)
        replay(ex)
        assert ex.status.mode == "done", ex.status.message
        logs.append(ex.log)
    assert codes["tick"] > 0.9 * demo.n_samples  # the fused tick ran the 4 axes
    assert logs[0].columns["command_position"].stop - logs[0].columns["command_position"].start == 4
    np.testing.assert_allclose(logs[0].array(), logs[1].array(), atol=1e-9)
    np.testing.assert_allclose(logs[0]["command_position"][-1], goal, atol=2e-3)


def test_after_a_resume_an_earlier_stage_is_not_judged_in_either_back_end(demo):
    """A two-stage model (free, contact): after the search the part slides down the hole without
    force and reads as free flight for seconds, the phase long past free flight's end; the
    progress watch does not judge a stage before the one the replay resumed at, and the
    compiled tick hands back only the detector's one failure."""
    from fake_robot import K as STIFFNESS
    from tadmp import TaskModel
    from tadmp.data import Demonstration

    two = Demonstration(t=demo.t, position=demo.position, velocity=demo.velocity, force=demo.force,
                        labels=(demo.labels >= 1).astype(np.int64), stage_names=("free", "contact"),
                        goal=demo.goal)  # fmt: skip
    model = TaskModel.learn(two, stiffness=STIFFNESS)
    results = _run_two(model, lambda: FakeRobot(demo.position[0], hole_offset=(0.003, 0.0)),
                       max_time=90.0)  # fmt: skip
    codes = _assert_same(results)
    ex = results[0][0]
    assert ex.status.mode == "done" and ex.status.recovery_attempts == 1
    backs = [e for e in ex.log.events if e.kind == "stage_back"]
    assert backs and all("from contact to free" in e.message for e in backs)
    assert codes[HandBack.FAILURE] == 1


def test_a_part_that_slides_over_the_hole_early_enters_alike(model, demo):
    """The hole nearer the demonstrated first contact: the part touches the rim, slides over
    the hole halfway through the replay's alignment and drops into its mouth; the compiled tick
    hands back once (ENTERED) and both back ends resume the insertion on the same tick, seconds
    before the demonstrated one. With the rule off the alignment runs on over the hole."""
    robot = lambda: FakeRobot(demo.position[0], hole_offset=(0.0025, 0.0005))
    results = _run_two(model, robot, max_time=60.0)
    codes = _assert_same(results)
    ex = results[0][0]
    kinds = [e.kind for e in ex.log.events if e.kind != "stage_back"]
    assert kinds[0] == "entered" and ex.status.mode == "done", ex.status.message
    assert codes[HandBack.ENTERED] == 1
    entered = next(e for e in ex.log.events if e.kind == "entered")
    assert entered.t < float(model.stage_starts[2]) - 4.0
    assert "below its first contact, pressing nothing" in entered.message
    off = _run_two(model, robot, max_time=60.0, entry_depth_m=None)
    _assert_same(off)
    assert "entered" not in [e.kind for e in off[0][0].log.events]
    assert off[0][0].log["t"][-1] > ex.log["t"][-1] + 4.0  # the alignment ran out first
