"""tadmp.core.signal.minimum_jerk: the profile the teleoperation, the arm's grasp move and the
setpoint blend of the learner share."""

import numpy as np

from tadmp.core.signal import minimum_jerk


def test_minimum_jerk_goes_from_rest_to_rest_and_is_clipped():
    u = np.linspace(0.0, 1.0, 100_001)
    s = minimum_jerk(u)
    assert s[0] == 0.0 and s[-1] == 1.0 and np.all(np.diff(s) >= 0.0)
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)  # symmetric about the middle
    du = u[1] - u[0]
    v = np.gradient(s, du)
    a = np.gradient(v, du)
    assert abs(v[0]) < 1e-3 and abs(v[-1]) < 1e-3 and abs(a[1]) < 1e-2 and abs(a[-2]) < 1e-2
    np.testing.assert_allclose(v.max(), 1.875, rtol=1e-6)  # 15/8 at u = 1/2
    assert minimum_jerk(-0.5) == 0.0 and minimum_jerk(1.5) == 1.0
    assert float(minimum_jerk(0.3)) == 0.3**3 * (10 - 15 * 0.3 + 6 * 0.3 * 0.3)  # scalars alike
