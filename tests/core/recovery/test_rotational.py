"""The rotational search against a scripted square peg on a square hole (no physics engine): the
rim carries the peg where it overhangs, the peg drops once its yaw and lateral offset fit."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tadmp.core.recovery import STRATEGIES, RotationalSearch, centre_of_pressure
from tadmp.core.recovery.base import ALIGNED
from tadmp.errors import ConfigError, NotFittedError

DT = 1e-3
Z0 = 0.23
HALF_PEG, HALF_HOLE = 0.0165, 0.0175
FITS_DEG = math.degrees(math.asin(HALF_HOLE / (HALF_PEG * math.sqrt(2)))) - 45  # 3.59 deg


class SquarePeg:
    """A peg held at ``yaw`` (rad) in the gripper and ``offset`` (2,) (m) off the hole's axis. It
    fits when every corner is inside the hole; pressed, it rests on the corners that overhang."""

    def __init__(self, yaw, offset):
        self.yaw, self.offset = yaw, np.asarray(offset, dtype=float)
        self.dropped_at = None

    def corners(self, xy, yaw):
        c, s = math.cos(yaw), math.sin(yaw)
        local = np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]]) * HALF_PEG
        return xy + self.offset + local @ np.array([[c, s], [-s, c]])

    def wrench(self, t, setpoint, yaw_cmd):
        """Force and torque about the TCP on the tool, and the measured height."""
        xy = setpoint[:2]
        corners = self.corners(xy, self.yaw + yaw_cmd)
        over = np.max(np.abs(corners), axis=1) > HALF_HOLE
        if self.dropped_at is None and not over.any():
            self.dropped_at = t
        if self.dropped_at is not None:
            return np.array([0.0, 0.0, 0.3]), np.zeros(3), Z0 - min(0.02, 0.1 * (t - self.dropped_at))
        fz = 7.0
        r = corners[over].mean(axis=0) - xy  # centre of pressure, relative to the TCP
        return np.array([0.0, 0.0, fz]), np.array([r[1] * fz, -r[0] * fz, 0.0]), Z0


def drive(search, peg, *, with_torque=True, t_max=60.0):
    search.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    sp, yaw, t = np.array([0.0, 0.0, Z0 - 0.002]), 0.0, 0.0
    yaws = []
    while t < t_max:
        t += DT
        f, tq, z = peg.wrench(t, sp, yaw)
        res = search.step(t, np.array([sp[0], sp[1], z]), f, tq if with_torque else None)
        sp, yaw = res.position, res.yaw
        yaws.append(yaw)
        if res.done:
            return res, t, np.array(yaws)
    raise AssertionError("the search never ended")


@settings(max_examples=50, deadline=None)
@given(
    x=st.floats(-0.02, 0.02), y=st.floats(-0.02, 0.02), fz=st.floats(1.0, 50.0),
    fx=st.floats(-5, 5), fy=st.floats(-5, 5),
)  # fmt: skip
def test_centre_of_pressure_is_where_a_point_force_acts(x, y, fz, fx, fy):
    # a force F at r = (x, y, 0) on the contact plane through the TCP: torque r x F
    f = np.array([fx, fy, fz])
    torque = np.cross(np.array([x, y, 0.0]), f)
    np.testing.assert_allclose(centre_of_pressure(f, torque, 0.5), [x, y], atol=1e-12)


def test_no_centre_of_pressure_without_a_press():
    assert centre_of_pressure(np.array([0, 0, 0.5]), np.array([1.0, 1.0, 0]), 2.0).tolist() == [0, 0]


def test_registered_with_its_end_reasons_in_the_mode_table():
    from tadmp.core.modes import TRANSITIONS

    assert STRATEGIES["rotational"] is RotationalSearch
    rows = {tr.reason for tr in TRANSITIONS}
    assert set(RotationalSearch.end_reasons) <= rows


@pytest.mark.parametrize("yaw_deg", [-10, -6, 5, 9])
def test_finds_a_yaw_error_of_a_centred_peg(yaw_deg):
    s = RotationalSearch()
    res, t, yaws = drive(s, SquarePeg(math.radians(yaw_deg), (0.0, 0.0)))
    assert res.reason == ALIGNED
    residual = yaw_deg + math.degrees(res.yaw)
    assert abs(residual) < FITS_DEG  # inside what the clearance allows
    # the sweep grows from zero: the amplitude never ran ahead of yaw_growth * t
    assert np.max(np.abs(yaws)) <= s.yaw_growth * t + 1e-9
    assert t < math.radians(abs(yaw_deg)) / s.yaw_growth + s.yaw_period_s
    assert "rotational search found the hole at yaw" in s.describe(ALIGNED)


@pytest.mark.parametrize("offset", [(0.003, 0.0), (-0.002, 0.003), (0.0, -0.004)])
def test_centres_by_the_torque_and_then_finds_the_yaw(offset):
    s = RotationalSearch()
    res, t, _ = drive(s, SquarePeg(math.radians(7), offset))
    assert res.reason == ALIGNED
    # the search moved against the offset: where it found the hole the peg is centred
    np.testing.assert_allclose(s.offset, -np.asarray(offset), atol=1.2e-3)


def test_without_torque_it_sweeps_yaw_only_and_a_lateral_offset_defeats_it():
    s = RotationalSearch(sweeps=1)
    res, t, _ = drive(s, SquarePeg(math.radians(7), (0.003, 0.0)), with_torque=False)
    assert res.reason == "sweep_exhausted"
    assert t == pytest.approx(s.duration_s, abs=0.01)
    assert s.radius == 0.0  # no torque: no centring
    ev = s.evidence()
    assert ev["yaw_range_deg"][0] < -11.5 and ev["yaw_range_deg"][1] > 11.5
    assert ev["torque_nm"] is None
    assert "without finding the hole" in s.describe("sweep_exhausted")
    # the same peg centred is found without torque
    res, _, _ = drive(RotationalSearch(), SquarePeg(math.radians(7), (0.0, 0.0)), with_torque=False)
    assert res.reason == ALIGNED


def test_a_yaw_beyond_the_sweep_ends_sweep_exhausted_with_evidence():
    s = RotationalSearch(max_yaw=math.radians(6), sweeps=2)
    res, t, yaws = drive(s, SquarePeg(math.radians(14), (0.0, 0.0)))
    assert res.reason == "sweep_exhausted"
    assert np.max(np.abs(yaws)) == pytest.approx(math.radians(6), abs=1e-3)
    err = s.failure("sweep_exhausted")
    assert err.strategy == "rotational" and err.reason == "sweep_exhausted"
    assert err.evidence["yaw_range_deg"] == pytest.approx([-6.0, 6.0], abs=0.1)
    assert s.evidence()["torque_nm"] is not None


def test_force_limit_and_travel_bound():
    s = RotationalSearch(force_limit_n=20.0)
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    assert s.step(DT, np.array([0.0, 0.0, Z0]), np.array([0, 0, 25.0]), None).reason == "force_limit"
    s = RotationalSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    out = s.step(DT, np.array([0.013, 0.0, Z0]), np.array([0, 0, 7.0]), np.zeros(3))
    assert out.reason == "search_bound"
    # a biased force (+15 N up, in free space) makes the force control climb: bounded at 10 mm
    s = RotationalSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    t, res = 0.0, None
    while t < 10.0:
        t += DT
        res = s.step(t, np.array([0.0, 0.0, s.z_set + 0.002]), np.array([0, 0, 15.0]), np.zeros(3))
        if res.done:
            break
    assert res.reason == "search_bound" and s.z_set - s.z_set0 <= 0.0101


def test_stands_still_while_the_forces_say_the_part_may_fall():
    s = RotationalSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    for i in range(1, 1500):  # a sweep under way, with torque pushing the centring
        s.step(i * DT, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), np.array([0.0, -0.1, 0]))
    yaw, xy = s.yaw, s.xy.copy()
    res = s.step(1.5, np.array([0.0, 0.0, Z0]), np.array([0, 0, 0.5]), np.array([0.0, -0.1, 0]))
    assert not res.done and res.yaw == yaw
    np.testing.assert_array_equal(s.xy, xy)
    # the drop confirms it after align_hold_s
    res = s.step(1.51, np.array([0.0, 0.0, Z0 - 0.002]), np.zeros(3), None)
    assert res.reason == ALIGNED and res.yaw == yaw


def test_skip_moves_the_clock_on():
    s = RotationalSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    s.step(0.5, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), None)
    s.skip(2.0)
    s.step(2.501, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), None)
    assert s.elapsed == pytest.approx(0.501)


def test_params_round_trip_and_checks():
    s = RotationalSearch(max_yaw=0.1, yaw_period_s=2.0)
    assert RotationalSearch(**s.get_params()).get_params() == s.get_params()
    with pytest.raises(ConfigError, match="yaw_period_s"):
        RotationalSearch(yaw_period_s=0.0)
    with pytest.raises(NotFittedError):
        RotationalSearch().step(0.0, np.zeros(3), np.zeros(3))


def test_the_sweep_turns_back_when_the_part_resists_the_turn():
    # a corner caught in the hole's edge: past +2 deg the part resists the turn like a stiff
    # spring (100 N m/rad); the sweep turns back at the yield torque instead of winding up
    s = RotationalSearch(sweeps=1)
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    wall, t, taus = math.radians(2.0), 0.0, []
    while s.active and t < 30.0:
        t += DT
        tau_z = -100.0 * max(0.0, s.yaw - wall)
        taus.append(tau_z)
        s.step(t, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), np.array([0.0, 0.0, tau_z]))
    assert s.reason == "sweep_exhausted"  # it still swept its range, on the other side
    assert s.yields >= 3 and s.evidence()["yields"] == s.yields
    # one tick of turning past the yield torque at most: bounded, not 100 x (12 - 2) deg = 17 N m
    assert max(abs(v) for v in taus) < s.yield_torque_nm + 100.0 * s.max_yaw * 2 * math.pi * DT / s.yaw_period_s
    assert s.evidence()["yaw_range_deg"][0] < -11.5  # the free side is swept to the full amplitude


def test_the_sweep_follows_its_formula_before_any_yield():
    s = RotationalSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    for i in range(1, 4001):
        t = i * DT
        res = s.step(t, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), np.zeros(3))
        if i % 250 == 0:  # psi(s) = min(max_yaw, growth s) sin(2 pi s / T)
            want = min(s.max_yaw, s.yaw_growth * t) * math.sin(2 * math.pi * t / s.yaw_period_s)
            assert res.yaw == pytest.approx(want, abs=1e-9)


def test_the_centring_is_filtered_bounded_in_speed_and_in_travel():
    s = RotationalSearch(lateral_bound_m=0.004)
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    f = np.array([0.0, 0.0, 7.0])
    tau = np.array([0.0, -7.0 * 0.018, 0.0])  # the part rests 18 mm towards +x
    slow = RotationalSearch(centre_gain=0.1)  # 1.8 mm/s: under the speed bound
    slow.start(0.0, np.array([0.0, 0.0, Z0]), Z0)
    for i in range(1, 201):  # the filter, from zero, passes press_min_n after a few ticks
        slow.step(i * DT, np.array([0.0, 0.0, Z0]), f, tau)
    x = slow.xy[0]
    # a step in the torque goes through the low-pass filter: dt / cop_filter_s of it per tick
    slow.step(201 * DT, np.array([0.0, 0.0, Z0]), f, np.zeros(3))
    c = 0.018 * (1 - DT / slow.cop_filter_s)
    assert slow.xy[0] - x == pytest.approx(-0.1 * c * DT, rel=1e-3)
    xs = [s.xy[0]]
    for i in range(1, 5000):
        s.step(i * DT, np.array([0.0, 0.0, Z0]), f, tau)
        xs.append(s.xy[0])
    v = -np.diff(xs) / DT
    assert v.max() <= s.centre_speed * (1 + 1e-9)  # 0.2 /s x 18 mm = 3.6 mm/s, bounded at 3
    assert v[300] == pytest.approx(s.centre_speed, rel=1e-6)  # the filter has settled
    # the setpoint stays within lateral_bound_m of where the search started
    assert min(xs) == pytest.approx(-0.004, abs=1e-12) and s.radius == pytest.approx(0.004)


def test_skip_shifts_every_clock_of_the_search():
    s = RotationalSearch()
    s.start(10.0, np.array([0.0, 0.0, Z0]), Z0)
    s.step(10.5, np.array([0.0, 0.0, Z0]), np.array([0, 0, 0.5]), None)  # forces low: falling
    s.skip(2.0)
    assert s.elapsed == pytest.approx(0.5) and s._cond_since == pytest.approx(12.5)
    s.step(12.6, np.array([0.0, 0.0, Z0]), np.array([0, 0, 7.0]), None)
    assert s.elapsed == pytest.approx(0.6)
