"""The tilt search against a scripted wedged peg (no physics engine): a peg that leans in the
gripper stays wedged, the walls turning it back, until the tool's tilt takes the lean within the
hole's clearance; then it slides on down."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tadmp.core.recovery import STRATEGIES, TiltSearch, make_strategy
from tadmp.core.recovery.base import ALIGNED
from tadmp.errors import NotFittedError

DT = 1e-3
Z0 = 0.2
FITS = math.radians(2.0)  # the lean the clearance takes at this depth
K_TURN = 9.0  # N m per rad of lean: the walls turn the part back
K_SIDE = 40.0  # N per rad of lean: the controller's pull the wedge holds off


class WedgedPeg:
    """A peg leaning by ``lean`` (2,) (rad, a rotation vector about x and y) in the gripper;
    the tool's tilt adds to it. Wedged while the lean is over :data:`FITS`; ``stuck``: it never
    slides, whatever the lean (a part blocked under it)."""

    def __init__(self, lean, stuck=False, give_m=0.0):
        self.lean, self.stuck, self.give_m = np.asarray(lean, dtype=float), stuck, give_m
        self.free_at = None

    def wrench(self, t, tilt):
        e = self.lean + np.asarray(tilt)
        if self.free_at is None and not self.stuck and math.hypot(*e) <= FITS:
            self.free_at = t
        if self.free_at is not None:  # it slides on down the hole
            z = Z0 - min(0.004, 0.05 * (t - self.free_at))
            return np.array([0.0, 0.0, 0.5]), np.zeros(3), z
        torque = np.array([-K_TURN * e[0], -K_TURN * e[1], 0.0])
        force = np.array([-K_SIDE * e[1], K_SIDE * e[0], 5.0])
        return force, torque, Z0 - self.give_m  # the wedge gives that much under the press


def drive(search, peg, *, with_torque=True, t_max=30.0):
    search.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    tilt, t, tilts = (0.0, 0.0), 0.0, []
    while t < t_max:
        t += DT
        f, tq, z = peg.wrench(t, tilt)
        res = search.step(t, np.array([0.0, 0.0, z]), f, tq if with_torque else None)
        tilt = res.tilt
        tilts.append(tilt)
        if res.done:
            return res, t, np.array(tilts)
    raise AssertionError("the search never ended")


@settings(max_examples=25, deadline=None)
@given(direction=st.floats(0.0, 2 * math.pi), lean_deg=st.floats(3.0, 7.0),
       with_torque=st.booleans())  # fmt: skip
def test_a_part_leaning_any_way_is_tilted_upright_and_freed(direction, lean_deg, with_torque):
    lean = math.radians(lean_deg) * np.array([math.cos(direction), math.sin(direction)])
    search = TiltSearch()
    res, t, tilts = drive(search, WedgedPeg(lean), with_torque=with_torque)
    assert res.reason == ALIGNED and search.elapsed < 6.0
    assert math.hypot(*(lean + np.array(res.tilt))) <= FITS + 1e-9
    assert np.hypot(tilts[:, 0], tilts[:, 1]).max() <= search.max_tilt + 1e-12
    # the tilt ran against the lean all the way: it never turned the part further over
    assert np.all(np.hypot(*(lean[:, None] + tilts.T)) <= math.hypot(*lean) + 1e-9)


def test_the_tilt_runs_at_its_rate():
    search = TiltSearch(tilt_rate=math.radians(2.0))
    res, t, tilts = drive(search, WedgedPeg([0.0, math.radians(5.0)]))
    assert res.reason == ALIGNED
    # from 5 deg to the clearance's 2 deg at 2 deg/s, with the filter's lag and the hold
    assert 1.5 < t < 1.5 + 0.3 + search.align_hold_s + 0.2
    assert res.tilt[1] == pytest.approx(-math.radians(3.0), abs=math.radians(0.3))


def test_a_part_pressing_straight_down_is_not_tilted_and_the_search_times_out():
    search = TiltSearch(timeout_s=2.0)
    res, t, tilts = drive(search, WedgedPeg([0.0, math.radians(0.2)], stuck=True))
    assert res.reason == "timeout" and t == pytest.approx(2.0, abs=0.01)
    assert np.abs(tilts).max() == 0.0  # the moment stayed under yield_torque_nm


def test_a_drop_while_the_walls_still_turn_the_part_is_no_release():
    # the wedge gives 2 mm under the press, the lean is beyond max_tilt: never aligned
    search = TiltSearch(max_tilt=math.radians(3.0), timeout_s=3.0)
    res, _, tilts = drive(search, WedgedPeg([math.radians(6.0), 0.0], give_m=0.002))
    assert res.reason == "timeout"
    assert np.hypot(tilts[:, 0], tilts[:, 1]).max() == pytest.approx(math.radians(3.0))
    # the same drop with the moment gone is a release
    search = TiltSearch(timeout_s=3.0, yield_torque_nm=100.0)
    res, t, _ = drive(search, WedgedPeg([math.radians(6.0), 0.0], give_m=0.002, stuck=True))
    assert res.reason == ALIGNED and t == pytest.approx(search.align_hold_s, abs=0.01)


def test_a_force_over_the_limit_ends_it_and_a_fall_past_the_bound_leaves_it():
    search = TiltSearch(force_limit_n=4.0)
    res, t, _ = drive(search, WedgedPeg([0.0, math.radians(5.0)]))
    assert res.reason == "force_limit" and t == pytest.approx(DT)

    class Falling(WedgedPeg):
        def wrench(self, t, tilt):
            return np.array([0.0, 0.0, 0.2]), np.zeros(3), Z0 - 0.2 * t

    search = TiltSearch(align_hold_s=1.0)
    res, t, _ = drive(search, Falling([0.0, 0.0]))
    assert res.reason == "search_bound" and t < 0.2
    assert "tilt search left its travel bound" in search.describe(res.reason)


def test_it_is_a_registered_strategy_whose_parameters_round_trip():
    assert STRATEGIES["tilt"] is TiltSearch
    search = make_strategy("tilt", {"max_tilt": 0.1, "timeout_s": 4.0})
    again = make_strategy("tilt", search.get_params())
    assert again.get_params() == search.get_params() and again.max_tilt == 0.1
    with pytest.raises(NotFittedError):
        TiltSearch().step(0.0, np.zeros(3), np.zeros(3))
    res, _, _ = drive(search, WedgedPeg([0.0, -math.radians(4.0)]))
    words = search.describe(res.reason)
    assert words.startswith("tilt search freed the part at a tilt of") and "y +" in words
    assert search.evidence()["tilt_deg"][1] > 0
