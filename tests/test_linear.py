"""The linear error model against the nonlinear strapdown, on an exact analytic stream.

A level IMU on a static base at 30 deg, parked or spinning at 6 deg/s about z, with constant gyro
and accelerometer biases of the paper's size and initial errors of 15 arcsec / 1 arcmin, navigated
24 h by the strapdown and predicted by evaluation/linear.py. Budget: the neglected second-order terms are
of the order of the attitude error itself (1e-3 rad) relative; RK4 at 10 s with drivers turning at
6 deg/s leaves < 1e-4: every component's maximum and its error history agree within 0.2 %, the
budget's 0.11 % with 80 % as margin (measured 0.07 %), and the peaks fall at the same time within
10 min (measured: the same minute).
"""

import numpy as np
import pytest

from rotsins_mj import earth, units
from rotsins_mj.studies.synthetic import spin_attitude, spinning_increments
from rotsins_mj.evaluation.linear import propagate
from rotsins_mj.nav.strapdown import NavState, Strapdown
from rotsins_mj.rotations import attitude_error, axis_rot, quat_mul, rotvec_to_quat

LAT, H, T, HOURS = np.deg2rad(30.0), 0.0, 0.005, 24.0
EPS = np.array([0.004, -0.003, 0.002]) * units.DEG_PER_H
NAB = np.array([10.0, -8.0, 5.0]) * units.MICRO_G
PHI0 = np.array([15.0, 15.0, 60.0]) * units.ARCSEC


@pytest.mark.parametrize("rate_dps", [0.0, 6.0])
def test_linear_model_overlays_the_strapdown(rate_dps):
    rate = np.deg2rad(rate_dps)
    lla0 = np.array([LAT, 1.9, H])
    nav = Strapdown(NavState.start(quat_mul(rotvec_to_quat(-PHI0), [1.0, 0, 0, 0]), np.zeros(3), lla0), T)
    step, rows = 200 * 60, []
    r_m, r_n = earth.radii(LAT)
    for i in range(0, int(HOURS * 3600 / T), step):
        dth, dv = spinning_increments(i, step, T, LAT, H, rate)
        o = nav.step(dth + EPS * T, dv + NAB * T, np.full(step, H), np.zeros(step))
        phi = attitude_error(o.q[-1], spin_attitude((i + step) * T, rate))
        rows.append([(i + step) * T, *phi, *o.vel_enu[-1, :2],
                     (o.lla[-1, 0] - LAT) * r_m, (o.lla[-1, 1] - 1.9) * r_n * np.cos(LAT)])
    rows = np.array(rows)
    t = np.arange(0.0, HOURS * 3600 + 1, 10.0)
    C = axis_rot((0.0, 0.0, 1.0), rate * np.arange(0.0, HOURS * 3600 + 1, 5.0))
    lin = propagate(t, C @ EPS, C @ NAB, LAT, H, PHI0)
    k = np.searchsorted(t, rows[:, 0])
    pred = np.column_stack([lin.phi[k], lin.dv[k], lin.dpos[k]])
    for j in range(7):
        got, want = rows[:, 1 + j], pred[:, j]
        np.testing.assert_allclose(np.abs(got).max(), np.abs(want).max(), rtol=0.002)
        assert np.abs(got - want).max() < 0.002 * np.abs(want).max(), (j, np.abs(got - want).max() / np.abs(want).max())
        assert abs(rows[np.argmax(np.abs(got)), 0] - rows[np.argmax(np.abs(want)), 0]) <= 600.0


