"""The compensation stage (sensors.compensation): the inverse of the measurement model."""

import numpy as np

from rotsins_mj.chunks import Increments, MeasuredChunk
from rotsins_mj.sensors.compensation import Compensation, size_effect
from rotsins_mj.sim.model import load_rig

T = 0.005
ARMS = load_rig().lever_arms


def _rigid(w0, dw, n, f0=(0.1, -0.2, 9.8)):
    """Increments of a block whose rate is w0 + dw t (rad/s, linear in t, s-frame), its IMU
    site's specific force f0 constant: dtheta (n, 3) exact, dvel (n, 3) of each accelerometer at
    ARMS, by 4-point Gauss-Legendre per interval of f0 + dw x r + w x (w x r) (a quadratic in t:
    exact)."""
    x, wt = np.polynomial.legendre.leggauss(4)
    dtheta, dvel = np.zeros((n, 3)), np.zeros((n, 3))
    for k in range(n):
        t = (k + 0.5 + 0.5 * x) * T
        for tj, g in zip(t, wt * 0.5 * T):
            w = np.asarray(w0) + np.asarray(dw) * tj
            dtheta[k] += g * w
            for i in range(3):
                dvel[k, i] += g * (np.asarray(f0) + np.cross(dw, ARMS[i]) + np.cross(w, np.cross(w, ARMS[i])))[i]
    return dtheta, dvel, np.asarray(f0) * T


def _chunk(i0, dtheta, dvel):
    return MeasuredChunk(None, Increments(i0, dtheta, dvel), None, {})


def test_the_nominal_compensation_removes_the_size_effect_in_chunks():
    """A block turning at 30 deg/s about a tilted axis, speeding up at 2 deg/s^2: after the
    nominal compensation every accelerometer gives the IMU site's force f0 T within 1e-12 m/s
    (the tangential term exact for a linear rate; the centripetal one, from the interval's mean
    rate, off by T^3 (dw x (dw x r)) / 12 = 4.6e-13 m/s here), the same in one chunk as in three."""
    w0, dw = np.radians([5.0, -3.0, 30.0]), np.radians([0.5, 0.2, 2.0])
    dtheta, dvel, f0T = _rigid(w0, dw, 60)
    assert np.abs(dvel - f0T).max() > 1e-6 * T * 9.8                # there is a size effect to remove
    whole = Compensation.nominal(ARMS).compensator(T).apply(_chunk(0, dtheta, dvel))
    c = Compensation.nominal(ARMS).compensator(T)
    parts = [c.apply(_chunk(a, dtheta[a:a + 20], dvel[a:a + 20])) for a in (0, 20, 40)]
    np.testing.assert_array_equal(whole.imu.dvel, np.concatenate([p.imu.dvel for p in parts]))
    # the first interval has no past: its tangential term is missing (dw T x r, 2e-8 m/s here)
    assert np.abs(whole.imu.dvel[1:] - f0T).max() < 1e-12
    np.testing.assert_array_equal(whole.imu.dtheta, dtheta)


def test_the_identity_changes_nothing():
    """The identity compensation hands the chunk on as it is (the same object)."""
    ch = _chunk(0, np.ones((4, 3)), np.ones((4, 3)))
    assert Compensation.identity().compensator(T).apply(ch) is ch
    assert Compensation.identity().is_identity() and not Compensation.nominal(ARMS).is_identity()


def test_the_size_effect_of_a_steady_turn_is_centripetal():
    """At a steady 30 deg/s about z the x accelerometer's extra increment is -w^2 r_x T."""
    w = np.radians(30.0)
    d = np.tile([0.0, 0.0, w * T], (3, 1))
    np.testing.assert_allclose(size_effect(d, d, ARMS, T)[:, 0], -w * w * ARMS[0, 0] * T, rtol=1e-14)
