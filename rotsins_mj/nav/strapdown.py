"""Precision strapdown mechanization in the local-level ENU frame, fed by increments.

Algorithm (Savage 1998, "Strapdown inertial navigation integration algorithm design", parts 1-2;
single-sample updates at the IMU rate with the previous interval's increments for the coning and
sculling terms):

    attitude   phi     = dtheta + 1/12 dtheta_prev x dtheta                (coning)
               q_ns   <- q(-zeta) * q_ns * q(phi),   zeta = w_in^n T at the interval midpoint
    velocity   dv_b    = dvel + 1/2 dtheta x dvel
                         + 1/12 (dtheta_prev x dvel + dvel_prev x dtheta)  (rotation + sculling)
               v_n    += (I - 1/2 [zeta x]) C_ns dv_b + (g_n - (2 w_ie^n + w_en^n) x v_n) T
    position   lat, lon by the trapezoidal velocity; the height and vertical velocity are set
               from a reference every epoch (marine practice: a fixed height, or an external
               height aid), since the free-inertial vertical channel diverges.

Midpoint quantities (w_ie^n, w_en^n, g) use the state extrapolated to the middle of the interval
for the velocity update and the average of the old and new states for the attitude update.
The Earth model is :mod:`rotsins_mj.earth`, compiled: the truth uses the very same formulas.

The navigated frame is whatever frame the increments are in: s for the IMU (improved scheme),
b for increments already rotated into the vehicle (conventional scheme).
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import earth

_radii = numba.njit(cache=True)(earth.radii)
_gravity = numba.njit(cache=True)(earth.gravity)
_OMEGA = earth.OMEGA_IE


@dataclass
class NavState:
    """Navigation state at one epoch: attitude q_nx (w-first), ENU velocity (m/s), lat, lon (rad),
    h (m), and the previous interval's increments (for coning and sculling)."""

    q: np.ndarray
    vel: np.ndarray
    lla: np.ndarray
    dtheta_prev: np.ndarray
    dvel_prev: np.ndarray
    vel_prev: np.ndarray
    lla_prev: np.ndarray

    @classmethod
    def start(cls, q, vel, lla):
        """A state at rest history: the previous increments are zero, the previous velocity and
        position equal the current ones (the extrapolation starts flat)."""
        q, vel, lla = (np.array(x, float) for x in (q, vel, lla))
        return cls(q, vel, lla, np.zeros(3), np.zeros(3), vel.copy(), lla.copy())


@dataclass
class NavOutput:
    """Navigation results at epochs i0 .. i0 + n - 1: q_nx (n, 4), vel_enu (n, 3), lla (n, 3)."""

    i0: int
    q: np.ndarray
    vel_enu: np.ndarray
    lla: np.ndarray

    def __len__(self):
        return len(self.q)


class Strapdown:
    """Streaming strapdown: ``step`` takes increments over consecutive intervals and returns the
    state at the end of each interval.

    Parameters
    ----------
    state : NavState at the epoch before the first interval.
    period : IMU interval T (s).
    """

    def __init__(self, state, period, i0=0):
        self.state = state
        self.period = float(period)
        self.i = int(i0)

    def step(self, dtheta, dvel, h_ref, vu_ref):
        """Process n intervals. dtheta, dvel (n, 3) in the navigated frame; h_ref, vu_ref (n,):
        the reference height (m) and vertical velocity (m/s) at the end of each interval."""
        n = len(dtheta)
        out = NavOutput(self.i + 1, np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)))
        s = self.state
        _run(np.ascontiguousarray(dtheta, float), np.ascontiguousarray(dvel, float),
             np.ascontiguousarray(h_ref, float), np.ascontiguousarray(vu_ref, float), self.period,
             s.q, s.vel, s.lla, s.dtheta_prev, s.dvel_prev, s.vel_prev, s.lla_prev,
             out.q, out.vel_enu, out.lla)
        self.i += n
        return out


@numba.njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@numba.njit(cache=True)
def _qmul(p, q):
    return np.array([p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3],
                     p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2],
                     p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1],
                     p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]])


