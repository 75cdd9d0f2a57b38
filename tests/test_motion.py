"""The physics' evaluation of the swing profiles (SwingProfile.at_steps) against the direct one."""

import numpy as np

from rotsins_mj import scenario
from rotsins_mj.motion import ANCHOR


def test_anchored_recurrence_is_the_profile_and_a_function_of_the_step():
    """Budget: the recurrence rounds by about 1e-16 per step over at most ANCHOR steps, 1e-13 of
    the amplitude (6 deg = 0.1 rad here: 1e-14 rad); the direct evaluation rounds w t by
    eps w t, 1e-13 rad at t = 3000 s. Bound 2e-13 rad and rad/s at 3000 s. A block started
    anywhere gives the very bits of the block that covers it (parallel segments rely on it)."""
    sc = scenario.load("swing-four-position")
    rate = sc.physics_rate
    for axis in ("roll", "pitch", "azimuth"):
        p = sc.swing[axis]
        for k0 in (0, 12_345, 3_000_000):
            angle, omega = p.at_steps(k0, 3 * ANCHOR + 17, rate)
            direct, direct_omega = p(np.arange(k0, k0 + len(angle)) / rate)
            assert np.abs(angle - direct).max() < 2e-13, axis
            assert np.abs(omega - direct_omega).max() < 2e-13, axis
        whole = p.at_steps(2_999_000, 5000, rate)
        part = p.at_steps(3_000_777, 1500, rate)
        for w, q in zip(whole, part):
            np.testing.assert_array_equal(q, w[1777:3277])
