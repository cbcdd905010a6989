import math

import numpy as np
import pytest

from tadmp import SpiralSearch
from tadmp.errors import ConfigError

DT = 1e-3
Z0 = 0.23


def run(search, force_at, z_at=None, t_max=120.0):
    """Drive the search with a scripted force trace force_at(t, setpoint) -> (3,)."""
    search.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    sp = np.array([0.0, 0.0, Z0 - 0.002])
    t = 0.0
    path = []
    res = None
    while t < t_max:
        t += DT
        z = Z0 if z_at is None else z_at(t)
        res = search.step(t, np.array([sp[0], sp[1], z]), force_at(t, sp))
        sp = res.position
        path.append(sp)
        if res.done:
            break
    return res, t, np.array(path)


def test_paper_spiral_follows_eq_11():
    s = SpiralSearch()
    res, t, path = run(s, lambda t, sp: np.array([0, 0, 7.0]))
    assert res.reason == "radius_exhausted"
    # x = k t cos(w t), y = k t sin(w t) with k = 0.2 mm/s, w = 2 rad/s
    i = 10_000
    tt = (i + 1) * DT
    assert path[i, 0] == pytest.approx(2e-4 * tt * math.cos(2 * tt), abs=1e-9)
    assert path[i, 1] == pytest.approx(2e-4 * tt * math.sin(2 * tt), abs=1e-9)
    assert t == pytest.approx(8e-3 / 2e-4, abs=0.01)
    assert s.pitch == pytest.approx(2 * math.pi * 2e-4 / 2)


def test_holds_contact_force_by_moving_z():
    # a surface at Z0 with stiffness 2000 N/m: F = 2000 (Z0 - z_set)
    res, t, path = run(
        SpiralSearch(), lambda t, sp: np.array([0, 0, max(2000 * (Z0 - sp[2]), 0)]), t_max=3.0
    )
    assert not res.done
    assert 2000 * (Z0 - path[-1, 2]) == pytest.approx(7.0, abs=0.2)


def hole_at(r_hole):
    """Force drops once the spiral passes radius r_hole; the tool drops 3 mm 35 ms later."""
    state = {"t_found": None}

    def force(t, sp):
        if math.hypot(sp[0], sp[1]) >= r_hole:
            state["t_found"] = state["t_found"] or t
        return np.array([0.1, 0.0, 0.8]) if state["t_found"] else np.array([1.5, 0.5, 7.0])

    def z(t):
        return Z0 - 0.003 if state["t_found"] and t - state["t_found"] > 0.035 else Z0

    return force, z


def test_aligned_when_force_drops_and_tool_falls():
    force, z = hole_at(2e-3)
    s = SpiralSearch()
    res, t, _ = run(s, force, z)
    assert res.reason == "aligned"
    assert 10.0 < t < 10.2
    assert math.hypot(*s.offset) == pytest.approx(2e-3, abs=1e-5)


def test_single_sample_contact_loss_is_not_alignment():
    def force(t, sp):
        if abs(t - 3.0) < 0.5 * DT or abs(t - 6.0) < 1.5 * DT:  # a 1-sample and a 2-sample loss
            return np.array([0.0, 0.0, 0.1])
        return np.array([1.0, 0.0, 7.0])

    # the tool is low throughout, so only the force condition's duration can refuse alignment
    res, t, _ = run(SpiralSearch(align_hold_s=0.005), force, z_at=lambda t: Z0 - 0.002)
    assert res.reason == "radius_exhausted"


def test_force_limit_and_timeout():
    res, t, _ = run(SpiralSearch(), lambda t, sp: np.array([0, 0, 7.0 if t < 2 else 80.0]))
    assert res.reason == "force_limit"
    assert t == pytest.approx(2.0, abs=2 * DT)
    res, t, _ = run(SpiralSearch(timeout_s=3.0), lambda t, sp: np.array([0, 0, 7.0]))
    assert res.reason == "timeout"


def test_constant_speed_spiral_keeps_its_speed():
    s = SpiralSearch(pattern="constant_speed", speed=4e-3)
    res, t, path = run(s, lambda t, sp: np.array([0, 0, 7.0]))
    assert res.reason == "radius_exhausted"
    step = np.linalg.norm(np.diff(path[2000:3000, :2], axis=0), axis=1)
    np.testing.assert_allclose(step / DT, 4e-3, rtol=0.02)


