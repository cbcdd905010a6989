"""The mode table (tadmp.core.modes): well formed, followed by the executor, every row reachable."""

import numpy as np
import pytest

from fake_robot import FakeRobot, run
from tadmp import Executor, Observation
from tadmp.core import tick
from tadmp.core.modes import ABORT_REASONS, MODES, TRANSITIONS, HandBack, Mode, transition
from tadmp.core.recovery import STRATEGIES


def test_the_table_is_well_formed():
    reasons = [tr.reason for tr in TRANSITIONS]
    assert len(reasons) == len(set(reasons))
    assert MODES == ("replay", "recovery", "done", "aborted")
    for tr in TRANSITIONS:
        assert tr.source and tr.target not in tr.source and tr.guard
        assert Mode.DONE not in tr.source and Mode.ABORTED not in tr.source  # the ends are final
        assert not tr.retract or tr.target is Mode.ABORTED
    assert set(ABORT_REASONS) == {tr.reason for tr in TRANSITIONS if tr.target is Mode.ABORTED}
    with pytest.raises(KeyError, match="no transition 'jam'"):
        transition("jam")


@pytest.mark.parametrize("name", sorted(STRATEGIES))
def test_every_end_of_every_strategy_is_a_row_out_of_recovery(name):
    for reason in STRATEGIES[name].end_reasons:
        tr = transition(reason)
        assert Mode.RECOVERY in tr.source and tr.target is Mode.ABORTED


def test_the_compiled_tick_hands_back_with_the_table_codes():
    codes = (tick.INPUT, tick.FORCE_LIMIT, tick.FAILURE, tick.SEARCH_END, tick.PHASE_END,
             tick.CONTACT, tick.STAGE_BACK, tick.SLIPPED, tick.ENTERED)  # fmt: skip
    assert codes == tuple(int(c) for c in HandBack)


def test_a_transition_outside_the_table_is_an_error(model, demo):
    ex = Executor(model)
    ex.step(FakeRobot(demo.position[0]).observe())
    with pytest.raises(RuntimeError, match="'recovered' from mode 'replay' is not in the mode table"):
        ex.supervisor.go(0.0, "recovered", "")


class Scripted(FakeRobot):
    """FakeRobot with a scripted fault from t0 (s): force added, NaN, or a time jump."""

    def __init__(self, *a, fault=None, t0=2.0, **kw):
        super().__init__(*a, **kw)
        self.fault, self.t0 = fault, t0

    def observe(self):
        obs = super().observe()
        if self.fault is None or obs.t < self.t0:
            return obs
        kind, value = self.fault
        if kind == "force":
            return obs._replace(force=obs.force + np.asarray(value))
        if kind == "nan":
            return obs._replace(force=np.full(3, np.nan))
        return obs._replace(t=obs.t + value)  # "late": every sample from t0 comes late


SCENARIOS = {
    # reason: (executor options, robot options)
    "workspace": ({"workspace": np.array([[-1, -1, 0.25], [1, 1, 1.0]])}, {}),
    "sensor_timeout": ({}, {"fault": ("late", 0.6)}),
    "sensor_fault": ({}, {"fault": ("nan", None)}),
    "force_limit": ({}, {"fault": ("force", (0.0, 0.0, 80.0))}),
    "failure": ({}, {"hole_offset": (0.003, 0.0)}),
    "free_space_failure": ({}, {"fault": ("force", (3.0, -2.0, 12.0))}),  # a biased sensor
    # the failures no force threshold sees: the fixture 5 mm higher, the gripper empty, the hole
    # blocked halfway down
    "fixture_displaced": ({}, {"fixture_dz": 0.005}),
    "no_contact": ({"contact_wait_s": 2.0}, {"peg": False}),  # the opt-in rule
    "part_dropped": ({}, {"drop_at": 4.0, "weight": 1.5}),  # the tool grows lighter
    "part_slipped": ({}, {"hole_offset": (0.003, 0.0), "grip": 3.0}),  # a weak grip on the rim
    "blocked": ({}, {"debris": 0.015}),
    "repeated_failure": ({"max_recoveries": 0}, {"hole_offset": (0.003, 0.0)}),
    "recovered": ({}, {"hole_offset": (0.003, 0.0)}),
    "radius_exhausted": ({}, {"hole_offset": (0.0, -0.009)}),
    # a force bias that appears during the search: the force control would climb away
    "search_bound": ({}, {"hole_offset": (0.003, 0.0), "fault": ("force", (0.0, 0.0, 15.0)),
                          "t0": 35.0}),
    "timeout": ({"recovery_params": {"timeout_s": 2.0}}, {"hole_offset": (0.003, 0.0)}),
    # the rotational search without a torque reading sweeps the yaw only: the offset defeats it
    "sweep_exhausted": ({"strategy": "rotational", "rotational_params": {"max_yaw": 0.05, "sweeps": 1}},
                        {"hole_offset": (0.003, 0.0)}),
    "done": ({}, {}),
    "goal_not_reached": ({"recovery": False, "force_limit_n": 100.0}, {"hole_offset": (0.003, 0.0)}),
}


@pytest.mark.parametrize("reason", [tr.reason for tr in TRANSITIONS])
def test_every_row_of_the_table_fires(model, demo, reason):
    if reason == "stopped":  # from outside the loop
        ex = Executor(model)
        robot = FakeRobot(demo.position[0])
        obs = robot.observe()
        for _ in range(100):
            obs = robot.apply(ex.step(obs).position)
        ex.halt(obs.t, "stopped", "stop requested")
        ex.step(Observation(obs.t + 1e-3, obs.position, obs.velocity, obs.force))
        kinds = [e.kind for e in ex.log.events]
    else:
        options, robot_options = SCENARIOS[reason]
        ex = Executor(model, **options)
        run(ex, Scripted(demo.position[0], **robot_options), max_time=90.0)
        kinds = [e.kind for e in ex.log.events]
    tr = transition(reason)
    if tr.target is Mode.ABORTED:
        assert ex.status.mode == "aborted" and ex.status.abort_reason == reason
        assert ex.motion.retract_target is not None if tr.retract else ex.motion.retract_target is None
    else:
        assert reason in kinds


def test_the_architecture_page_prints_the_table_as_it_is():
    from pathlib import Path

    from tadmp.core.modes import markdown_table

    page = (Path(__file__).parents[2] / "docs" / "architecture.md").read_text()
    start = page.index("<!-- generated: mode-table -->\n") + len("<!-- generated: mode-table -->\n")
    assert page[start : page.index("\n<!-- end generated -->", start)] == markdown_table()
