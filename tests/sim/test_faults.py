"""Every runtime fault, injected into the simulator end to end, ends in its defined transition."""

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from tadmp.errors import ConfigError
from tadmp.executor import Observation
from tadmp.sim.case import SimCase, run_case
from tadmp.sim.faults import FAULT_KINDS, Fault, parse_fault


@pytest.mark.parametrize(
    ("fault", "reason", "event"),
    [
        ("dropout@5:1.0", "sensor_timeout", "no sensor data for"),
        ("stale@5:1.0", "sensor_timeout", "no sensor data for"),
        ("nan@5:0.1", "sensor_fault", "sensor data is NaN or infinite: holding position"),
        ("inf@5:0.1", "sensor_fault", "sensor data is NaN or infinite: holding position"),
        ("spike@5:0.01", "force_limit", "exceeded the limit of 60 N: retracting"),
        ("workspace", "workspace", "is outside the workspace"),
        ("bias@2", "free_space_failure", "check the force sensor"),
    ],
)
def test_fault_ends_in_its_transition(teleop_model, fault, reason, event):
    s = run_case(teleop_model, SimCase(fault=fault)).summary
    assert s["status"] == "aborted" and s["abort_reason"] == reason, s["message"]
    assert not s["success"]
    assert s["finite_commands"]
    assert any(event in e["message"] for e in s["events"]), s["events"]
    assert s["case"]["fault"].startswith(fault.split("@")[0])


def test_retraction_after_a_force_spike(teleop_model):
    run = run_case(teleop_model, SimCase(fault="spike@5:0.01"))
    z = run.log["command_position"][:, 2]
    t = run.log["t"]
    at = int(np.searchsorted(t, 5.0))
    assert z[-1] - z[at] > 0.002  # moving up, at the retract speed (10 mm/s) until the run ends


@pytest.mark.parametrize("fault", ["dropout@5:0.01", "stale@5:0.01", "nan@5:0.01"])
def test_faults_shorter_than_the_timeout_are_ridden_out(teleop_model, fault):
    s = run_case(teleop_model, SimCase(fault=fault)).summary
    assert s["success"] and s["status"] == "done", s["message"]
    assert s["finite_commands"]


@pytest.mark.parametrize(("fault", "offset_m", "yaw_deg", "strategy"),
                         [("dropout@5:0.15", 0.0, 0.0, "auto"), ("stale@5:0.15", 0.0, 0.0, "auto"),
                          ("dropout@36:0.15", 0.003, 0.0, "spiral"),
                          ("dropout@33:0.15", 0.0, 6.0, "auto")])  # fmt: skip
def test_a_stall_within_the_resume_timeout_holds_then_resumes_without_a_jump(
    teleop_model, fault, offset_m, yaw_deg, strategy
):
    case = SimCase(fault=fault, offset_m=offset_m, yaw_deg=yaw_deg, strategy=strategy)
    run = run_case(teleop_model, case)
    s = run.summary
    assert s["success"] and s["status"] == "done", s["message"]
    kinds = [e["kind"] for e in s["events"]]
    assert "resumed" in kinds, s["events"]
    resumed = next(e for e in s["events"] if e["kind"] == "resumed")
    assert "resumed after a 15" in resumed["message"]  # 150-151 ms, the stamps' rounding
    if fault.startswith("dropout"):  # the watchdog's part: it held, and said so, first
        assert kinds.index("hold") < kinds.index("resumed")
    cmd, t = run.log["command_position"], run.log["t"]
    steps = np.linalg.norm(np.diff(cmd, axis=0), axis=1)
    assert steps.max() <= 0.1 * 1e-3 + 1e-12  # max_speed x 1 ms: no jump across the gap
    gap = int(np.argmax(np.diff(t)))
    assert np.diff(t)[gap] > 0.14  # the stall is in the log as a gap
    if offset_m or yaw_deg:  # it stalled during the search, which went on and found the hole
        at = float(t[gap])
        failure = next(e for e in s["events"] if e["kind"] == "failure")
        assert failure["t"] < at < next(e for e in s["events"] if e["kind"] == "recovered")["t"]


@pytest.mark.parametrize(
    "case",
    [SimCase(offset_m=0.003, fault="bias@36", strategy="spiral"),
     SimCase(yaw_deg=8.0, fault="bias@32.5")],  # the rotational search, 0.9 s into it
)  # fmt: skip
def test_a_bias_during_the_search_is_held_by_the_travel_bound(teleop_model, case):
    # 15 N appear on the sensor during the search: its force control would climb away
    run = run_case(teleop_model, case)
    s = run.summary
    assert s["status"] == "aborted" and s["abort_reason"] == "search_bound", s["message"]
    z = run.log["command_position"][:, 2]
    searching = run.log["mode"] == 1
    z0 = z[np.argmax(searching)]
    assert np.abs(z[searching] - z0).max() <= 0.0101  # the 10 mm bound, not 525 mm
    assert "travel bound" in s["message"]


def test_recovery_that_does_not_converge_retracts(teleop_model):
    # the hole 3 mm away, the spiral allowed 1.5 mm: the search cannot converge
    case = SimCase(offset_m=0.003, strategy="spiral", recovery_params=(("max_radius", 0.0015),))
    s = run_case(teleop_model, case).summary
    assert s["status"] == "aborted" and s["abort_reason"] == "radius_exhausted"
    assert s["failure_detected"] and s["recovery"]["attempted"] and not s["recovery"]["succeeded"]
    assert any("retract" in e["message"] for e in s["events"])


def test_fault_specs_and_injector():
    assert parse_fault("nan@12:0.25") == Fault("nan", 12.0, 0.25)
    assert parse_fault("spike").duration == 0.01 and parse_fault("spike").start_s == 5.0
    assert str(parse_fault("dropout@3")) == "dropout@3:0.1"
    for bad, msg in [("lightning", "unknown fault"), ("nan@x", "KIND\\[@START"),
                     ("nan@-1", ">= 0"), ("nan@1:0", "positive")]:  # fmt: skip
        with pytest.raises(ConfigError, match=msg):
            parse_fault(bad)
    assert set(FAULT_KINDS) == {"dropout", "stale", "nan", "inf", "spike", "bias", "workspace"}
    inj = Fault("stale", 1.0, 0.5).injector()
    o = lambda t: Observation(t, np.zeros(3), np.zeros(3), np.ones(3))
    assert inj(o(0.9)).t == 0.9
    assert inj(o(1.2)).t == 0.9  # the last good one, repeated
    assert inj(o(1.6)).t == 1.6
    nan = Fault("nan", 0.0, 1.0).injector()(o(0.5))
    assert math.isnan(nan.force[0]) and math.isnan(nan.velocity[2])
