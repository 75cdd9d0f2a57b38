"""Exact analytic increments for reference cases without physics.

A level IMU on a static base at latitude ``lat``, turning about its z axis at a constant ``rate``
(s = Rz(rate t) in the ENU frame; rate 0 is a parked IMU heading north). Used as the oracle
stream of the linear-model test and of the navigation throughput benchmark.

For the alignment's tests: the same level IMU indexing through a turntable schedule's positions,
with constant sensor biases (indexing_increments), and a sinusoidal roll about a still pivot
with a lever arm to the IMU site (Rolling), both integrated by Gauss-Legendre quadrature.
"""

from dataclasses import dataclass

import numpy as np

from .. import earth
from ..earth import LocalTangent
from ..rotations import axis_rot, dcm_to_quat, quat_about_z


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


# Gauss-Legendre nodes and weights on [0, 1]: the quadrature of the streams below. Six nodes
# integrate polynomials of degree 11 exactly; on an interval of T = 5 ms the integrands' Taylor
# remainder is (w T)^12 / 12! small (w their fastest angular frequency): rounding.
_GL_X, _GL_W = np.polynomial.legendre.leggauss(6)
_GL_X, _GL_W = 0.5 * (_GL_X + 1.0), 0.5 * _GL_W


def _nodes(i0, n, period):
    """The quadrature times (n, 6) of intervals i0 .. i0 + n - 1 (s)."""
    return ((i0 + np.arange(n))[:, None] + _GL_X) * period


def _integrate(values, period):
    """The intervals' integrals (n, 3) of ``values`` (n, 6, 3) sampled at :func:`_nodes`."""
    return period * np.einsum("k,nkj->nj", _GL_W, values)


def indexing_increments(i0, n, period, lat, h, schedule, gyro_bias=(0.0, 0.0, 0.0), accel_bias=(0.0, 0.0, 0.0)):
    """Exact (dtheta, dvel), each (n, 3) in s, over intervals i0 .. i0 + n - 1 of ``period`` s, of
    a level IMU on a static base at latitude ``lat`` (rad), height ``h`` (m), turned about its z
    axis by the angle alpha(t) of ``schedule`` (a sim.profiles.TurntableSchedule): C_ns = Rz(alpha),
    heading north at alpha = 0; plus constant biases in s (gyro rad/s, accelerometer m/s^2).

        w_is^s = Rz(-alpha) w_ie^n + alpha' e_z = (W_N sin alpha, W_N cos alpha, W_U + alpha')
        f^s    = (0, 0, g)                     (normal gravity's reaction; the site on the axis)

    with W_N, W_U = Omega cos L, Omega sin L. dtheta_z = W_U T + alpha(t1) - alpha(t0) exactly;
    its horizontal components by 6-node Gauss-Legendre. The schedule's angle is smooth within its
    segments; where an interval holds a joint (the rate ramps' jerk steps by
    peak pi^2 / (2 ramp^2), 0.4 rad/s^3 for 9 deg/s and 10 deg/s^2) the rule errs by about
    W_N jerk T^4 / 5! < 1e-15 rad, a few times per move.
    """
    w_n, w_u = earth.OMEGA_IE * np.cos(lat), earth.OMEGA_IE * np.sin(lat)
    alpha = _about_z(schedule, _nodes(i0, n, period))
    rate = np.stack([w_n * np.sin(alpha), w_n * np.cos(alpha), np.zeros_like(alpha)], -1)
    dtheta = _integrate(rate, period)
    ends = _about_z(schedule, (i0 + np.arange(n + 1)) * period)
    dtheta[:, 2] = w_u * period + np.diff(ends)
    dvel = np.zeros((n, 3))
    dvel[:, 2] = earth.gravity(lat, h) * period
    return dtheta + np.asarray(gyro_bias) * period, dvel + np.asarray(accel_bias) * period


def indexing_attitude(t, schedule):
    """q_ns (w-first), (n, 4), of the indexing IMU of :func:`indexing_increments` at times t (s)."""
    return quat_about_z(_about_z(schedule, np.asarray(t, float)))