@pytest.mark.slow
def test_physics_overlays_the_linear_model_and_the_rotation_factor():
    """Physics against the linear model on 24 h (two passes, about 35 min each on a free core): the
    error curves overlay, and the rotation factor. Budget for the overlay: the linear model neglects
    second-order terms (1e-3 relative) and the mount's effect on the integrated frame's specific
    force (the lever arm and the sag are in the physics; measured 0.03 %): every maximum within
    0.2 %, the sum of the two (0.13 %) with half again as margin (measured: every component within
    0.03 %, docs/validation.md), and every peak within one Schuler period (84.4 min: a curve whose
    maxima in two Schuler cycles are nearly equal may peak in either). For the rotation factor: the
    rotating/parked factor of the improved scheme's horizontal position error as the linear model
    predicts within 0.4 %, its two maxima's bounds together (measured 0.02 %), and with the z
    drift alone (plus the initial errors) the rotating error within 10 % of the full one. The paper's conventional scheme (the commanded rotation removed)
    is not among them: its linear model does not hold yet (it leaves out the servo's tracking lag
    between the commanded and the real rotation, which no bias carries)."""
    from rotsins_mj import scenario
    from rotsins_mj.studies.linear_check import COMPONENTS, check, parked

    sc = scenario.load("static-reversal")
    cases = {"rotating": check(sc, progress=False), "parked": check(parked(sc), progress=False)}
    for case in cases.values():
        for res in (case["biases"][name] for name in ("conventional-encoder", "improved")):
            for comp in COMPONENTS:
                r = res[comp]
                assert r["ratio"] == pytest.approx(1.0, abs=0.002), (comp, r)
                assert abs(r["t_peak_nonlinear_h"] - r["t_peak_linear_h"]) <= 84.4 / 60, (comp, r)
    dh = lambda label, v: cases[label][v]["improved"]["d_H"]
    factor = dh("parked", "biases")["max_nonlinear"] / dh("rotating", "biases")["max_nonlinear"]
    predicted = dh("parked", "biases")["max_linear"] / dh("rotating", "biases")["max_linear"]
    assert factor == pytest.approx(predicted, rel=0.004)
    assert dh("rotating", "z-drift")["max_nonlinear"] == pytest.approx(dh("rotating", "biases")["max_nonlinear"], rel=0.10)


def test_error_budget_terms_add_up_to_the_prediction():
    """The model is linear: the terms of the budget, each alone, sum to the prediction with all
    of them (velocity and position exactly, to rounding)."""
    from rotsins_mj import scenario
    from rotsins_mj.evaluation.linear import error_budget, errors_track
    from rotsins_mj.sensors.error_models import EncoderSpec

    sc = scenario.load("static-reversal", hours=6)
    g, a, k = EPS, NAB, np.array([1.2, 1.2, 1.2]) * units.PPM
    parts = error_budget(sc, "improved", g, a, k)
    assert set(parts) == {"initial", "gyro x, y", "gyro z", "accel", "gyro scale"}
    whole = errors_track(sc, "improved", g, a, k, EncoderSpec())
    total = sum(p[:, 4:8] for p in parts.values())
    np.testing.assert_allclose(total, whole[:, 4:8], rtol=0, atol=1e-9 * np.abs(whole[:, 4:8]).max())
    assert np.abs(parts["gyro z"][:, 6:8]).max() > np.abs(parts["gyro x, y"][:, 6:8]).max()   # rotation modulates x, y


@pytest.mark.parametrize("name, scheme", [("swing-sixteen-position", "conventional"), ("static-four-position", "improved")])
def test_the_prediction_in_windows_is_the_whole_grids(monkeypatch, name, scheme):
    """predict steps window by window (memory bounded by the window, not the run): with windows of
    1000 steps the rows are the one window's to the bit, across the swing's and the turntable's
    drivers with their time derivatives (the conventional scheme's dC_ns/dt), a turntable lag, and
    the damping network's filter carried across windows and restarted at each switch (free, then
    horizontal, then azimuth damping)."""
    from rotsins_mj import scenario
    from rotsins_mj.evaluation import linear

    sc = scenario.load(name, hours=1.5).updated({"nav": {"modes": [
        {"from_h": 0.0, "mode": "free"}, {"from_h": 0.5, "mode": "horizontal-damping"},
        {"from_h": 1.0, "mode": "azimuth-damping"}]}})
    lag = lambda t: 1e-5 * np.sin(t / 7.0)[:, None] * np.ones(len(sc.turntable.axes))
    whole = linear.predict(sc, scheme, EPS, NAB, lag=lag)
    monkeypatch.setattr(linear, "WINDOW_STEPS", 1000)
    windows = linear.predict(sc, scheme, EPS, NAB, lag=lag)
    assert len(whole[0].t) > 10_000                            # more than ten windows
    for a, b in zip((whole[0].t, whole[0].phi, whole[0].dv, whole[0].dpos, whole[1]),
                    (windows[0].t, windows[0].phi, windows[0].dv, windows[0].dpos, windows[1])):
        np.testing.assert_array_equal(a, b)


