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

The midpoint quantities (w_ie^n, w_en^n, the radii) are taken once per update, at the state
extrapolated to the middle of the interval from the two previous epochs (Savage's extrapolated
form); the radii and the latitude's cosine there serve the position update as well. (Taking them
instead at the mean of the old and new states for the attitude and the position moves a 2 h
analytic run by 4e-18 in the quaternion and 9e-16 m/s, and costs a second Earth evaluation: a
third of the update.)
The Earth model is :mod:`rotsins_mj.earth`, compiled: the truth uses the very same formulas.

The navigated frame is whatever frame the increments are in: s for the IMU (improved scheme),
b for increments already rotated into the vehicle (conventional scheme).
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import earth
from ..rotations import qmul

_OMEGA, _A, _E2 = earth.OMEGA_IE, earth.A, earth.E2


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


# The kernel works on scalars and tuples only: no array is allocated per update, and it divides
# only where the divisor changes (a constant's reciprocal is folded at compile time; docs/performance.md).

@numba.njit(cache=True, inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@numba.njit(cache=True, inline="always")
def _rv2q(v0, v1, v2):
    """Rotation vector -> quaternion (w-first); below 0.01 rad the series, whose next terms
    (a^6 / 46080, a^6 / 645120) are under 1e-16 there: exact in double precision."""
    a2 = v0 * v0 + v1 * v1 + v2 * v2
    if a2 < 1e-4:
        c = 1.0 - a2 * (1.0 / 8.0) + a2 * a2 * (1.0 / 384.0)
        k = 0.5 - a2 * (1.0 / 48.0) + a2 * a2 * (1.0 / 3840.0)
    else:
        a = np.sqrt(a2)
        c = np.cos(0.5 * a)
        k = np.sin(0.5 * a) / a
    return c, k * v0, k * v1, k * v2


@numba.njit(cache=True, inline="always")
def _qrot(w, x, y, z, v0, v1, v2):
    """C(q) v for a unit quaternion q = (w, x, y, z)."""
    return ((1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2,
            2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2,
            2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2)


@numba.njit(cache=True, inline="always")
def _earth(sl, cl, h, ve, vn):
    """At the latitude of sine sl and cosine cl, height h, with horizontal velocity (ve, vn):
    R_M, R_N (m), w_in^n = w_ie^n + w_en^n (rad/s, ENU) and w_ie^n's north and up components
    (the formulas of rotsins_mj.earth; gravity enters only the vertical channel, which is set
    from the reference)."""
    w = np.sqrt(1.0 - _E2 * sl * sl)
    r_n = _A / w
    r_m = r_n * (1.0 - _E2) / (w * w)
    wie_n, wie_u = _OMEGA * cl, _OMEGA * sl
    w_in = (-vn / (r_m + h), wie_n + ve / (r_n + h), wie_u + ve * (sl / cl) / (r_n + h))
    return r_m, r_n, w_in, wie_n, wie_u


@numba.njit(cache=True, inline="always")
def _sculled(tx, ty, tz, ux, uy, uz, tpx, tpy, tpz, upx, upy, upz):
    """The velocity increment dvel (u) in the frame at the interval's start, with the rotation
    and sculling terms of the increments t (dtheta) and the previous interval's tp, up:
    u + 1/2 t x u + 1/12 (tp x u + up x t)."""
    c1 = _cross(tx, ty, tz, ux, uy, uz)
    c2 = _cross(tpx, tpy, tpz, ux, uy, uz)
    c3 = _cross(upx, upy, upz, tx, ty, tz)
    return (ux + 0.5 * c1[0] + (c2[0] + c3[0]) * (1.0 / 12.0), uy + 0.5 * c1[1] + (c2[1] + c3[1]) * (1.0 / 12.0),
            uz + 0.5 * c1[2] + (c2[2] + c3[2]) * (1.0 / 12.0))


@numba.njit(cache=True, nogil=True, fastmath={"contract"})      # fused multiply-adds: rounded once, and faster
def _run(dtheta, dvel, h_ref, vu_ref, T, q, vel, lla, dth_p, dv_p, vel_p, lla_p, out_q, out_v, out_lla):
    qw, qx, qy, qz = q[0], q[1], q[2], q[3]
    ve, vn, vu = vel[0], vel[1], vel[2]
    lat, lon, h = lla[0], lla[1], lla[2]
    pve, pvn, pvu = vel_p[0], vel_p[1], vel_p[2]
    plat, plon, ph = lla_p[0], lla_p[1], lla_p[2]
    tpx, tpy, tpz = dth_p[0], dth_p[1], dth_p[2]
    upx, upy, upz = dv_p[0], dv_p[1], dv_p[2]
    for k in range(dtheta.shape[0]):
        tx, ty, tz = dtheta[k, 0], dtheta[k, 1], dtheta[k, 2]
        ux, uy, uz = dvel[k, 0], dvel[k, 1], dvel[k, 2]
        # the state extrapolated to the interval's midpoint, where the Earth terms are taken
        lat_m = 1.5 * lat - 0.5 * plat
        h_m = 1.5 * h - 0.5 * ph
        vme, vmn, vmu = 1.5 * ve - 0.5 * pve, 1.5 * vn - 0.5 * pvn, 1.5 * vu - 0.5 * pvu
        sl, cl = np.sin(lat_m), np.cos(lat_m)
        r_m, r_n, (we, wn, wu), wie_n, wie_u = _earth(sl, cl, h_m, vme, vmn)
        ze, zn, zu = we * T, wn * T, wu * T
        # velocity increment in the navigated frame: rotation and sculling
        bx, by, bz = _sculled(tx, ty, tz, ux, uy, uz, tpx, tpy, tpz, upx, upy, upz)
        nx, ny, nz = _qrot(qw, qx, qy, qz, bx, by, bz)
        cz = _cross(ze, zn, zu, nx, ny, nz)
        nx, ny = nx - 0.5 * cz[0], ny - 0.5 * cz[1]
        # Coriolis and transport rate, (2 w_ie + w_en) x v_m; gravity is vertical
        cc = _cross(we, wn + wie_n, wu + wie_u, vme, vmn, vmu)
        ve_new = ve + nx - cc[0] * T
        vn_new = vn + ny - cc[1] * T
        vu_new = vu_ref[k]                    # g enters only the vertical, which is set from the reference
        # position: trapezoidal velocity, radii at the midpoint latitude
        lat_new = lat + 0.5 * (vn + vn_new) * T / (r_m + h_m)
        h_new = h_ref[k]
        lon_new = lon + 0.5 * (ve + ve_new) * T / ((r_n + h_m) * cl)
        # attitude: body rotation with coning, n-frame rotation zeta
        cp = _cross(tpx, tpy, tpz, tx, ty, tz)
        b = _rv2q(tx + cp[0] * (1.0 / 12.0), ty + cp[1] * (1.0 / 12.0), tz + cp[2] * (1.0 / 12.0))
        r = _rv2q(-we * T, -wn * T, -wu * T)
        q1 = qmul(qw, qx, qy, qz, b[0], b[1], b[2], b[3])
        q2 = qmul(r[0], r[1], r[2], r[3], q1[0], q1[1], q1[2], q1[3])
        norm = np.sqrt(q2[0] ** 2 + q2[1] ** 2 + q2[2] ** 2 + q2[3] ** 2)
        inv = 1.0 / norm
        qw, qx, qy, qz = q2[0] * inv, q2[1] * inv, q2[2] * inv, q2[3] * inv
        # shift the state
        pve, pvn, pvu = ve, vn, vu
        plat, plon, ph = lat, lon, h
        ve, vn, vu = ve_new, vn_new, vu_new
        lat, lon, h = lat_new, lon_new, h_new
        tpx, tpy, tpz = tx, ty, tz
        upx, upy, upz = ux, uy, uz
        out_q[k, 0], out_q[k, 1], out_q[k, 2], out_q[k, 3] = qw, qx, qy, qz
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = ve, vn, vu
        out_lla[k, 0], out_lla[k, 1], out_lla[k, 2] = lat, lon, h
    q[0], q[1], q[2], q[3] = qw, qx, qy, qz
    vel[0], vel[1], vel[2] = ve, vn, vu
    lla[0], lla[1], lla[2] = lat, lon, h
    vel_p[0], vel_p[1], vel_p[2] = pve, pvn, pvu
    lla_p[0], lla_p[1], lla_p[2] = plat, plon, ph
    dth_p[0], dth_p[1], dth_p[2] = tpx, tpy, tpz
    dv_p[0], dv_p[1], dv_p[2] = upx, upy, upz
