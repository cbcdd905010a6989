"""The orientation commander (tadmp.executor.orientation): a search's yaw and tilt turn the
command, at most one bounded step a tick, and stay where the search left them; the plan's path
and the held orientation's path turn alike."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation as R

from core.test_orientation import angle_deg, demo
from tadmp import CartesianDMP
from tadmp.core import kernels
from tadmp.core.orientation_plan import OrientationPlan
from tadmp.executor.orientation import OrientationCommander

DT = 1e-3
STEP = 1e-3  # rad a tick


def _commander(plan=None, kernel=None):
    oc = OrientationCommander(plan, None, max_yaw_step=STEP, dt_nominal=DT, kernel=kernel)
    oc.begin(0.0, R.from_rotvec([0.0, 0.0, 0.3]).as_quat())
    return oc


def _search(oc, yaw, tilt, ticks, time=0.0):
    oc.start_search()
    for i in range(ticks):
        oc.aim(yaw, tilt)
        oc.turn(i * DT, DT, True, False, time)


def test_a_tilt_turns_the_held_orientation_about_x_and_y_at_the_bounded_rate():
    oc = _commander()
    _search(oc, 0.0, (0.003, -0.004), 2)  # 5 mrad away: two ticks of 1 mrad
    assert oc.tilt == pytest.approx([0.0012, -0.0016])
    np.testing.assert_allclose(oc.w_cmd, [0.6, -0.8, 0.0], atol=1e-9)  # 1 mrad a ms
    _search(oc, 0.0, (0.0018, -0.0024), 8)  # from where the last search left it
    assert oc.tilt == pytest.approx([0.003, -0.004])
    want = R.from_rotvec([0.003, -0.004, 0.0]) * R.from_rotvec([0.0, 0.0, 0.3])
    assert angle_deg(oc.q_cmd, want.as_quat()) < 1e-9
    oc.turn(1.0, DT, False, False, 0.0)  # no search: the tilt holds, nothing turns
    assert oc.tilt == pytest.approx([0.003, -0.004])
    np.testing.assert_array_equal(oc.w_cmd, 0.0)


def test_a_yaw_and_a_tilt_turn_the_plan_as_the_held_orientation():
    plan_dmp = CartesianDMP().fit(*demo())
    for kernel in (None, kernels.orientation_command if kernels.AVAILABLE else None):
        plan = OrientationPlan(plan_dmp, tau=1.0, dt=DT, extra_time=1.0)
        oc = _commander(plan, kernel)
        q_plan = plan.target(0.5)[0]
        _search(oc, 0.004, (0.002, 0.001), 10, time=0.5)
        assert oc.yaw == pytest.approx(0.004) and oc.tilt == pytest.approx([0.002, 0.001])
        for i in range(400):  # the bounded turn from the first observation catches up
            oc.turn(1.0 + i * DT, DT, False, False, 0.5)
        want = R.from_rotvec([0.002, 0.001, 0.0]) * R.from_rotvec([0, 0, 0.004])
        assert angle_deg(oc.q_cmd, (want * R.from_quat(q_plan)).as_quat()) < 1e-6
