"""The calibration filter (calibration.filter, its kernel calibration._numba_filter) on a short
synthetic stream, and the frame convention its accelerometer matrix is reported in."""

import numpy as np

from rotsins_mj import earth, units
from rotsins_mj.calibration.filter import STATES, Prior, SystemCalibration, canonical, fields_of, state_of
from rotsins_mj.rotations import skew

LAT, H, T = 30.0 * units.DEG, 0.0, 0.01
SUB = 20                                     # substeps of the increments' midpoint quadrature


def _turns(n_turns=4, rest=60.0, rate=30.0 * units.DEG, quarter=np.pi / 2):
    """alpha(t) (rad) of a still IMU, s_z up, turned about its z: rest, then n quarter turns at
    ``rate`` each followed by ``rest``; returns the sample times' function and the duration."""
    turn = quarter / rate
    duration = rest + n_turns * (turn + rest)

    def alpha(t):
        cycle = turn + rest
        k = np.clip(np.floor((t - rest) / cycle), 0, n_turns - 1)
        into = np.clip(t - rest - k * cycle, 0.0, turn)
        return np.where(t < rest, 0.0, quarter * k + rate * into)
    return alpha, duration


def _increments(alpha, duration):
    """Ideal dtheta, dvel (n, 3) in s of the IMU of C_ns = R_z(alpha(t)) on a still site (the
    midpoint rule on SUB substeps): w_is^s = C_sn w_ie^n + alpha' e_z, f^s = C_sn (0, 0, g)."""
    n = int(round(duration / T))
    t = (np.arange(n * SUB) + 0.5) * (T / SUB)
    a = alpha(t)
    rate = np.diff(alpha(np.arange(n * SUB + 1) * (T / SUB))) / (T / SUB)     # each substep's mean
    c, s = np.cos(a), np.sin(a)
    w_ie, g = earth.omega_ie_n(LAT), earth.gravity(LAT, H)
    w = np.stack([c * w_ie[0] + s * w_ie[1], -s * w_ie[0] + c * w_ie[1], w_ie[2] + rate], -1)
    f = np.tile([0.0, 0.0, g], (len(t), 1))
    return (w * (T / SUB)).reshape(n, SUB, 3).sum(1), (f * (T / SUB)).reshape(n, SUB, 3).sum(1)


def test_recovers_an_accelerometer_bias():
    """A 30 micro-g x bias on an ideal stream of four quarter turns about the vertical z (5 min):
    the filter's residual is within the acceptance's 3 micro-g and 3 of its 1-sigma, and it
    claims nothing it cannot see: every state within 3 sigma of zero but nabla_x."""
    alpha, duration = _turns()
    dtheta, dvel = _increments(alpha, duration)
    bias = np.array([30.0, 0.0, 0.0]) * units.MICRO_G
    dvel = dvel + bias * T
    sigma = np.concatenate([[1e-4, 1e-4, 1e-3], [0.01] * 3, [0.01 * units.DEG_PER_H] * 3,
                            [100.0 * units.MICRO_G] * 3, [30.0 * units.PPM] * 9, [30.0 * units.PPM] * 6,
                            [30.0 * units.MICRO_G / units.G0 ** 2] * 3, [0.01] * 9, [2e-3]])
    f = SystemCalibration([1.0, 0.0, 0.0, 0.0], [LAT, 0.0, H], T, Prior(np.zeros(len(STATES)), sigma),
                          arw=1e-7, vrw=1e-6, vel_noise=1e-5, dth_p=dtheta[0], dv_p=dvel[0])
    f.add(dtheta, dvel, np.zeros(3))
    x, s = f.estimate, f.sigma()
    i = STATES.index("nabla_x")
    assert abs(x[i] - bias[0]) < 3.0 * units.MICRO_G
    assert abs(x[i] - bias[0]) < 3.0 * s[i]
    others = np.abs(np.delete(x, i)) / np.delete(s, i)
    assert others.max() < 3.0, STATES[int(np.argmax(np.abs(x) / s))]
    assert len(f.history().t) == int(duration // 10.0)          # a row every 10 s


def test_a_whole_turn_closure_gives_the_vertical_gyro_scale_factor():
    """A 20 ppm z-gyro scale factor on an ideal stream of one whole turn about the vertical z
    between two rests: the heading it leaves is invisible to the velocity in 2 min, but the
    closure (the attitude back at the same angle: cloned 1 s before the first rest ends, closed 9 s
    into the second) measures it to the acceptance's 1 ppm and within 3 of its 1-sigma."""
    alpha, duration = _turns(n_turns=1, quarter=2 * np.pi)
    dtheta, dvel = _increments(alpha, duration)
    scale = 20.0 * units.PPM
    dtheta[:, 2] *= 1.0 + scale
    sigma = np.concatenate([[1e-4, 1e-4, 1e-3], [0.01] * 3, [1e-4 * units.DEG_PER_H] * 3,
                            [1.0 * units.MICRO_G] * 3, [100.0 * units.PPM] * 9, [1.0 * units.PPM] * 6,
                            [1.0 * units.MICRO_G / units.G0 ** 2] * 3, [1e-4] * 9, [1e-5]])
    events = (np.array([5900, 8100]), np.array([0, 1]), np.zeros((2, 3)))    # 59 s; 81 s, 9 s into the rest
    f = SystemCalibration([1.0, 0.0, 0.0, 0.0], [LAT, 0.0, H], T, Prior(np.zeros(len(STATES)), sigma),
                          arw=1e-7, vrw=1e-6, vel_noise=1e-5, dth_p=dtheta[0], dv_p=dvel[0])
    f.add(dtheta, dvel, np.zeros(3), events=events)
    i = STATES.index("Kg_zz")
    assert abs(f.estimate[i] - scale) < 1.0 * units.PPM
    assert abs(f.estimate[i] - scale) < 3.0 * f.sigma()[i]


def test_canonical_absorbs_a_common_rotation():
    """The convention (calibration.filter): turning both triads by one small rotation leaves the
    canonical pair unchanged to second order, and its three fixed elements are zero."""
    rng = np.random.default_rng(3)
    Kg = np.eye(3) + rng.normal(0.0, 50e-6, (3, 3))
    Ka = np.eye(3) + rng.normal(0.0, 50e-6, (3, 3))
    turn = skew(rng.normal(0.0, 50e-6, 3))
    a, b = canonical(Kg, Ka)
    c, d = canonical(Kg + turn, Ka + turn)
    assert np.abs(a - c).max() < 1e-15 and np.abs(b - d).max() < 1e-15
    assert b[0, 1] == b[0, 2] == b[2, 1] == 0.0


def test_state_and_fields_are_inverse():
    """fields_of(state_of(fields)) gives the fields back (the convention's elements of Ka)."""
    rng = np.random.default_rng(4)
    _, Ka = canonical(np.eye(3), np.eye(3) + rng.normal(0.0, 1e-5, (3, 3)))
    fields = {"gyro_matrix": np.eye(3) + rng.normal(0.0, 1e-5, (3, 3)), "gyro_bias": rng.normal(0.0, 1e-8, 3),
              "accel_matrix": Ka, "accel_bias": rng.normal(0.0, 1e-4, 3),
              "accel_quadratic": rng.normal(0.0, 1e-7, 3), "lever_arms": rng.normal(0.0, 0.03, (3, 3)),
              "time_skew": 1e-3}
    back = fields_of(state_of(fields))
    for k, v in fields.items():
        np.testing.assert_allclose(back[k], v, rtol=0, atol=1e-18)
