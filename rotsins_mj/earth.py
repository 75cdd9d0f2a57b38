"""WGS-84 Earth: ellipsoid, normal gravity, local-level frames and geodetic conversions.

The one Earth model of the package: the truth (ideal IMU) and every navigation scheme call these
functions, so a mismatch of constants can never appear as a tilt.

Frames: e = ECEF (WGS-84), n = local-level East-North-Up at a geodetic position (lat, lon, h).
Angles in rad, lengths in m. Functions accept scalars or arrays (broadcasting over leading axes);
those marked ``register_jitable`` are also compiled into numba kernels (the ideal IMU's truth),
the same source for both.
"""

import numpy as np
from numba.extending import register_jitable

from .rotations import wrap_angle

A = 6378137.0                    #: semi-major axis, m
F = 1.0 / 298.257223563          #: flattening
E2 = F * (2.0 - F)               #: first eccentricity squared
B = A * (1.0 - F)                #: semi-minor axis, m
OMEGA_IE = 7.292115e-5           #: Earth rotation rate, rad/s
GM = 3.986004418e14              #: gravitational constant, m^3/s^2
GAMMA_E = 9.7803253359           #: normal gravity at the equator, m/s^2
GAMMA_P = 9.8321849378           #: normal gravity at the poles, m/s^2
_K_SOMIGLIANA = B * GAMMA_P / (A * GAMMA_E) - 1.0
_M = OMEGA_IE**2 * A**2 * B / GM


@register_jitable(inline="always")
def radii(lat):
    """Meridian radius R_M and prime-vertical radius R_N (m) at geodetic latitude ``lat``."""
    s = np.sin(lat)
    s2 = s * s                                   # not ** 2: a contracted kernel links no int_power
    w = np.sqrt(1.0 - E2 * s2)
    r_n = A / w
    r_m = r_n * (1.0 - E2) / (w * w)
    return r_m, r_n


@register_jitable(inline="always")
def gravity(lat, h):
    """WGS-84 normal gravity magnitude (m/s^2): Somigliana at the ellipsoid, second-order in height.

    The vector is (0, 0, -gravity(lat, h)) in the local ENU frame (deflection of the normal off the
    ellipsoid is neglected, identically in truth and navigation).
    """
    s = np.sin(lat)
    s2 = s * s
    g0 = GAMMA_E * (1.0 + _K_SOMIGLIANA * s2) / np.sqrt(1.0 - E2 * s2)
    return g0 * (1.0 - 2.0 / A * (1.0 + F + _M - 2.0 * F * s2) * h + 3.0 / (A * A) * h * h)


def schuler_period(lat, h):
    """The Schuler period (s), 2 pi sqrt(R / g) with R the Gaussian mean radius sqrt(R_M R_N) plus
    ``h``: the period of the horizontal error loop of a navigation on the Earth (84.4 min at 30 deg).
    A drift modulated near this period drives the loop near resonance."""
    r_m, r_n = radii(lat)
    return 2.0 * np.pi * np.sqrt((np.sqrt(r_m * r_n) + h) / gravity(lat, h))


def omega_ie_n(lat):
    """Earth rate in ENU (rad/s), shape (..., 3)."""
    lat = np.asarray(lat, dtype=float)
    return np.stack([np.zeros_like(lat), OMEGA_IE * np.cos(lat), OMEGA_IE * np.sin(lat)], axis=-1)


def enu_axes(lat, lon):
    """The East, North and Up unit vectors at (lat, lon) in ECEF, as three 3-tuples."""
    return enu_axes_of(np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon))


@register_jitable(inline="always")
def enu_axes_of(sl, cl, so, co):
    """enu_axes from the sine and cosine of latitude (sl, cl) and longitude (so, co)."""
    return (-so, co, 0.0 * so), (-sl * co, -sl * so, cl), (cl * co, cl * so, sl)


def C_en(lat, lon):
    """C_en: DCM taking ENU vectors at (lat, lon) to ECEF, shape (..., 3, 3); columns E, N, U."""
    return np.stack([np.stack(axis, axis=-1) for axis in enu_axes(lat, lon)], axis=-1)


def lla_to_ecef(lat, lon, h):
    """Geodetic (rad, rad, m) -> ECEF position (m), shape (..., 3)."""
    _, r_n = radii(lat)
    cl = np.cos(lat)
    return np.stack([(r_n + h) * cl * np.cos(lon),
                     (r_n + h) * cl * np.sin(lon),
                     (r_n * (1.0 - E2) + h) * np.sin(lat)], axis=-1)


def ecef_to_lla(r):
    """ECEF (m), shape (..., 3) -> (lat, lon, h) in rad, rad, m.

    Bowring's initial value refined by two Newton-like iterations of the latitude equation: exact
    to well below 1e-15 rad near the ellipsoid surface.
    """
    return geodetic_of(r[..., 0], r[..., 1], r[..., 2])