def test_accelerometer_matrix_terms_of_the_budget():
    """The accelerometers' error matrix in the budget: a z accelerometer's scale factor does
    nothing with the height held; an x accelerometer misaligned toward z (it reads g sin 10 arcsec
    = 48.5 micro-g) acts on a parked level table exactly as an x bias of that size (velocity and
    position to rounding); the budget's terms still add up to the prediction with every error on;
    a frame rotation theta is an initial error C_ns theta."""
    from rotsins_mj import scenario
    from rotsins_mj.earth import gravity
    from rotsins_mj.evaluation.linear import error_budget, errors_track
    from rotsins_mj.sensors.error_models import EncoderSpec

    sc = scenario.load("static-reversal", hours=6).updated({"turntable": {"schedule": "parked"}})
    zero, enc = np.zeros(3), EncoderSpec()
    Ma = np.zeros((3, 3))
    Ma[0, 2] = 10.0 * units.ARCSEC
    tilted = errors_track(sc, "improved", zero, zero, zero, enc, phi0=zero, accel_scale=Ma)
    biased = errors_track(sc, "improved", zero, [Ma[0, 2] * gravity(sc.latitude, sc.height), 0, 0], zero, enc, phi0=zero)
    np.testing.assert_allclose(tilted[:, 4:8], biased[:, 4:8], rtol=0, atol=1e-6 * np.abs(biased[:, 4:8]).max())
    assert np.abs(biased[:, 8]).max() > 100.0
    vertical = errors_track(sc, "improved", zero, zero, zero, enc, phi0=zero, accel_scale=[0, 0, 100 * units.PPM])
    assert np.abs(vertical[:, 4:9]).max() < 1e-9
    Ma[1, 1], theta = 10 * units.PPM, np.array([1.0, -2.0, 3.0]) * units.ARCSEC
    parts = error_budget(sc, "improved", EPS, NAB, np.eye(3) * 1e-6, accel_scale=Ma, frame=theta)
    assert {"accel scale", "accel misalignment", "frame"} <= set(parts)
    whole = errors_track(sc, "improved", EPS, NAB, np.eye(3) * 1e-6, enc, phi0=sc.initial_error + theta, accel_scale=Ma)
    total = sum(p[:, 4:8] for p in parts.values())
    np.testing.assert_allclose(total, whole[:, 4:8], rtol=0, atol=1e-9 * np.abs(whole[:, 4:8]).max())


def test_seed_conventional_model_needs_the_turntable_lag():
    """The paper's conventional scheme takes the turntable's rate instability (in the truth, not in
    the encoder) for vehicle rotation: with the realized lag the model holds every scheme's
    integrated frame's maxima within 0.1 % over 15 min (measured 0.022 % at most, the paper's
    conventional scheme's east velocity: the model's neglected second-order terms; the run is
    deterministic, and the bound lets them grow fivefold); the encoder's error alone misses the
    heading by more than 10 % (measured 46 %). The other two schemes do not see the lag."""
    from rotsins_mj import scenario
    from rotsins_mj.evaluation.linear import predict
    from rotsins_mj.studies.linear_check import TURNTABLE_CASES, TURNTABLE_OFF, compare, run

    sc = scenario.load("static-reversal", hours=0.25)
    enc, rate = TURNTABLE_CASES["rate instability"]
    case = sc.updated({"errors": {"encoder": enc, "turntable": {"rate_instability_dps": rate}}})
    hist, models, lag = run(sc, progress=False, scs={"case": case}, off=TURNTABLE_OFF)
    s = models["case"].sensors
    enc = s.encoder
    for name, h in hist["case"].items():
        with_lag = compare(h, predict(case, name, s.gyro.bias_fixed, s.accel.bias_fixed, encoder=enc, lag=lag)[0])
        assert all(r["ratio"] == pytest.approx(1.0, abs=0.001) for r in with_lag.values()), (name, with_lag)
    alone = compare(hist["case"]["conventional"], predict(case, "conventional", s.gyro.bias_fixed, s.accel.bias_fixed,
                                                          encoder=enc)[0])
    assert abs(alone["phi_U"]["ratio"] - 1.0) > 0.10, alone["phi_U"]