@numba.njit(cache=True)
def _rv2q(v):
    a2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    if a2 < 1e-8:
        c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
    else:
        a = np.sqrt(a2)
        c = np.cos(0.5 * a)
        k = np.sin(0.5 * a) / a
    return np.array([c, k * v[0], k * v[1], k * v[2]])


@numba.njit(cache=True)
def _qrot(q, v):
    """C(q) @ v for a unit quaternion q."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return np.array([
        (1 - 2 * (y * y + z * z)) * v[0] + 2 * (x * y - w * z) * v[1] + 2 * (x * z + w * y) * v[2],
        2 * (x * y + w * z) * v[0] + (1 - 2 * (x * x + z * z)) * v[1] + 2 * (y * z - w * x) * v[2],
        2 * (x * z - w * y) * v[0] + 2 * (y * z + w * x) * v[1] + (1 - 2 * (x * x + y * y)) * v[2]])


@numba.njit(cache=True)
def _rates(lat, h, ve, vn):
    """w_ie^n and w_en^n (rad/s) in ENU at (lat, h) for horizontal velocity (ve, vn)."""
    r_m, r_n = _radii(lat)
    w_ie = np.array([0.0, _OMEGA * np.cos(lat), _OMEGA * np.sin(lat)])
    w_en = np.array([-vn / (r_m + h), ve / (r_n + h), ve * np.tan(lat) / (r_n + h)])
    return w_ie, w_en


@numba.njit(cache=True)
def _run(dtheta, dvel, h_ref, vu_ref, T, q, vel, lla, dth_p, dv_p, vel_p, lla_p, out_q, out_v, out_lla):
    for k in range(dtheta.shape[0]):
        dth = dtheta[k]
        dv = dvel[k]
        # midpoint extrapolation for the velocity update
        lat_m = 1.5 * lla[0] - 0.5 * lla_p[0]
        h_m = 1.5 * lla[2] - 0.5 * lla_p[2]
        v_m = 1.5 * vel - 0.5 * vel_p
        w_ie, w_en = _rates(lat_m, h_m, v_m[0], v_m[1])
        zeta = (w_ie + w_en) * T
        dv_b = dv + 0.5 * _cross(dth, dv) + (_cross(dth_p, dv) + _cross(dv_p, dth)) / 12.0
        dv_n = _qrot(q, dv_b)
        dv_n = dv_n - 0.5 * _cross(zeta, dv_n)
        g = np.array([0.0, 0.0, -_gravity(lat_m, h_m)])
        v_new = vel + dv_n + (g - _cross(2.0 * w_ie + w_en, v_m)) * T
        v_new[2] = vu_ref[k]
        # position: trapezoidal velocity, radii at the midpoint latitude
        r_m, r_n = _radii(lat_m)
        lat_new = lla[0] + 0.5 * (vel[1] + v_new[1]) * T / (r_m + h_m)
        lat_mid = 0.5 * (lla[0] + lat_new)
        _, r_n = _radii(lat_mid)
        lon_new = lla[1] + 0.5 * (vel[0] + v_new[0]) * T / ((r_n + h_m) * np.cos(lat_mid))
        h_new = h_ref[k]
        # attitude: body rotation with coning, n-frame rotation at the interval's mean state
        w_ie, w_en = _rates(lat_mid, 0.5 * (lla[2] + h_new), 0.5 * (vel[0] + v_new[0]),
                            0.5 * (vel[1] + v_new[1]))
        phi = dth + _cross(dth_p, dth) / 12.0
        q_new = _qmul(_rv2q(-(w_ie + w_en) * T), _qmul(q, _rv2q(phi)))
        q_new = q_new / np.sqrt(q_new[0] ** 2 + q_new[1] ** 2 + q_new[2] ** 2 + q_new[3] ** 2)
        # shift the state
        vel_p[:] = vel
        lla_p[:] = lla
        vel[:] = v_new
        lla[0], lla[1], lla[2] = lat_new, lon_new, h_new
        q[:] = q_new
        dth_p[:] = dth
        dv_p[:] = dv
        out_q[k] = q
        out_v[k] = vel
        out_lla[k] = lla