def test_bad_parameters():
    with pytest.raises(ConfigError, match="pattern"):
        SpiralSearch(pattern="square")
    with pytest.raises(ConfigError, match="k"):
        SpiralSearch(k=-1)


def test_low_force_without_the_tool_dropping_is_not_alignment():
    """Alignment needs the confirming drop: the force condition alone, held for seconds, is not
    enough (a peg that slid off the part's edge also feels no force)."""
    force = lambda t, sp: np.array([0.1, 0.0, 0.5]) if t > 2.0 else np.array([1.0, 0.0, 7.0])
    res, t, _ = run(SpiralSearch(), force, z_at=lambda t: Z0 - 0.0009)  # 0.9 mm: under drop_m
    assert res.reason != "aligned"
    res, t, _ = run(SpiralSearch(), force, z_at=lambda t: Z0 - 0.0011)
    assert res.reason == "aligned" and t == pytest.approx(2.0 + 0.005, abs=2 * DT)


@pytest.mark.parametrize("lateral", [(4.0, 0.0), (0.0, 4.0), (2.5, 2.5)])
def test_alignment_needs_the_whole_lateral_force_low(lateral):
    """The peg pressed sideways on the hole's wall (|F_xy| over align_lateral_n = 3 N, along x, y or
    both) is not aligned, however low the axial force and the tool; with |F_xy| under it, it is."""
    low = lambda t: Z0 - 0.002
    wall = lambda t, sp: np.array([lateral[0], lateral[1], 0.1])
    res, _, _ = run(SpiralSearch(), wall, z_at=low, t_max=5.0)
    assert res.reason != "aligned"
    free = lambda t, sp: np.array([0.5 * lateral[0] / 2, 0.5 * lateral[1] / 2, 0.1])
    res, _, _ = run(SpiralSearch(), free, z_at=low, t_max=5.0)
    assert res.reason == "aligned"


@pytest.mark.parametrize(("bias", "bound"), [(15.0, 0.01), (-15.0, -0.05)])
def test_a_force_bias_cannot_drive_the_search_beyond_its_travel_bound(bias, bound):
    # free space (no part): the reading is the bias alone. +15 N says "pressing too hard" and the
    # force control climbs (10 mm up at most); -15 N says "not touching" and it descends (50 mm)
    s = SpiralSearch()
    res, t, path = run(s, lambda t, sp: np.array([0.0, 0.0, bias]))
    assert res.reason == "search_bound"
    z_set0 = Z0 - 0.002  # the setpoint the search started from (run's start)
    assert np.abs(path[:, 2] - z_set0).max() <= abs(bound) + 1e-4  # one tick past, no more
    assert t < abs(bound) / 0.01 + 0.1  # at the z rate bound (10 mm/s), not the 45 s timeout
    assert s.evidence()["z_travel_m"] == pytest.approx(bound, abs=2e-4)
    assert "travel bound" in s.describe("search_bound")


def test_a_peg_sliding_down_into_the_hole_is_no_bound():
    # the measured height drops 20 mm (the peg slides in along a wall, forces still high)
    s = SpiralSearch()
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    res = s.step(1e-3, np.array([0.0, 0.0, Z0 - 0.02]), np.array([4.0, 0.0, 7.0]))
    assert not res.done
    res = s.step(2e-3, np.array([0.0, 0.0, Z0 - 0.051]), np.array([4.0, 0.0, 7.0]))
    assert res.reason == "search_bound"  # deeper than 50 mm: not an insertion


def test_a_measured_position_pushed_away_ends_the_search():
    s = SpiralSearch(lateral_bound_m=3e-3)
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    res = s.step(1e-3, np.array([0.0, 2.9e-3, Z0]), np.array([0.0, 0.0, 7.0]))
    assert not res.done
    res = s.step(2e-3, np.array([0.0, 3.1e-3, Z0]), np.array([0.0, 0.0, 7.0]))
    assert res.reason == "search_bound"
    s.start(0.0, np.array([0.0, 0.0, Z0]), Z0 - 0.002)
    res = s.step(1e-3, np.array([0.0, 0.0, Z0 + 0.011]), np.array([0.0, 0.0, 7.0]))
    assert res.reason == "search_bound"  # lifted 11 mm off the part
    assert SpiralSearch(max_radius=5e-3).lateral_bound_m == pytest.approx(7e-3)