def _about_z(schedule, t):
    """The angle (t's shape) of a single-axis schedule about z at times t (s)."""
    if schedule.axes != ("z",):
        raise ValueError(f"a schedule of axes {schedule.axes}: the indexing IMU turns about z alone")
    return schedule(t)[0][..., 0]


@dataclass(frozen=True)
class Rolling:
    """A sinusoidal roll about a still pivot: the IMU (s = b) at C_ws = Ry(theta(t)),
    theta = amplitude sin(2 pi t / period + phase) (rad, s, rad), in the Earth-fixed tangent frame
    w (ENU) at the pivot's geodetic position ``lla`` (rad, rad, m); the IMU site at lever_arm_s (m,
    fixed in s) from the pivot: p_w(t) = C_ws(t) r^s."""

    lla: tuple
    amplitude: float
    period: float
    lever_arm_s: tuple
    phase: float = 0.0

    def angles(self, t):
        """theta, theta', theta'' (rad, rad/s, rad/s^2) at times t (any shape)."""
        w = 2.0 * np.pi / self.period
        x = w * np.asarray(t, float) + self.phase
        return self.amplitude * np.sin(x), self.amplitude * w * np.cos(x), -self.amplitude * w * w * np.sin(x)

    def motion(self, t):
        """C_ws (..., 3, 3); the site's position, velocity and acceleration relative to the Earth
        in w, (..., 3) each, m, m/s, m/s^2: with w_ws^s = theta' e_y,
        p = C r, v = C (w x r), a = C (w' x r + w x (w x r))."""
        th, dth, ddth = self.angles(t)
        C = axis_rot((0.0, 1.0, 0.0), th)
        r = np.asarray(self.lever_arm_s, float)
        e_y = np.array([0.0, 1.0, 0.0])
        wxr = np.cross(e_y, r)
        v_s = dth[..., None] * wxr
        a_s = ddth[..., None] * wxr + (dth**2)[..., None] * np.cross(e_y, wxr)
        return C, C @ r, (C @ v_s[..., None])[..., 0], (C @ a_s[..., None])[..., 0]

    def increments(self, i0, n, period):
        """Exact (dtheta, dvel), each (n, 3) in s, over intervals i0 .. i0 + n - 1 of ``period`` s,
        by 6-node Gauss-Legendre (the integrands are sinusoids: rounding):

            w_is^s = C_sw w_ie^w + theta' e_y,
            f^s    = C_sw (a_w + 2 w_ie^w x v_w - g_w(p_w))

        with g_w WGS-84 normal gravity to first order about the pivot (LocalTangent.gravity_linear:
        7e-13 |p|^2 m/s^2 off, 1e-14 m/s^2 at 0.13 m)."""
        tangent = LocalTangent(*self.lla)
        g0, G = tangent.gravity_linear()
        t = _nodes(i0, n, period)
        C, p, v, a = self.motion(t)
        C_sw = np.swapaxes(C, -1, -2)
        f_w = a + 2.0 * np.cross(tangent.omega_ie_w, v) - (g0 + p @ G.T)
        w_s = (C_sw @ tangent.omega_ie_w)
        w_s[..., 1] += self.angles(t)[1]
        return _integrate(w_s, period), _integrate((C_sw @ f_w[..., None])[..., 0], period)

    def truth(self, t):
        """The site's q_ns (n, 4), vel_enu (n, 3) and lla (n, 3) at times t (n,) (s), in the local
        level frame at the site: C_nw = C_en(site)^T C_ew (1e-8 rad from w at 0.13 m)."""
        tangent = LocalTangent(*self.lla)
        C_ws, p, v, _ = self.motion(t)
        lla = np.stack(tangent.lla(p), -1)
        C_nw = np.swapaxes(earth.C_en(lla[:, 0], lla[:, 1]), -1, -2) @ tangent.C_ew
        return dcm_to_quat(C_nw @ C_ws), (C_nw @ v[..., None])[..., 0], lla
