"""Navigation errors against the truth, in SI (rad, m/s, m).

Attitude error phi (rad) is the small-angle vector of C_est = (I - [phi x]) C_true in the ENU
frame: phi_E, phi_N are the level (tilt) errors, phi_U the heading error. Position error is north
and east metres on the local meridian and parallel.
"""

from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from ..earth import radii
from ..rotations import attitude_error, wrap_angle


@dataclass
class NavErrors:
    """Errors at epochs i0 ..: att (n, 3) rad, vel (n, 3) m/s, pos_ne (n, 2) north/east m."""

    i0: int
    att: np.ndarray
    vel: np.ndarray
    pos_ne: np.ndarray


def nav_errors(i0, q, vel_enu, lla, truth, q_true):
    """Errors of navigation results at epochs i0 .. (attitude q, ENU velocity, lla) against the
    Truth rows of the same epochs; ``q_true`` is the truth attitude the navigated one is compared
    with (truth.q_ns or truth.q_nb). NaN results give NaN errors."""
    j = i0 - truth.i0
    vel, pos = motion_errors(i0, vel_enu, lla, truth)
    return NavErrors(i0, attitude_error(q, q_true[j:j + len(q)]), vel, pos)


def motion_errors(i0, vel_enu, lla, truth):
    """Velocity (n, 3) m/s and north/east position (n, 2) m errors at epochs i0 .. against the
    Truth rows of the same epochs."""
    sl = slice(i0 - truth.i0, i0 - truth.i0 + len(vel_enu))
    d = lla - truth.lla[sl]
    lat, h = truth.lla[sl, 0], truth.lla[sl, 2]
    return vel_enu - truth.vel_enu[sl], np.stack(position_error(d[:, 0], d[:, 1], lat, h), -1)


@register_jitable(inline="always")
def position_error(d_lat, d_lon, lat, h):
    """North and east error (m) of a geodetic error (d_lat, d_lon) at the true latitude and height;
    scalars or arrays (compiled into kernels too). d_lon is wrapped to (-pi, pi]: the truth's
    longitude is (earth.geodetic_of), the navigation's integrates on across the date line."""
    r_m, r_n = radii(lat)
    return d_lat * (r_m + h), wrap_angle(d_lon) * (r_n + h) * np.cos(lat)

