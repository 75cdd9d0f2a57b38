"""The compensation stage (sensors.compensation): the inverse of the measurement model."""

import numpy as np

from rotsins_mj import earth
from rotsins_mj.chunks import Increments, MeasuredChunk
from rotsins_mj.sensors.compensation import Compensation
from rotsins_mj.sim.model import load_rig

T = 0.005
ARMS = load_rig().lever_arms


def _rigid(w0, dw, n, f0=(0.1, -0.2, 9.8)):
    """Increments of a block whose rate is w0 + dw t (rad/s, linear in t, s-frame), its IMU
    site's specific force f0 constant: dtheta (n, 3) exact, dvel (n, 3) of each accelerometer at
    ARMS, by 4-point Gauss-Legendre per interval of f0 + dw x r + w x (w x r) - Gamma r (a
    quadratic in t: exact), Gamma the spherical Earth's gravitation gradient about f0's vertical."""
    x, wt = np.polynomial.legendre.leggauss(4)
    up = np.asarray(f0) / np.linalg.norm(f0)
    Gamma = np.linalg.norm(f0) / earth.A * (3.0 * np.outer(up, up) - np.eye(3))
    dtheta, dvel = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        t = (k + 0.5 + 0.5 * x) * T
        for tj, g in zip(t, wt * 0.5 * T):
            w = np.asarray(w0) + np.asarray(dw) * tj
            dtheta[k] += g * w
            for i in range(3):
                dvel[k, i] += g * (np.asarray(f0) + np.cross(dw, ARMS[i]) + np.cross(w, np.cross(w, ARMS[i]))
                                   - Gamma @ ARMS[i])[i]
    return dtheta, dvel, np.asarray(f0) * T


def _chunk(i0, dtheta, dvel):
    return MeasuredChunk(None, Increments(i0, dtheta, dvel), None, {})


def test_the_nominal_compensation_removes_the_size_effect_in_chunks():
    """A block turning at 30 deg/s about a tilted axis, speeding up at 2 deg/s^2: after the
    nominal compensation every accelerometer gives the IMU site's force f0 T within 1e-12 m/s
    (the tangential term exact for a quadratic rate; the centripetal one, from the interval's mean
    rate, off by T^3 (dw x (dw x r)) / 12 = 4.6e-13 m/s here), the same in one chunk as in three."""
    w0, dw = np.radians([5.0, -3.0, 30.0]), np.radians([0.5, 0.2, 2.0])
    dtheta, dvel, f0T = _rigid(w0, dw, 60)
    assert np.abs(dvel - f0T).max() > 1e-6 * T * 9.8                # there is a size effect to remove
    whole = Compensation.nominal(ARMS).compensator(T).apply(_chunk(0, dtheta, dvel))
    c = Compensation.nominal(ARMS).compensator(T)
    parts = [c.apply(_chunk(a, dtheta[a:a + 20], dvel[a:a + 20])) for a in (0, 20, 40)]
    np.testing.assert_array_equal(whole.imu.dvel, np.concatenate([p.imu.dvel for p in parts]))
    # the first two intervals have no past: their tangential term is off (dw T x r, 2e-8 m/s here)
    assert np.abs(whole.imu.dvel[2:] - f0T).max() < 1e-12
    np.testing.assert_array_equal(whole.imu.dtheta, dtheta)


def test_the_identity_changes_nothing():
    """The identity compensation hands the chunk on as it is (the same object)."""
    ch = _chunk(0, np.ones((4, 3)), np.ones((4, 3)))
    assert Compensation.identity().compensator(T).apply(ch) is ch
    assert Compensation.identity().is_identity() and not Compensation.nominal(ARMS).is_identity()


def test_the_size_effect_of_a_steady_turn_is_centripetal():
    """At a steady 30 deg/s about z, no force but the centripetal one, the x accelerometer's
    increment is compensated by w^2 r_x T (within 1e-12 m/s: the spherical gravitation gradient
    the stage takes from this force, 8 mg, is 4e-13 m/s)."""
    w = np.radians(30.0)
    d = np.tile([0.0, 0.0, w * T], (3, 1))
    dv = np.zeros((3, 3))
    dv[:, 0] = -w * w * ARMS[0, 0] * T
    got = Compensation.nominal(ARMS).compensator(T).apply(_chunk(0, d, dv)).imu.dvel
    assert np.abs(got[:, 0]).max() < 1e-12 and np.abs(dv[:, 0]).max() > 1e-5


def test_the_compensation_inverts_the_measurement_model():
    """A unit with every term (matrices, biases, quadratic term, time skew) measured without
    noise, then compensated with the very values: the gyros' increments come back to 1e-16 rad
    and every accelerometer's to the IMU site's force f0 T within 1e-10 m/s (measured 1e-11:
    the quadratic's first-order inverse leaves k2^2 f^3 T, the skew's linear extrapolation the
    curvature of the centripetal force as the rate grows). The first two intervals have no past
    (the skew's first and, from it, the size effect's: 6e-9 m/s here) and are left out."""
    from rotsins_mj import scenario, units
    from rotsins_mj.pipeline import error_models
    sc = scenario.load("static-continuous").updated({
        "errors": {"gyro": {"bias_dph": [0.01, -0.02, 0.005], "arw_dpsh": 0.0, "scale_ppm": 5.0},
                   "accel": {"bias_ug": [30.0, -20.0, 10.0], "vrw_ug_per_sqrthz": 0.0, "quadratic_ug_per_g2": 15.0}},
        "unit": {"seed": 2, "gyro_scale_ppm": 10.0, "gyro_misalignment_arcsec": 10.0, "accel_scale_ppm": 10.0,
                 "accel_misalignment_arcsec": 10.0, "accel_quadratic_ug_per_g2": 10.0, "time_skew_ms": 1.0}})
    s = error_models(sc, 0).sensors
    w0, dw = np.radians([5.0, -3.0, 30.0]), np.radians([0.5, 0.2, 2.0])
    dtheta, dvel, f0T = _rigid(w0, dw, 60)
    gy, _ = s.gyro.apply(0, dtheta)
    ac, _ = s.accel.apply(0, dvel)
    c = Compensation(s.gyro.spec.matrix, s.gyro.bias_fixed, s.accel.spec.matrix, s.accel.bias_fixed,
                     s.accel.spec.quadratic, ARMS, s.unit.time_skew)
    assert s.unit.time_skew > 0 and np.abs(ac - dvel).max() > 1e-5 * T     # the errors are there
    got = c.compensator(T).apply(_chunk(0, gy, ac))
    assert np.abs(got.imu.dtheta - dtheta).max() < 1e-16
    assert np.abs(got.imu.dvel[2:] - f0T).max() < 1e-10
