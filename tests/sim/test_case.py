"""The simulated case: one type for the API, the command line and the evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from tadmp.sim.case import SimCase


@pytest.mark.parametrize("mm", [0.0, 0.2, 0.7, 1.1, 3.0, 6.0, 0.123456789, 8.0])
def test_millimetres_convert_as_the_command_line_does_and_read_back(mm):
    case = SimCase.in_mm(offset_mm=mm, goal_mm=(-400.0 + mm, -100.0, 200.0), yaw_deg=2.0)
    # the metres are those of `mm * 1e-3`, bit for bit (the simulated outcome depends on them)
    assert case.offset_m == mm * 1e-3
    assert case.goal == tuple(np.array([-400.0 + mm, -100.0, 200.0]) * 1e-3)
    # and the millimetres read back as given, for grouping results by them
    assert case.offset_mm == mm
    assert case.goal_mm == (-400.0 + mm, -100.0, 200.0)
    assert case.yaw_deg == 2.0


def test_a_case_without_a_goal_keeps_the_models():
    case = SimCase.in_mm(offset_mm=3.0)
    assert case.goal is None and case.goal_mm is None
    with pytest.raises(TypeError):
        SimCase.in_mm(offset_mm=1.0, radius=2.0)  # no such field
