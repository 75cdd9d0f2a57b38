"""Exact analytic increments for reference cases without physics.

A level IMU on a static base at latitude ``lat``, turning about its z axis at a constant ``rate``
(s = Rz(rate t) in the ENU frame; rate 0 is a parked IMU heading north). Used as the oracle
stream of the linear-model test and of the navigation throughput benchmark.
"""

import numpy as np

from .. import earth
from ..rotations import quat_about_z


def spinning_increments(i0, n, period, lat, h, rate):
    """Ideal (dtheta, dvel) over intervals i0 .. i0 + n - 1 of ``period`` s, in the s-frame."""
    w_n, w_u = earth.OMEGA_IE * np.cos(lat), earth.OMEGA_IE * np.sin(lat)
    t0 = (i0 + np.arange(n)) * period
    if rate == 0:
        dtheta = np.tile([0.0, w_n * period, w_u * period], (n, 1))
    else:
        a0, a1 = rate * t0, rate * (t0 + period)
        dtheta = np.stack([w_n * (np.cos(a0) - np.cos(a1)) / rate, w_n * (np.sin(a1) - np.sin(a0)) / rate,
                           np.full(n, (w_u + rate) * period)], -1)
    dvel = np.tile([0.0, 0.0, earth.gravity(lat, h) * period], (n, 1))
    return dtheta, dvel


def spin_attitude(t, rate):
    """q_ns (w-first) of the spinning IMU at times t."""
    return quat_about_z(rate * np.asarray(t, float))
