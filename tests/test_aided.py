"""The aided filter (nav.aided) on an exact analytic stream, and on the physics (slow).

Analytic: a level IMU indexing through static-four-position's schedule (0/180/270/90 deg at
9 deg/s, 300 s dwell) on a still base at 30 deg with constant drifts and biases of the paper's
size (studies.synthetic.indexing_increments, at 50 Hz to keep it cheap), started 15 arcsec /
1 arcmin off, aided from the start by the truth's velocity and position with the default noise
(0.05 m/s, 3 m, seed 0), 2 h. The filter assumes the scenario's noise (0.001 deg/sqrt(h),
10 micro-g/sqrt(Hz)) which the stream does not have, so it is conservative: its errors stay
inside its own 3-sigma but for the measurement noise's own tail (a Gaussian's 0.3 %; measured:
the position's 0.3 % of the updates, nothing else beyond 3-sigma, normalized RMS 0.2-1.04); the
bound: at most 1 % of the updates beyond 3-sigma per state and a normalized RMS below 1.5. The
drift estimates converge: the horizontal gyros' and accelerometers' within 3-sigma of the truth,
their 1-sigma below 40 % of the drift (measured 9.3e-4 deg/h at 2 h: 23 % of x's 0.004, 31 % of
y's 0.003; the horizontal drifts are observed through the turntable's indexing) and 10 % of the
bias (measured 0.61 micro-g: 6 % of x's 10, 8 % of y's 8), and falling (at 2 h below half their
value at 30 min; measured 0.45 and 0.47).
"""

from types import SimpleNamespace

import numpy as np
import pytest

from rotsins_mj import scenario, units
from rotsins_mj.evaluation.nav_error import position_error
from rotsins_mj.nav.modes import Feedback, References
from rotsins_mj.nav.strapdown import NavState, Strapdown
from rotsins_mj.rotations import attitude_error, quat_about_z, quat_mul, rotvec_to_quat
from rotsins_mj.studies.synthetic import indexing_increments

LAT, RATE, HOURS, STEP = np.deg2rad(30.0), 50, 2.0, 1000
EPS = np.array([0.004, -0.003, 0.002]) * units.DEG_PER_H
NAB = np.array([10.0, -8.0, 5.0]) * units.MICRO_G
PHI0 = np.array([15.0, 15.0, 60.0]) * units.ARCSEC
LLA0 = np.array([LAT, 1.9, 0.0])


def _aided_run(hours=HOURS, turns=0):
    """Rows (epoch, phi (3), v_E, v_N, p_E, p_N) every STEP intervals and the filter's track; the
    navigation starts ``turns`` whole turns of longitude from the truth (the same point)."""
    sc = scenario.load("static-four-position", hours=hours).updated(
        {"rates": {"imu_hz": RATE}, "nav": {"modes": [{"from_h": 0.0, "mode": "aided"}]}})
    T = 1.0 / RATE
    lla0 = LLA0 + [0.0, 2.0 * np.pi * turns, 0.0]
    nav = Strapdown(NavState.start(quat_mul(rotvec_to_quat(-PHI0), [1.0, 0, 0, 0]), np.zeros(3), lla0), T)
    feedback, refs = Feedback(sc, T), References(sc)
    rows = []
    for i in range(0, int(round(hours * 3600 * RATE)), STEP):
        dth, dv = indexing_increments(i, STEP, T, LAT, 0.0, sc.turntable, EPS, NAB)
        truth = SimpleNamespace(i0=i, vel_enu=np.zeros((STEP + 1, 3)), lla=np.tile(LLA0, (STEP + 1, 1)))
        chunk = SimpleNamespace(ideal=SimpleNamespace(truth=truth), encoder=np.zeros((STEP + 1, 1)))
        o = nav.step(dth, dv, np.zeros(STEP), np.zeros(STEP), feedback.plan(refs.plan(chunk, i, STEP, None, ("z",))))
        alpha = sc.turntable(np.array([(i + STEP) * T]))[0][:, 0]
        north, east = position_error(o.lla[-1, 0] - LAT, o.lla[-1, 1] - LLA0[1], LAT, 0.0)
        rows.append([i + STEP, *attitude_error(o.q[-1], quat_about_z(alpha)[0]), *o.vel_enu[-1, :2], east, north])
    return np.array(rows), feedback.aided.track()


@pytest.fixture(scope="module")
def run():
    return _aided_run()


def test_errors_stay_within_the_filters_three_sigma(run):
    rows, track = run
    k = np.searchsorted(track[:, 0], rows[:, 0])
    assert np.array_equal(track[k, 0], rows[:, 0])            # an update at every row's epoch
    z = rows[:, 1:8] / track[k, 7:14]
    assert np.all((np.abs(z) > 3).mean(0) <= 0.01), (np.abs(z) > 3).mean(0)
    assert np.all(np.sqrt((z * z).mean(0)) < 1.5), np.sqrt((z * z).mean(0))


def test_a_fix_across_the_date_line_is_a_small_difference():
    """The navigation's longitude integrates on past 180 deg where the truth's and the fixes' wrap
    (earth.geodetic_of): started a whole turn of longitude from the truth, the filter runs over
    6 min as it does from the same number, to the rounding of a longitude near 8 rad against one
    near 2 (ulp 1.8e-15 rad against 4.4e-16: 1e-8 m a step; over 15 min measured 4e-11 rad,
    1.4e-9 m/s, 2.5e-7 m; the bounds 10 x that). Unwrapped, the east innovation at the first fix is
    2 pi (R_N + h) cos L = 3.5e7 m."""
    same, (turned, _) = _aided_run(0.1)[0], _aided_run(0.1, turns=1)
    np.testing.assert_allclose(turned[:, 1:4], same[:, 1:4], rtol=0, atol=5e-10)
    np.testing.assert_allclose(turned[:, 4:6], same[:, 4:6], rtol=0, atol=2e-8)
    np.testing.assert_allclose(turned[:, 6:8], same[:, 6:8], rtol=0, atol=3e-6)


