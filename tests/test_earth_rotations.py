"""WGS-84 and rotation helpers against published values and exact identities."""

import numpy as np
import pytest

from rotsins_mj import earth, rotations as rot, units
from rotsins_mj.evaluation.linear import propagate


def test_normal_gravity_published_values():
    # WGS-84 (NIMA TR8350.2): 9.7803253359 at the equator, 9.8321849378 at the poles; eq. 4-1 with
    # the report's tabulated k = 0.00193185265241 and e^2 = 0.00669437999013 at 45 deg;
    # free-air gradient about -3.0877e-6 /s^2 at 45 deg
    np.testing.assert_allclose(earth.gravity(0.0, 0.0), 9.7803253359, rtol=1e-12)
    np.testing.assert_allclose(earth.gravity(np.pi / 2, 0.0), 9.8321849378, rtol=1e-12)
    tr8350 = 9.7803253359 * (1 + 0.00193185265241 * 0.5) / np.sqrt(1 - 0.00669437999013 * 0.5)
    np.testing.assert_allclose(earth.gravity(np.pi / 4, 0.0), tr8350, rtol=1e-11)
    grad = (earth.gravity(np.pi / 4, 100.0) - earth.gravity(np.pi / 4, 0.0)) / 100.0
    np.testing.assert_allclose(grad, -3.0877e-6, rtol=2e-3)


def test_geodetic_round_trip():
    rng = np.random.default_rng(0)
    lat = rng.uniform(-1.4, 1.4, 100)
    lon = rng.uniform(-3.1, 3.1, 100)
    h = rng.uniform(-100, 9000, 100)
    lat2, lon2, h2 = earth.ecef_to_lla(earth.lla_to_ecef(lat, lon, h))
    assert np.abs(lat2 - lat).max() < 1e-14 and np.abs(lon2 - lon).max() < 1e-14
    assert np.abs(h2 - h).max() < 1e-8


def test_local_tangent_is_enu_at_origin():
    lt = earth.LocalTangent(0.5, 1.9, 10.0)
    np.testing.assert_allclose(lt.lla(np.zeros(3)), [0.5, 1.9, 10.0], atol=1e-9)
    np.testing.assert_allclose(lt.C_ew, earth.C_en(0.5, 1.9), atol=0)      # w is ENU at the origin
    # 1 km north: latitude up by 1000 / (R_M + h), the local level tilted by the same angle about east
    lat, lon, h = lt.lla(np.array([0.0, 1000.0, 0.0]))
    r_m, _ = earth.radii(0.5)
    np.testing.assert_allclose(lat - 0.5, 1000.0 / (r_m + 10.0), rtol=1e-6)