@register_jitable(inline="always")
def geodetic_of(x, y, z):
    """ecef_to_lla of the ECEF components x, y, z (m; scalars, or arrays of one shape). Products
    and a square root, not hypot and powers: inlined into a contracted kernel (the ideal IMU's
    truth) it links no separately compiled arithmetic (tests/test_same_bytes.py)."""
    lon = np.arctan2(y, x)
    p = np.sqrt(x * x + y * y)
    ep2 = E2 / (1.0 - E2)
    beta = np.arctan2(A * z, B * p)
    sb, cb = np.sin(beta), np.cos(beta)
    lat = np.arctan2(z + ep2 * B * (sb * sb * sb), p - E2 * A * (cb * cb * cb))
    for _ in range(2):
        _, r_n = radii(lat)
        h = p * np.cos(lat) + z * np.sin(lat) - A * A / r_n
        lat = np.arctan2(z, p * (1.0 - E2 * r_n / (r_n + h)))
    _, r_n = radii(lat)
    h = p * np.cos(lat) + z * np.sin(lat) - A * A / r_n
    return lat, lon, h


class LocalTangent:
    """The simulation world: an Earth-fixed ENU tangent frame w at a reference geodetic point.

    MuJoCo's world frame is this frame. A point p_w (m) in it has ECEF position
    ``r0 + C_ew @ p_w``; the local-level frame at that point is rotated from w by ~|p_w|/R.
    """

    def __init__(self, lat0, lon0, h0):
        self.lat0, self.lon0, self.h0 = float(lat0), float(lon0), float(h0)
        self.C_ew = C_en(self.lat0, self.lon0)          # w -> e
        self.r0 = lla_to_ecef(self.lat0, self.lon0, self.h0)
        self.omega_ie_w = omega_ie_n(self.lat0)          # Earth rate in w (constant), rad/s

    def lla(self, p_w):
        """Geodetic position of world points p_w (..., 3) -> (lat, lon, h)."""
        return ecef_to_lla(self.r0 + p_w @ self.C_ew.T)

    def gravity_w(self, p_w):
        """Normal gravity vector (m/s^2) at world points p_w, expressed in w, shape (..., 3)."""
        lat, lon, h = self.lla(p_w)
        up_w = (self.C_ew.T @ C_en(lat, lon)[..., :, 2, None])[..., 0]
        return -gravity(lat, h)[..., None] * up_w

    def gravity_linear(self, step=10.0):
        """Normal gravity to first order about the origin: g_w(p) ~ g0 + G p, returns g0 (3,) in
        m/s^2 and the gradient G (3, 3) in 1/s^2 (central differences of :meth:`gravity_w`; their
        truncation, step^2 |d3g/dp3| / 6, is below 1e-17). The second-order remainder is mostly the
        normal gravity's height term 3 g h^2 / a^2, with the turn of the vertical (g |p|^2 / 2 r^2):
        7e-13 |p|^2 m/s^2 (|p| in m), 7e-9 m/s^2 at 100 m (a test measures it)."""
        g0 = self.gravity_w(np.zeros(3))
        G = np.empty((3, 3))
        for j in range(3):
            d = np.zeros(3)
            d[j] = step
            G[:, j] = (self.gravity_w(d) - self.gravity_w(-d)) / (2.0 * step)
        return g0, G

    def lla_quadratic(self, step=10.0):
        """Geodetic position of world points to second order about the origin: the rows of
        (3, 13) are, for lat (rad), lon (rad), h (m) in turn, the change's gradient (3,) and
        Hessian (9,) in p_w (m), then the value at the origin:
        lla_i(p) ~ lla0_i + J_i p + p H_i p / 2 (central differences of :meth:`lla` with
        ``step``: truncation step^2 |d3/dp3| / 6, 1e-20 rad and 4e-13 m per m; rounding of h's
        differences 1e-10 m per m). The remainder is third order, |p|^3 / R^3 rad and |p|^3 / R^2
        m: 4e-15 rad and 3e-8 m at 100 m (a test measures it)."""
        base = np.array(self.lla(np.zeros(3)))

        def f(p):                                   # the change from the origin, longitude unwrapped
            d = np.array(self.lla(p)) - base
            d[1] = wrap_angle(d[1])
            return d
        e = np.eye(3) * step
        out = np.zeros((3, 13))
        for i in range(3):
            out[:, i] = (f(e[i]) - f(-e[i])) / (2.0 * step)
            for j in range(3):
                out[:, 3 + 3 * i + j] = (f(e[i] + e[j]) - f(e[i] - e[j]) - f(e[j] - e[i]) + f(-e[i] - e[j])) / (4.0 * step**2)
        out[:, 12] = base
        return out