@pytest.mark.slow
def test_seed_conventional_model_holds_over_a_day():
    """Issue 19, item 3: over 24 h of static-reversal with its constant biases and initial errors
    (no noise, no scale factors), every maximum of every scheme (integrated frame's attitude,
    velocity, position) within 10 % of the linear model for each turntable case: encoder offset
    60 arcsec, a 60 arcsec harmonic at phase 0 and at 90 deg, a rate instability of 0.0002 deg/s,
    and all together (the figures: scripts/compare_linear.py --turntable-cases)."""
    from rotsins_mj import scenario
    from rotsins_mj.studies.linear_check import turntable_cases

    res = turntable_cases(scenario.load("static-reversal"), progress=False)
    _every_ratio_within(res, 0.10)


@pytest.mark.slow
def test_gyro_matrix_terms_follow_the_model():
    """The gyro triad's error matrix in the physics against the linear model (its M - I driving
    eps = (M - I) w_is), 2 h of static-four-position with its biases and initial errors: the
    rotation axis's scale factor (10 ppm) and the horizontal gyros misaligned toward it (10 arcsec),
    which sense the rotation rate while the turntable turns. Budget as for the biases: every
    maximum of the improved and conventional-encoder schemes within 5 %."""
    from rotsins_mj import scenario
    from rotsins_mj.studies.linear_check import COMPONENTS, GYRO_MATRIX_CASES, gyro_matrix_cases

    res = gyro_matrix_cases(scenario.load("static-four-position", hours=2.0), progress=False)
    for case in GYRO_MATRIX_CASES:
        for name in ("conventional-encoder", "improved"):
            for comp in COMPONENTS:
                assert res[case][name][comp]["ratio"] == pytest.approx(1.0, abs=0.05), (case, name, comp)


@pytest.mark.slow
def test_accel_matrix_terms_follow_the_model():
    """The accelerometer triad's error matrix in the physics against the linear model (its Ka - I
    driving nabla = (Ka - I) f^s), 2 h of static-four-position with its biases and initial errors,
    no noise or scale factors: the horizontal accelerometers misaligned toward z by 10 arcsec
    (they read gravity). Budget as for the gyro matrix: every maximum of the
    improved and conventional-encoder schemes within 5 %."""
    from rotsins_mj import scenario
    from rotsins_mj.studies.linear_check import ACCEL_MATRIX_CASES, COMPONENTS, accel_matrix_cases

    res = accel_matrix_cases(scenario.load("static-four-position", hours=2.0), progress=False)
    for case in ACCEL_MATRIX_CASES:
        for name in ("conventional-encoder", "improved"):
            for comp in COMPONENTS:
                assert res[case][name][comp]["ratio"] == pytest.approx(1.0, abs=0.05), (case, name, comp)


@pytest.mark.slow
def test_the_linear_model_holds_on_the_dual_axis_model():
    """The dual-axis model, static-reversal's site, constant biases and initial errors, both axes
    indexing (studies/dual_axis.toml), 2 h: every scheme's maxima (integrated frame's attitude,
    velocity, position) within 3 % of the linear model in each turntable case of the paper's
    conventional scheme, its axes' encoder offset, harmonics and rate instability (measured:
    0.01 % but for the encoder offset, 1.7 % in the north velocity and position). Budget: the
    model is first order; with the offset of 60 arcsec on both axes the paper's scheme reaches
    18 m/s east and a heading error of 970 arcsec, whose product, 0.08 m/s, is 2.3 % of its 3.7
    m/s north. The model steps at most 2 deg of a turn here (sampled every 10 s, 10 % short)."""
    from rotsins_mj import scenario
    from rotsins_mj.studies import DUAL_AXIS
    from rotsins_mj.studies.linear_check import turntable_cases

    res = turntable_cases(scenario.load("static-reversal", hours=2.0, changes=[DUAL_AXIS]), progress=False)
    _every_ratio_within(res, 0.03)


