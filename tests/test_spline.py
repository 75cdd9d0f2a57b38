"""The compiled uniform spline against scipy's, and the end conditions forgotten in the margin."""

import numpy as np
from scipy.interpolate import CubicSpline

from rotsins_mj.sim import spline
from rotsins_mj.sim.ideal_imu import MARGIN


def test_spline_matches_scipy_away_from_the_ends():
    """Natural end conditions here, not-a-knot in scipy: they differ only near the ends, by
    (2 - sqrt 3)^k ~ 0.27^k at knot k; MARGIN knots in, 0.27^64 ~ 1e-36, what is left is rounding
    of the knot differences, eps |y| / h^n for the n-th derivative with |y| ~ 3: 7e-16, 7e-13 and
    (times the 6 of the system) 4e-9; bounds three times that."""
    h = 1e-3
    t = np.arange(400) * h
    rng = np.random.default_rng(5)
    y = np.column_stack([np.sin(7.0 * t), 3.0 + t**3, rng.normal(size=len(t)) * 1e-6])
    m = spline.second_derivatives(y, h)
    ref = CubicSpline(t, y, axis=0, bc_type="not-a-knot")
    q, qd, qdd = np.empty(3), np.empty(3), np.empty(3)
    for k in range(MARGIN, len(t) - MARGIN):
        for u in (0.0, 0.3 * h, 0.8 * h):
            spline.evaluate(y, m, h, k, u, q, qd, qdd)
            np.testing.assert_allclose(q, ref(t[k] + u), rtol=0, atol=2e-15)
            np.testing.assert_allclose(qd, ref(t[k] + u, 1), rtol=0, atol=2e-12)
            np.testing.assert_allclose(qdd, ref(t[k] + u, 2), rtol=0, atol=1.2e-8)
    # and the natural condition holds at the ends
    assert np.all(m[0] == 0.0) and np.all(m[-1] == 0.0)
