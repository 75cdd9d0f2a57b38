"""Precision strapdown mechanization in the local-level ENU frame, fed by increments.

Algorithm (Savage 1998, "Strapdown inertial navigation integration algorithm design", parts 1-2;
single-sample updates at the IMU rate with the previous interval's increments for the coning and
sculling terms):

    attitude   phi     = dtheta + 1/12 dtheta_prev x dtheta                (coning)
               q_nx   <- q(-zeta) * q_nx * q(phi),   zeta = w_in^n T at the interval midpoint
    velocity   dv_b    = dvel + 1/2 dtheta x dvel
                         + 1/12 (dtheta_prev x dvel + dvel_prev x dtheta)  (rotation + sculling)
               v_n    += (I - 1/2 [zeta x]) C_nx dv_b + (g_n - (2 w_ie^n + w_en^n) x v_n) T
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

The update steps are public compiled functions, one interval each, as KF-GINS's insmech.cpp
separates them: ``attitude_update`` (with ``coning``), ``velocity_increment`` (with ``sculled``)
and ``velocity_update``, ``position_update``; ``integrate`` runs them over an array of intervals
(``Strapdown.step``'s kernel), and the alignment uses the same steps (its coarse stage in a frame
frozen in inertial space: zeta = 0) and ``integrate`` itself (its fine stage).
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import earth
from ..rotations import cross_of, qmul, quat_of_rotvec, rotate_of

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

    def step(self, dtheta, dvel, h_ref, vu_ref, feedback=None):
        """Process n intervals. dtheta, dvel (n, 3) in the navigated frame; h_ref, vu_ref (n,):
        the reference height (m) and vertical velocity (m/s) at the end of each interval.
        ``feedback``: a damping network with its plan for these intervals (nav.damping.Damper),
        whose ``integrate`` runs in place of :func:`integrate`; None: free inertial."""
        n = len(dtheta)
        out = NavOutput(self.i + 1, np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)))
        s = self.state
        run = integrate if feedback is None else feedback.integrate
        run(np.ascontiguousarray(dtheta, float), np.ascontiguousarray(dvel, float),
             np.ascontiguousarray(h_ref, float), np.ascontiguousarray(vu_ref, float), self.period,
             s.q, s.vel, s.lla, s.dtheta_prev, s.dvel_prev, s.vel_prev, s.lla_prev,
             out.q, out.vel_enu, out.lla)
        self.i += n
        return out


# The update steps, after KF-GINS's insmech.cpp (attUpdate, velUpdate, posUpdate), each one
# interval's, on scalars and tuples only (no array is allocated per update; compiled into the
# caller, with its flags), and dividing only where the divisor changes (a constant's reciprocal is
# folded at compile time). ``integrate`` runs them over an array of intervals.

@numba.njit(cache=True, inline="always")
def coning(dtheta, dtheta_prev):
    """The rotation vector of the interval, phi = dtheta + 1/12 dtheta_prev x dtheta (rad, (3,)
    tuple), from its angle increment dtheta and the previous interval's dtheta_prev ((3,) tuples,
    rad, in x): Savage's single-sample coning correction, the previous interval standing in for
    the first half of a two-sample one."""
    c = cross_of(dtheta_prev[0], dtheta_prev[1], dtheta_prev[2], dtheta[0], dtheta[1], dtheta[2])
    return (dtheta[0] + c[0] * (1.0 / 12.0), dtheta[1] + c[1] * (1.0 / 12.0), dtheta[2] + c[2] * (1.0 / 12.0))


@numba.njit(cache=True, inline="always")
def attitude_update(q, dtheta, dtheta_prev, zeta):
    """One interval's attitude update: q_nx <- q(-zeta) * q_nx * q(phi), normalized, with phi
    the interval's coning-corrected rotation (:func:`coning`).

    q : q_nx at the interval's start, (4,) tuple, w-first.
    dtheta, dtheta_prev : the interval's and the previous interval's angle increments in x,
        (3,) tuples (rad).
    zeta : the n frame's rotation over the interval, w_in^n T at its midpoint, (3,) tuple (rad);
        zero for a frame fixed in inertial space (the coarse alignment's s0).
    Returns q_nx at the interval's end, (4,) tuple."""
    phi = coning(dtheta, dtheta_prev)
    b = quat_of_rotvec(phi[0], phi[1], phi[2])
    r = quat_of_rotvec(-zeta[0], -zeta[1], -zeta[2])
    q1 = qmul(q[0], q[1], q[2], q[3], b[0], b[1], b[2], b[3])
    q2 = qmul(r[0], r[1], r[2], r[3], q1[0], q1[1], q1[2], q1[3])
    inv = 1.0 / np.sqrt(q2[0] * q2[0] + q2[1] * q2[1] + q2[2] * q2[2] + q2[3] * q2[3])   # products, not ** (int_power is linked with its first caller's flags)
    return q2[0] * inv, q2[1] * inv, q2[2] * inv, q2[3] * inv


@numba.njit(cache=True, inline="always")
def sculled(dtheta, dvel, dtheta_prev, dvel_prev):
    """The velocity increment of the interval in x at its start, with the rotation and sculling
    terms: dvel + 1/2 dtheta x dvel + 1/12 (dtheta_prev x dvel + dvel_prev x dtheta).

    dtheta, dvel : the interval's angle (rad) and velocity (m/s) increments in x, (3,) tuples;
    dtheta_prev, dvel_prev : the previous interval's. Returns (3,) tuple (m/s)."""
    tx, ty, tz = dtheta
    ux, uy, uz = dvel
    c1 = cross_of(tx, ty, tz, ux, uy, uz)
    c2 = cross_of(dtheta_prev[0], dtheta_prev[1], dtheta_prev[2], ux, uy, uz)
    c3 = cross_of(dvel_prev[0], dvel_prev[1], dvel_prev[2], tx, ty, tz)
    return (ux + 0.5 * c1[0] + (c2[0] + c3[0]) * (1.0 / 12.0), uy + 0.5 * c1[1] + (c2[1] + c3[1]) * (1.0 / 12.0),
            uz + 0.5 * c1[2] + (c2[2] + c3[2]) * (1.0 / 12.0))


@numba.njit(cache=True, inline="always")
def velocity_increment(q, dtheta, dvel, dtheta_prev, dvel_prev, zeta):
    """The specific force's velocity increment over one interval in n,
    dv_f^n = (I - 1/2 [zeta x]) C_nx dv_x, dv_x the :func:`sculled` increment (the n frame turns
    by zeta over the interval: its midpoint's C_nx, to first order).

    q : q_nx at the interval's start, (4,) tuple; dtheta, dvel, dtheta_prev, dvel_prev : as
    :func:`sculled`; zeta : as :func:`attitude_update` (zero: dv_f^n = C_nx dv_x).
    Returns (3,) tuple (m/s)."""
    bx, by, bz = sculled(dtheta, dvel, dtheta_prev, dvel_prev)
    nx, ny, nz = rotate_of(q[0], q[1], q[2], q[3], bx, by, bz)
    cz = cross_of(zeta[0], zeta[1], zeta[2], nx, ny, nz)
    return nx - 0.5 * cz[0], ny - 0.5 * cz[1], nz - 0.5 * cz[2]


@numba.njit(cache=True, inline="always")
def velocity_update(v, dv_f, w_cor, v_mid, T):
    """One interval's horizontal velocity update, v_EN + dv_f^n - (w_cor x v_mid) T, w_cor =
    2 w_ie^n + w_en^n (Coriolis and transport rate) and v_mid the velocity at the interval's
    midpoint. Gravity is vertical and the vertical velocity is set from a reference (the
    free-inertial vertical channel diverges), so only E and N are updated.

    v, dv_f, w_cor, v_mid : (3,) tuples, ENU (m/s, m/s, rad/s, m/s); T the interval (s).
    Returns (v_E, v_N) (m/s) at the interval's end."""
    cc = cross_of(w_cor[0], w_cor[1], w_cor[2], v_mid[0], v_mid[1], v_mid[2])
    return v[0] + dv_f[0] - cc[0] * T, v[1] + dv_f[1] - cc[1] * T


@numba.njit(cache=True, inline="always")
def position_update(lat, lon, v, v_new, r_m, r_n, h_mid, cos_lat_mid, T):
    """One interval's latitude and longitude (rad) by the trapezoidal velocity:
    lat += (v_N + v_N') T / 2 / (R_M + h), lon += (v_E + v_E') T / 2 / ((R_N + h) cos L), the
    radii R_M, R_N (m), the height h_mid (m) and cos L at the interval's midpoint.

    v, v_new : the velocity (ENU, m/s, tuples of at least E, N) at the interval's start and end.
    Returns (lat, lon) at its end."""
    return (lat + 0.5 * (v[1] + v_new[1]) * T / (r_m + h_mid),
            lon + 0.5 * (v[0] + v_new[0]) * T / ((r_n + h_mid) * cos_lat_mid))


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
def interval(qc, v, lat, lon, h, pv, plat, ph, t, u, tp, up, T, vu_new, w_fb):
    """One interval of the strapdown (the module docstring): the state at its start (q_nx qc
    (4,) tuple, velocity v (3,) tuple, lat, lon, h) and the previous epoch's (pv, plat, ph), the
    interval's and the previous interval's increments t, u and tp, up ((3,) tuples), the vertical
    velocity vu_new at its end; ``w_fb`` (3,) tuple rad/s, ENU, is added to the n frame's
    rotation rate w_in^n (a damping network's correction, nav.damping), or None for free
    inertial (the branch pruned where it is compiled: the free path as it was).

    Returns q_nx, v (3,) tuples, lat, lon at its end, and R_M, R_N (m), tan L at its midpoint."""
    # the state extrapolated to the interval's midpoint, where the Earth terms are taken
    lat_m = 1.5 * lat - 0.5 * plat
    h_m = 1.5 * h - 0.5 * ph
    v_m = (1.5 * v[0] - 0.5 * pv[0], 1.5 * v[1] - 0.5 * pv[1], 1.5 * v[2] - 0.5 * pv[2])
    sl, cl = np.sin(lat_m), np.cos(lat_m)
    r_m, r_n, (we, wn, wu), wie_n, wie_u = _earth(sl, cl, h_m, v_m[0], v_m[1])
    if w_fb is None:                      # free inertial: pruned at compile time
        zeta = (we * T, wn * T, wu * T)
    else:
        zeta = ((we + w_fb[0]) * T, (wn + w_fb[1]) * T, (wu + w_fb[2]) * T)
    dv_f = velocity_increment(qc, t, u, tp, up, zeta)
    ve_new, vn_new = velocity_update(v, dv_f, (we, wn + wie_n, wu + wie_u), v_m, T)
    v_new = (ve_new, vn_new, vu_new)       # g enters only the vertical, which is set from the reference
    lat_new, lon_new = position_update(lat, lon, v, v_new, r_m, r_n, h_m, cl, T)
    return attitude_update(qc, t, tp, zeta), v_new, lat_new, lon_new, r_m, r_n, sl / cl


@numba.njit(cache=True, inline="always")
def load(q, vel, lla, dth_p, dv_p, vel_p, lla_p):
    """The NavState's arrays as the tuples and scalars a kernel's loop carries: q_nx, v, lat, lon,
    h, the previous epoch's v, lat, lon, h, and the previous interval's dtheta, dvel."""
    return ((q[0], q[1], q[2], q[3]), (vel[0], vel[1], vel[2]), lla[0], lla[1], lla[2],
            (vel_p[0], vel_p[1], vel_p[2]), lla_p[0], lla_p[1], lla_p[2],
            (dth_p[0], dth_p[1], dth_p[2]), (dv_p[0], dv_p[1], dv_p[2]))


@numba.njit(cache=True, inline="always")
def store(q, vel, lla, dth_p, dv_p, vel_p, lla_p, qc, v, lat, lon, h, pv, plat, plon, ph, tp, up):
    """:func:`load`'s values written back into the NavState's arrays."""
    q[0], q[1], q[2], q[3] = qc
    vel[0], vel[1], vel[2] = v
    lla[0], lla[1], lla[2] = lat, lon, h
    vel_p[0], vel_p[1], vel_p[2] = pv
    lla_p[0], lla_p[1], lla_p[2] = plat, plon, ph
    dth_p[0], dth_p[1], dth_p[2] = tp
    dv_p[0], dv_p[1], dv_p[2] = up


@numba.njit(cache=True, nogil=True, fastmath={"contract"})      # fused multiply-adds: rounded once, 15 % faster
def integrate(dtheta, dvel, h_ref, vu_ref, T, q, vel, lla, dth_p, dv_p, vel_p, lla_p, out_q, out_v, out_lla):
    """The strapdown over n intervals (the module docstring), compiled; callable from kernels.

    dtheta, dvel : (n, 3) increments in x (rad, m/s); h_ref, vu_ref : (n,) the reference height
    (m) and vertical velocity (m/s) at each interval's end; T : the interval (s).
    q (4,), vel (3,), lla (3,), dth_p, dv_p (3,), vel_p, lla_p (3,) : the NavState's arrays at the
    epoch before the first interval, updated in place to the last.
    out_q (n, 4), out_v (n, 3), out_lla (n, 3) : the state at each interval's end."""
    qc, v, lat, lon, h, pv, plat, plon, ph, tp, up = load(q, vel, lla, dth_p, dv_p, vel_p, lla_p)
    for k in range(dtheta.shape[0]):
        t = (dtheta[k, 0], dtheta[k, 1], dtheta[k, 2])
        u = (dvel[k, 0], dvel[k, 1], dvel[k, 2])
        qc, v_new, lat_new, lon_new, _, _, _ = interval(qc, v, lat, lon, h, pv, plat, ph, t, u, tp, up, T,
                                                         vu_ref[k], None)
        # shift the state
        pv, plat, plon, ph = v, lat, lon, h
        v, lat, lon, h = v_new, lat_new, lon_new, h_ref[k]
        tp, up = t, u
        out_q[k, 0], out_q[k, 1], out_q[k, 2], out_q[k, 3] = qc
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = v
        out_lla[k, 0], out_lla[k, 1], out_lla[k, 2] = lat, lon, h
    store(q, vel, lla, dth_p, dv_p, vel_p, lla_p, qc, v, lat, lon, h, pv, plat, plon, ph, tp, up)