def test_quaternion_dcm_euler_identities():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(500, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.sign(q[:, :1])
    C = rot.quat_to_dcm(q)
    np.testing.assert_allclose(C @ np.swapaxes(C, -1, -2), np.broadcast_to(np.eye(3), C.shape), atol=1e-15)
    np.testing.assert_allclose(rot.dcm_to_quat(C), q, atol=1e-15)
    np.testing.assert_allclose(rot.quat_to_dcm(rot.quat_mul(q, q[::-1])), C @ C[::-1], atol=1e-14)
    phi = rng.normal(size=(50, 3)) * 0.7
    np.testing.assert_allclose(rot.quat_to_rotvec(rot.rotvec_to_quat(phi)), phi, atol=1e-14)
    r, p, y = 0.3, -0.2, 2.5
    np.testing.assert_allclose(rot.dcm_to_euler(rot.euler_to_dcm(r, p, y)), (r, p, y), atol=1e-15)
    np.testing.assert_allclose(rot.quat_to_euler(q), rot.dcm_to_euler(C), atol=1e-13)
    # the gimbal order: a pure yaw of +10 deg (counter-clockwise) is a heading of 350 deg
    np.testing.assert_allclose(rot.heading(np.deg2rad(10.0)), np.deg2rad(350.0))


def test_linear_gravity_about_the_origin():
    """The ideal IMU's gravity, g0 + G p, against the exact field: the remainder is second order,
    7e-13 |p|^2 m/s^2 (the normal gravity's height term and the turn of the vertical), so under
    1e-12 at 1 m and 1e-8 at the 100 m the IMU allows (sim.ideal_imu.MAX_EXCURSION)."""
    from rotsins_mj.sim.ideal_imu import MAX_EXCURSION
    lt = earth.LocalTangent(0.5, 1.9, 10.0)
    g0, G = lt.gravity_linear()
    np.testing.assert_allclose(g0, [0.0, 0.0, -earth.gravity(0.5, 10.0)], atol=1e-15)
    free_air = (earth.gravity(0.5, 11.0) - earth.gravity(0.5, 9.0)) / 2.0      # d|g|/dh < 0
    np.testing.assert_allclose(G[2, 2], -free_air, rtol=1e-6)                   # g_z = -|g|
    rng = np.random.default_rng(4)
    for r, bound in ((1.0, 1e-12), (MAX_EXCURSION, 1e-8)):
        u = rng.normal(size=(200, 3))
        p = r * u / np.linalg.norm(u, axis=1)[:, None]
        rem = np.abs(lt.gravity_w(p) - (g0 + p @ G.T)).max()
        assert 0.2 * bound < rem < bound, (r, rem)


@pytest.mark.parametrize("lon0", [1.9, np.pi - 1e-9])
def test_quadratic_geodetic_position_about_the_origin(lon0):
    """The truth's geodetic position, lla0 + J p + p H p / 2, against the exact conversion: the
    remainder is third order (|p|^3 / R^3 rad, |p|^3 / R^2 m), so at 1 m it is the exact one's own
    rounding (2e-16 rad; its height rounds at 3e-9 m, ECEF coordinates of 6e6 m), and at the 100 m
    the IMU allows 2e-14 rad and 1e-7 m; the longitude is unwrapped across the date line."""
    from rotsins_mj.sim.ideal_imu import MAX_EXCURSION
    lt = earth.LocalTangent(0.5, lon0, 10.0)
    geo = lt.lla_quadratic()
    rng = np.random.default_rng(5)
    for r, bound_rad, bound_m in ((1.0, 1e-15, 1e-8), (MAX_EXCURSION, 2e-14, 1e-7)):
        u = rng.normal(size=(200, 3))
        p = r * u / np.linalg.norm(u, axis=1)[:, None]
        exact = lt.lla(p)
        for i in range(3):
            H = geo[i, 3:12].reshape(3, 3)
            quad = geo[i, 12] + p @ geo[i, :3] + 0.5 * np.einsum("ni,ij,nj->n", p, H, p)
            err = np.abs((quad - exact[i] + np.pi) % (2 * np.pi) - np.pi) if i == 1 else np.abs(quad - exact[i])
            assert err.max() < (bound_m if i == 2 else bound_rad), (r, i, err.max())


def test_sincos_by_angle_sums_stays_on_libm():
    """sincos_next over a walk of small steps (and a jump, a NaN) against libm: starting afresh
    every ANGLE_SUM_RUN steps, its two roundings a step stay within 1e-14 (32 roundings of 2e-16
    at most, the bound its callers rely on)."""
    rng = np.random.default_rng(3)
    x = np.cumsum(rng.uniform(-9e-4, 9e-4, 5000)) + 1.3
    x[2000:] += 2.0                          # a jump of 2 rad: evaluated afresh
    x[3000] = np.nan                         # a dropout: NaN there, afresh after it
    s, c, prev = 0.0, 1.0, np.nan
    out = np.empty((len(x), 2))
    for k, xk in enumerate(x):
        s, c = rot.sincos_next(xk, prev, s, c, k % rot.ANGLE_SUM_RUN == 0)
        out[k], prev = (s, c), xk
    assert np.isnan(out[3000]).all()
    ok = np.isfinite(x)
    err = np.abs(out[ok] - np.column_stack([np.sin(x), np.cos(x)])[ok]).max()
    assert 0 < err < 1e-14, err


def test_the_free_oscillation_has_the_schuler_period():
    """earth.schuler_period against the linear error model (evaluation.linear): a 15 arcsec tilt about
    east and nothing else, 6 h at 30 deg, the north velocity error oscillates with its period.
    Budget: the Foucault coupling (Earth rate sin L, 3 % of the Schuler rate) splits the
    frequency by its square, 1e-3 relative, and the crossings are interpolated on a 10 s grid;
    bound 0.2 % (measured 0.1 %)."""
    lat = np.deg2rad(30.0)
    t = np.arange(0.0, 6 * 3600.0 + 1, 10.0)
    zero = np.zeros((2 * len(t) - 1, 3))
    v_n = propagate(t, zero, zero, lat, 0.0, (15 * units.ARCSEC, 0.0, 0.0)).dv[:, 1]
    k = np.flatnonzero(np.sign(v_n[1:]) * np.sign(v_n[:-1]) < 0)
    crossings = t[k] + 10.0 * v_n[k] / (v_n[k] - v_n[k + 1])
    period = 2 * (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert len(crossings) >= 6
    np.testing.assert_allclose(period, earth.schuler_period(lat, 0.0), rtol=2e-3)