@pytest.mark.slow
def test_sixteen_positions_beat_four_and_each_follows_its_model():
    """Issue 21's acceptance on the still base, the paper's constant biases (0.004 deg/h, 10 micro-g
    on every axis), no noise, no initial error, 24 h: the dual-axis sixteen positions' maximum
    horizontal position error against the single-axis four positions' (the rotation axis's drift,
    which one axis cannot turn away, is turned on two), and every scheme's maximum within 10 % of
    its linear model (the physics of the two takes about 5 and 15 min).

    Measured: 11.4 m against 2.506 nmi (4641 m), a ratio of 0.00246; every ratio to the linear
    model within 2.3 %. The bound is that ratio plus 5 %: 0.0026. The runs have no noise, so no
    run-to-run spread enters; the one unexplained part of the measured value is the 2.3 % by which
    the sixteen positions' physics exceeds its linear model (the four positions': 0.00 %), put down
    to the mount's sag, which the model leaves out; the margin allows that part to double. A
    zero cannot pass: each maximum is held to its linear model."""
    from rotsins_mj import scenario
    from rotsins_mj.studies.linear_check import paper_biases_case

    res = {name: paper_biases_case(scenario.load(name, alignment_hours=0), progress=False)
           for name in ("static-four-position", "static-sixteen-position")}
    assert res["static-sixteen-position"]["improved"]["d_H"]["max_nonlinear"] < \
        0.0026 * res["static-four-position"]["improved"]["d_H"]["max_nonlinear"]
    for name, r in res.items():
        for scheme in ("improved", "conventional-encoder", "conventional"):
            assert r[scheme]["d_H"]["ratio"] == pytest.approx(1.0, abs=0.10), (name, scheme, r[scheme]["d_H"])


def _every_ratio_within(res, tol):
    """Every case's, scheme's and component's physics-to-model ratio of a turntable_cases result
    within ``tol`` of 1."""
    for case, schemes in res.items():
        if case == "wall_s":
            continue
        for name, comps in schemes.items():
            for comp, r in comps.items():
                assert r["ratio"] == pytest.approx(1.0, abs=tol), (case, name, comp, r)


def test_what_a_compensation_leaves_of_the_errors():
    """residual_errors: the nominal compensation leaves the errors as they are, to the bit; one
    that knows them leaves zero biases and the identity matrix (to rounding); one of 90 % of
    them leaves 10 %, the matrix's part to the first order (Kc^-1 M - I = 0.1 (M - I) + O(dM^2):
    within 1e-3 relative for 1000 ppm)."""
    import dataclasses

    from rotsins_mj import scenario
    from rotsins_mj.evaluation.linear import residual_errors
    from rotsins_mj.pipeline import error_models
    from rotsins_mj.sensors.compensation import Compensation

    sc = scenario.load("static-continuous", hours=0.01).updated(
        {"errors": {"gyro": {"scale_ppm": [100.0, -100.0, 1000.0], "misalignment_arcsec": [30.0, -20, 10, 25, -15, 20]}}})
    models = error_models(sc, 0)
    s, I = models.sensors, np.eye(3)
    nominal = residual_errors(s, models.compensation)
    for got, want in zip(nominal, (s.gyro.bias_fixed, s.accel.bias_fixed, s.gyro.spec.matrix, s.accel.spec.matrix)):
        assert np.array_equal(got, want)

    def known(f):
        return dataclasses.replace(Compensation.identity(), gyro_matrix=I + f * (s.gyro.spec.matrix - I),
                                   gyro_bias=f * s.gyro.bias_fixed, accel_bias=f * s.accel.bias_fixed)
    g, a, M, _ = residual_errors(s, known(1.0))
    assert np.abs(g).max() < 1e-20 and np.abs(a).max() < 1e-18 and np.abs(M - I).max() < 1e-15
    g, a, M, _ = residual_errors(s, known(0.9))
    np.testing.assert_allclose(a, 0.1 * s.accel.bias_fixed, rtol=1e-12)
    np.testing.assert_allclose(M - I, 0.1 * (s.gyro.spec.matrix - I), rtol=2e-3, atol=1e-12)
    np.testing.assert_allclose(g, 0.1 * s.gyro.bias_fixed, rtol=2e-3)