def test_drift_and_bias_estimates_converge(run):
    _, track = run
    end, early = track[-1], track[np.searchsorted(track[:, 0], 0.5 * 3600 * RATE)]
    gyro, accel, s_gyro, s_accel = end[1:4], end[4:7], end[14:17], end[17:20]
    for i in range(2):                                   # the horizontal axes
        assert abs(gyro[i] - EPS[i]) < 3 * s_gyro[i], (i, gyro / units.DEG_PER_H, s_gyro / units.DEG_PER_H)
        assert s_gyro[i] < 0.40 * abs(EPS[i]) and s_gyro[i] < 0.5 * early[14 + i]
        assert abs(accel[i] - NAB[i]) < 3 * s_accel[i], (i, accel / units.MICRO_G, s_accel / units.MICRO_G)
        assert s_accel[i] < 0.10 * abs(NAB[i]) and s_accel[i] < 0.5 * early[17 + i]


@pytest.mark.slow
def test_physics_aided_filter_is_consistent_and_finds_the_drifts():
    """static-four-position with the paper's drifts, biases and noise (scale factors off: the
    filter does not model them), 15 arcsec / 1 arcmin off at the start, 2 h aided by the truth's
    velocity and position with the default noise, the improved scheme (one physics pass, about
    100 s on a shared machine). Measured: at most 0.15 % of the updates beyond 3-sigma per state,
    normalized RMS 0.65-1.04; at 2 h the drifts 0.0034, 0.0034, 0.0086 deg/h (true 0.004 each,
    1-sigma 0.00093, 0.00093, 0.005) and the horizontal biases 10.6, 9.7 micro-g (true 10,
    1-sigma 0.61). Bounds as the analytic stream's: 1 % beyond 3-sigma, RMS below 1.5, every
    observed estimate within 3-sigma, the horizontal drifts' 1-sigma below 30 % of the drift."""
    from rotsins_mj.studies.aided_check import check

    r = check(scenario.load("static-four-position", hours=2.0))
    assert np.all(r["over_3"] <= 0.01) and np.all(r["rms"] < 1.5), (r["over_3"], r["rms"])
    for name, axes in (("gyro", 3), ("accel", 2)):             # the z accelerometer: the vertical is held
        est, true, sigma = r[name]
        assert np.all(np.abs(est - true)[:axes] < 3 * sigma[:axes]), (name, est, true, sigma)
    assert np.all(r["gyro"][2][:2] < 0.30 * np.abs(r["gyro"][1][:2]))


def test_gnss_aided_on_the_voyage_keeps_the_position_within_the_fixes_noise():
    """voyage-four-position sailing from the mooring (no alignment: the [nav] initial errors),
    0.1 h aided by its own GNSS (1 Hz; 2 m white and 1 m slow horizontal, 2.24 m 1-sigma), the
    improved scheme, the physics. The filter follows the fixes: its horizontal position error
    within 3-sigma of theirs (6.7 m; measured 2.6 m). With the fixes' variance taken for radians
    and scaled by the Earth's radius (a bug: 4e13 times too large) the filter ignored them: 55 m
    here, 440 m after 27 min."""
    from rotsins_mj.studies.voyage import navigate

    sc = scenario.load("voyage-four-position", hours=0.1, alignment_hours=0)
    nav, *_ = navigate(sc, modes={"aided": [{"from_h": 0.0, "mode": "aided", "reference": "gnss"}]})
    assert nav["aided"]["pos_m"] < 3 * np.hypot(2.0, 1.0), nav["aided"]


def test_after_a_self_alignment_the_filter_starts_from_its_covariance():
    """voyage-four-position with a 6 min self-alignment moored, then aided by its GNSS from the
    navigation's start: the filter's first stretch starts from the alignment's own 1-sigma of the
    attitude, drift and bias (its first record, one update in, within 2 % of it; the velocity's
    and the position's a fix changes at once), not from the [nav.aided] priors (level 60 arcsec
    against the alignment's 1-2 arcsec)."""
    from rotsins_mj.pipeline import Pipeline, default_navigation, error_models, feed, ideal_chunks

    sc = scenario.load("voyage-four-position", hours=0.01, alignment_hours=0.1).updated(
        {"nav": {"schemes": ["improved"], "modes": [{"from_h": 0.0, "mode": "aided", "reference": "gnss"}]}})
    models, nav = error_models(sc, 0), default_navigation(sc)
    feed(ideal_chunks(sc, models), Pipeline([], models.sensors, nav, models.compensation))
    aligned, first = nav.initialisers["improved"].sigma, nav.feedback["improved"].aided.track()[0, 7:]
    from rotsins_mj.alignment.fine import STATES as FINE_STATES
    from rotsins_mj.nav.aided import ALIGNED, STATES
    assert [STATES[i] for i in ALIGNED] == list(FINE_STATES)          # the hand-over's mapping, by name
    slow = [k for k, name in enumerate(FINE_STATES) if not name.startswith("dv_")]   # a fix moves dv at once
    np.testing.assert_allclose(first[[ALIGNED[k] for k in slow]], aligned[slow], rtol=0.02)
    assert np.all(first[:2] < 0.1 * sc.aided["level_prior_arcsec"] * units.ARCSEC), first[:2] / units.ARCSEC
