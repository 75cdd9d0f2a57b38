"""Error models: Allan deviation, scale factor and misalignment, quantization, encoder, turntable
disturbances entering the physics, seeds."""

import allantools
import numpy as np
import pytest
from scipy.optimize import least_squares

from rotsins_mj import scenario, units
from rotsins_mj.sensors.error_models import ACCEL, ENCODER, GYRO, Encoder, EncoderSpec, Triad, TriadSpec
from rotsins_mj.pipeline import error_models, stream
from rotsins_mj.keys import validate

RATE = 10.0          # Hz: the densities do not depend on the sample rate, a long record is cheap at 10 Hz


def _record(spec, hours, seed=11, rate=RATE, x=None):
    """A static synthetic record of one triad's output (rates: per second), ideal input x or zero."""
    T = 1.0 / rate
    triad = Triad(spec, "gyro" if spec is not None else "x", seed, T)
    n = int(hours * 3600 * rate)
    out = []
    for i in range(0, n, 200_000):
        m = min(200_000, n - i)
        y, _ = triad.apply(i, np.zeros((m, 3)) if x is None else np.broadcast_to(x, (m, 3)))
        out.append(y / T)
    return np.concatenate(out)


def _gm_avar_shape(x):
    """Allan variance of a first-order Gauss-Markov process of unit variance, at tau = x * tau_c."""
    return 2.0 / x**2 * (x - 1.5 + 2.0 * np.exp(-x) - 0.5 * np.exp(-2.0 * x))


def test_allan_deviation_recovers_gyro_arw_instability_rrw():
    """Gyros: the three terms sit in separate tau regimes (ARW below 1 s, the
    Gauss-Markov peak at 2 tau_c = 4 s, RRW beyond 30 s) of a 100 h record at 10 Hz, and the Allan
    variance model N^2/tau + sigma^2 h(tau/tau_c) + K^2 tau/3 is fitted for tau <= 1800 s (at least
    200 windows), weighted by allantools' confidence of each point.
    Over 72 realizations (24 seeds x 3 axes) of this very estimator the worst errors were 1.4 %, 1.3 % and 5.1 % (rms 1.0, 0.6 and
    2.2 %): the 10 % tolerance holds by the estimator's spread, not by a lucky seed. (Fitting up
    to a fraction of the record instead leaves the RRW to 20 windows and a 10 % tail.)"""
    N, B, tau_c, K = 0.005, 1.0, 2.0, 10.0         # deg/sqrt(h), deg/h, s, deg/h/sqrt(h)
    spec = TriadSpec.gyro(validate("test", GYRO, {"arw_dpsh": N, "instability_dph": B,
                                                  "instability_tau_s": tau_c, "rrw_dph_per_sqrth": K}))
    hours = 100.0
    y = _record(spec, hours) / units.DEG_PER_H      # deg/h
    for axis in range(3):
        taus, adev, adev_err, _ = allantools.oadev(y[:, axis], rate=RATE, data_type="freq", taus="octave")
        m = taus <= 1800.0
        t, weight = taus[m], adev[m] / adev_err[m]

        def resid(p):
            model = p[0] ** 2 / (t / 3600) + p[1] ** 2 * _gm_avar_shape(t / tau_c) + p[2] ** 2 * (t / 3600) / 3
            return (np.log(model) - np.log(adev[m] ** 2)) * weight

        fit = np.abs(least_squares(resid, [2 * N, 2 * B, 2 * K]).x)
        np.testing.assert_allclose(fit, [N, B, K], rtol=0.10)


def test_allan_deviation_recovers_accel_vrw_and_bias():
    """Accelerometers: the VRW from the -1/2 slope, the bias from the mean (its
    estimation noise VRW / sqrt(record) = 0.03 micro-g is far below 10 %)."""
    vrw, bias = 20.0, [50.0, -30.0, 20.0]                 # micro-g/sqrt(Hz), micro-g
    spec = TriadSpec.accel(validate("test", ACCEL, {"vrw_ug_per_sqrthz": vrw, "bias_ug": bias}))
    y = _record(spec, 100.0) / units.MICRO_G
    np.testing.assert_allclose(y.mean(0), bias, rtol=0.10)
    for axis in range(3):
        taus, adev, _, _ = allantools.oadev(y[:, axis], rate=RATE, data_type="freq", taus="octave")
        m = taus <= 3600
        np.testing.assert_allclose(np.exp(np.mean(np.log(adev[m] * np.sqrt(taus[m])))), vrw, rtol=0.10)


@pytest.mark.parametrize("kind", ["gyro", "accel"])
def test_scale_factor_and_misalignment_are_the_configured_matrix(kind):
    """Scale factor and misalignment: a constant-rate spin about each axis, both ways:
    measured - ideal is the configured (M - I) x plus the asymmetric part k_asym |x|, to 1e-12
    relative."""
    cfg = {"scale_ppm": [120.0, -80.0, 40.0], "scale_asym_ppm": [10.0, -5.0, 3.0],
           "misalignment_arcsec": [20.0, -15.0, 8.0, 30.0, -25.0, 12.0]}
    spec = getattr(TriadSpec, kind)(validate("test", GYRO if kind == "gyro" else ACCEL, cfg))
    ppm, sec = units.PPM, units.ARCSEC
    M = np.array([[1 + 120 * ppm, 20 * sec, -15 * sec],
                  [8 * sec, 1 - 80 * ppm, 30 * sec],
                  [-25 * sec, 12 * sec, 1 + 40 * ppm]])
    np.testing.assert_array_equal(spec.matrix, M)
    triad = Triad(spec, kind, 0, 0.005)
    for axis in range(3):
        for sign in (1.0, -1.0):
            x = np.zeros((100, 3))
            x[:, axis] = sign * 0.01                          # 2 rad/s or 2 m/s^2 at 200 Hz
            y, _ = triad.apply(0, x)
            expect = (M - np.eye(3))[:, axis] * sign * 0.01
            expect[axis] += spec.scale_asym[axis] * 0.01
            np.testing.assert_allclose(y - x, np.broadcast_to(expect, y.shape), rtol=0, atol=1e-12 * 0.01)


def test_quantization_window_sums_within_one_quantum():
    """Quantization, on a real swing-four-position stream: over any window, the sum of quantized
    increments differs from the sum of unquantized ones by less than one quantum (the residual
    is carried), however the stream is chunked."""
    sc = scenario.from_dict({**_SWING, "errors": {"gyro": {"quantum_arcsec": 0.466}, "accel": {"quantum_mmps": 1.0}}})
    models = error_models(sc, seed=3)
    chunks = list(s.chunk for s in stream(sc, models, chunk=777, schemes=()))
    for kind, q in (("dtheta", 0.466 * units.ARCSEC), ("dvel", 1e-3)):
        meas = np.concatenate([getattr(c.imu, kind) for c in chunks])
        ideal = np.concatenate([getattr(c.ideal.imu, kind) for c in chunks])
        np.testing.assert_allclose(np.round(meas / q), meas / q, atol=1e-6)       # whole pulses
        cm = np.concatenate([np.zeros((1, 3)), np.cumsum(meas, 0)])
        ci = np.concatenate([np.zeros((1, 3)), np.cumsum(ideal, 0)])
        rng = np.random.default_rng(0)
        a, b = np.sort(rng.integers(0, len(meas) + 1, size=(2, 5000)), axis=0)
        assert np.abs((cm[b] - cm[a]) - (ci[b] - ci[a])).max() < q


_SWING = {"name": "swing", "duration_h": 0.01, "site": {"latitude_deg": 30.0, "longitude_deg": 110.0},
          "swing": {"roll": [{"amplitude_deg": 6.0, "period_s": 10.0}],
                    "pitch": [{"amplitude_deg": 3.0, "period_s": 7.0}]},
          "turntable": {"schedule": "positions", "rate_dps": 9.0, "dwell_s": 5.0}}


def test_encoder_offset_harmonics_noise_latency():
    """Encoder: on a steady 10 deg/s rotation, a least-squares fit of the encoder error
    recovers the offset and each harmonic's amplitude and phase (to 0.1 arcsec: the white noise
    averages down as 5 / sqrt(n)), the white part's standard deviation within 5 %, and the
    latency as -rate x latency."""
    cfg = validate("test", ENCODER, {"offset_arcsec": 20.0, "noise_arcsec": 5.0, "latency_ms": 2.0,
                                     "harmonics": [{"order": 1, "amplitude_arcsec": 30.0, "phase_deg": 40.0},
                                                   {"order": 2, "amplitude_arcsec": 10.0, "phase_deg": -70.0}]})
    T, rate = 0.005, np.deg2rad(10.0)
    enc = Encoder(EncoderSpec.from_table(cfg), seed=5, period=T)
    n = 720_000
    t = np.arange(n) * T
    true = rate * t
    meas = np.concatenate([enc.read(i, true[i:i + 50_000]) for i in range(0, n, 50_000)])
    err = (meas - true)[10:] / units.ARCSEC
    a = (true - rate * 2e-3)[10:]                                # the angle the harmonics see
    A = np.column_stack([np.ones_like(a), np.sin(a), np.cos(a), np.sin(2 * a), np.cos(2 * a)])
    c, *_ = np.linalg.lstsq(A, err, rcond=None)
    lag = -rate * 2e-3 / units.ARCSEC
    assert abs(c[0] - (20.0 + lag)) < 0.1
    for k, (amp, ph) in enumerate(((30.0, 40.0), (10.0, -70.0))):
        s, co = c[1 + 2 * k], c[2 + 2 * k]                     # amp sin(ka + ph) = amp cos ph sin + amp sin ph cos
        assert abs(np.hypot(s, co) - amp) < 0.1
        assert abs(np.rad2deg(np.arctan2(co, s)) - ph) < 0.5
    np.testing.assert_allclose((err - A @ c).std(), 5.0, rtol=0.05)


def test_encoder_quantization_bits():
    cfg = validate("test", ENCODER, {"bits": 20})
    enc = Encoder(EncoderSpec.from_table(cfg), seed=0, period=0.005)
    true = np.linspace(0.0, 1.0, 10_000)
    meas = enc.read(0, true)
    q = 2 * np.pi / 2**20
    np.testing.assert_allclose(np.round(meas / q), meas / q, atol=1e-6)
    assert np.abs(meas - true).max() <= q / 2 + 1e-15


def test_rate_instability_enters_the_physics():
    """The truth turntable angle carries the drive's rate instability: during the steady rotation
    of a reversal, truth minus the nominal profile follows the commanded perturbation (the servo
    tracks it), and the truth rate deviates by about the configured 1-sigma."""
    sc = scenario.from_dict({"name": "ri", "duration_h": 0.1, "site": {"latitude_deg": 30.0, "longitude_deg": 110.0},
                             "turntable": {"schedule": "reversal", "span_deg": 3600.0, "rate_dps": 6.0},
                             "errors": {"turntable": {"rate_instability_dps": 0.002, "rate_instability_tau_s": 5.0}}})
    chunks = list(s.chunk for s in stream(sc, error_models(sc, seed=1), schemes=()))
    tr = {k: np.concatenate([getattr(c.ideal.truth, k) for c in chunks]) for k in ("turntable_angle", "drive")}
    t = np.arange(len(tr["drive"])) / sc.imu_rate
    steady = (t > 20) & (t < 350)
    nominal, _ = sc.turntable(t)
    dev = (tr["turntable_angle"] - nominal)[steady]
    drive = tr["drive"][steady]
    lag = dev - drive
    assert np.std(drive) > 1e-4                               # about 0.01 deg of angle wander
    assert np.std(lag - lag.mean()) < 0.02 * np.std(drive)
    rate_dev = np.diff(tr["turntable_angle"] - nominal, axis=0)[steady[1:]] * sc.imu_rate
    np.testing.assert_allclose(np.std(rate_dev), np.deg2rad(0.002), rtol=0.3)


def test_axis_wobble_tilts_the_imu():
    """The wobble really tilts the IMU on the rotor: against the same run without it, the IMU
    attitude differs by the configured tilt about the configured rotor-frame axis (to 1 %: the
    mount's sag changes a little with the tilted geometry)."""
    base = {"name": "wob", "duration_h": 0.002, "site": {"latitude_deg": 30.0, "longitude_deg": 110.0},
            "turntable": {"schedule": "parked", "angle_deg": 50.0}}
    runs = []
    for wobble in (0.0, 60.0):
        sc = scenario.from_dict({**base, "errors": {"turntable": {"wobble_arcsec": wobble, "wobble_phase_deg": 30.0}}})
        runs.append(next(s.chunk for s in stream(sc, error_models(sc, seed=0), schemes=())).ideal.truth.q_ns[-1])
    from rotsins_mj.rotations import quat_conj, quat_mul, quat_to_rotvec
    rel = quat_to_rotvec(quat_mul(quat_conj(runs[0]), runs[1])) / units.ARCSEC   # in the IMU frame
    np.testing.assert_allclose(rel, 60.0 * np.array([np.cos(np.deg2rad(30)), np.sin(np.deg2rad(30)), 0.0]), atol=0.6)


def _run_bytes(sc, seed, off=()):
    chunks = list(s.chunk for s in stream(sc, error_models(sc, seed, off), schemes=()))
    return {k: np.concatenate([getattr(c.imu, k) for c in chunks]).tobytes() for k in ("dtheta", "dvel")} | {
        "encoder": np.concatenate([c.encoder for c in chunks]).tobytes()}


def test_same_seed_same_bytes_and_terms_are_independent():
    """Seeds: one seed, identical bytes; another seed, other bytes; switching the
    accelerometer noise off leaves the gyro stream and the encoder bit-identical."""
    sc = scenario.load("swing-four-position", hours=0.003, alignment_hours=0)
    a, b, c = _run_bytes(sc, 42), _run_bytes(sc, 42), _run_bytes(sc, 43)
    assert a == b
    assert a["dtheta"] != c["dtheta"] and a["dvel"] != c["dvel"]
    d = _run_bytes(sc, 42, off=["accel.vrw"])
    assert d["dtheta"] == a["dtheta"] and d["encoder"] == a["encoder"] and d["dvel"] != a["dvel"]


def test_the_unit_seed_changes_only_the_units_draws():
    """A unit drawn with lever arms and a skew: the same unit seed, the same bytes; another unit
    seed moves the accelerometers (the ideal dvel differs) and their errors, and leaves the gyros'
    stream (the run's seed's draws, the physics) bit-identical; the run's seed leaves the unit."""
    sc = scenario.load("swing-four-position", hours=0.003, alignment_hours=0).updated(
        {"unit": {"seed": 5, "lever_arm_mm": 5.0, "time_skew_ms": 1.0}})
    other = sc.updated({"unit": {"seed": 6}})
    a, b, c = _run_bytes(sc, 42), _run_bytes(sc, 42), _run_bytes(other, 42)
    assert a == b
    assert c["dtheta"] == a["dtheta"] and c["encoder"] == a["encoder"] and c["dvel"] != a["dvel"]
    assert error_models(sc, 43).sensors.unit == error_models(sc, 42).sensors.unit


def test_a_sampled_encoder_holds_its_latest_reading():
    """The encoder sampled at 10 Hz from t = 0: at each IMU epoch the schemes get the latest
    sample, the true angle at that sample's time (the spline through the epochs' truth at its
    knots: to 1e-12 rad), constant between samples; a reading at every IMU epoch (rate_hz =
    the IMU rate) is the default's to the bit."""
    base = validate("test", ENCODER, {})
    spec = EncoderSpec.from_table
    t = np.arange(4000) / 200.0
    angle = np.deg2rad(9.0) * t + 0.3 * np.sin(t)              # a rotor that turns, unevenly
    held = Encoder(spec({**base, "rate_hz": 10.0}), 0, 1 / 200).read(0, angle)
    k = np.arange(4000) // 20 * 20                                 # the epoch of each reading's sample
    np.testing.assert_allclose(held, angle[k], rtol=0, atol=1e-12)
    every = Encoder(spec({**base, "rate_hz": 200.0}), 0, 1 / 200).read(0, angle)
    np.testing.assert_array_equal(every, Encoder(spec(base), 0, 1 / 200).read(0, angle))


def test_every_turntable_axis_draws_its_own_errors():
    """On the dual-axis model each axis has its own encoder and drive, of the one [errors.encoder]
    and [errors.turntable] data sheet: the outer axis draws what the single-axis turntable draws
    (the same streams, to the bit), the inner axis other draws (the correlation of the two axes'
    encoder noise, and of their rate noise, below 5 sigma of independent draws: 5 / sqrt(n), and
    of the n / 10 independent samples of a noise correlated over 10 steps) of the same spread
    (within 5 %); a parked axis holds still."""
    from rotsins_mj.chunks import IdealChunk, Increments, Truth
    from rotsins_mj.sensors.error_models import SensorErrors
    from rotsins_mj.sim.disturbances import TurntableDrive
    e = validate("test", ENCODER, {"noise_arcsec": 5.0, "harmonics": [{"order": 1, "amplitude_arcsec": 20.0}]})
    n = 20_000
    angle = np.column_stack([np.linspace(0.0, 6.0, n), np.linspace(1.0, -2.0, n)])
    zero = np.zeros((n, 3))
    truth = Truth(0, zero, zero, zero, zero, angle, np.zeros((n, 6)), np.zeros((n, 2)), ("z", "x"))
    chunk = IdealChunk(Increments(0, zero[1:], zero[1:]), truth)
    errs = {"gyro": validate("t", GYRO, {}), "accel": validate("t", ACCEL, {}), "encoder": e}
    both = SensorErrors(errs, 3, 0.005, ("z", "x")).measure(chunk)
    assert both.encoder.shape == both.realized["encoder/error"].shape == (n, 2)
    one = Encoder(EncoderSpec.from_table(e), 3, 0.005).read(0, angle[:, 0])
    np.testing.assert_array_equal(both.encoder[:, 0], one)
    noise = both.realized["encoder/error"] - 20.0 * units.ARCSEC * np.sin(angle)
    assert abs(np.corrcoef(noise.T)[0, 1]) < 5.0 / np.sqrt(n)
    np.testing.assert_allclose(noise.std(0), 5.0 * units.ARCSEC, rtol=0.05)
    tt = {"rate_instability_dps": 0.01, "rate_instability_tau_s": 0.01, "hold_tau_s": 100.0}   # n / 10 independent
    rate = np.full((n, 2), np.deg2rad(6.0))
    d_both = TurntableDrive(tt, 3, 1000, [rate[0, 0]] * 2, ("z", "x")).perturb(0, rate)
    d_one = TurntableDrive(tt, 3, 1000, [rate[0, 0]], ("z",)).perturb(0, rate[:, :1])
    np.testing.assert_array_equal(d_both[0][:, :1], d_one[0])
    assert np.all(np.std(d_both[1], 0) > 0) and abs(np.corrcoef(d_both[1].T)[0, 1]) < 5.0 / np.sqrt(n / 10)
    parked = TurntableDrive(tt, 3, 1000, [rate[0, 0], 0.0], ("z", "x")).perturb(0, rate * [1, 0])
    assert parked[0][:, 0].any() and not parked[0][:, 1].any() and not parked[1][:, 1].any()


def test_quadratic_term_and_time_skew_are_the_model():
    """The accelerometers' quadratic term and the unit's time skew, on increments of a force
    linear in time (chunked: the skew carries the interval before across calls): the output is
    exactly u + k2 (u / T)^2 T with u the increments shifted by tau into the one before, the
    first interval its own. Rounding only (1e-16 relative)."""
    from rotsins_mj.sensors.error_models import SensorErrors, TRIADS
    from rotsins_mj.sensors.unit import Unit, UnitSheet
    sc = scenario.load("static-continuous")
    resolved = dict(sc.errors, accel=validate("test", ACCEL, {"quadratic_ug_per_g2": [20.0, -10.0, 5.0]}),
                    gyro=validate("test", GYRO, {}))
    unit = Unit.draw(UnitSheet(time_skew=1e-3, accel_quadratic=5 * units.MICRO_G_PER_G2), 4)
    T = 1.0 / sc.imu_rate
    errs = SensorErrors(resolved, 0, T, unit=unit, lever_arms=np.ones((3, 3)))
    x = (np.array([0.1, -0.2, 9.8]) + np.arange(50)[:, None] * np.array([1e-3, 2e-3, -1e-3])) * T
    y = np.concatenate([errs.accel.apply(i, x[i:i + 10])[0] for i in range(0, 50, 10)])
    a = unit.time_skew / T
    u = (1 - a) * x + a * np.concatenate([x[:1], x[:-1]])
    k2 = np.array([20.0, -10.0, 5.0]) * units.MICRO_G_PER_G2 + unit.accel_quadratic
    np.testing.assert_allclose(y, u + k2 * u * u / T, rtol=1e-15, atol=0)
    assert 0 < a < 1 and abs(k2[0] * 9.8 ** 2) > 1e-5                       # both terms are there
    per_run = errs.per_run()
    assert set(per_run) == {f"{t}/{k}" for t in TRIADS for k in ("matrix", "scale_asym", "bias_fixed")} | {
        "accel/quadratic", "accel/lever_arms", "accel/time_skew"}
    np.testing.assert_array_equal(per_run["accel/quadratic"], k2)
    assert per_run["accel/time_skew"] == unit.time_skew


def test_the_units_draws_add_to_the_typed_errors():
    """Kg, Ka = the typed matrix plus the unit's drawn deviation; another unit seed changes only
    the unit's part, the run's seed only the run's draws (turn-on, noise)."""
    sc = scenario.load("static-continuous").updated({"unit": {"gyro_scale_ppm": 10.0, "accel_misalignment_arcsec": 10.0}})
    m = error_models(sc, 1)
    typed = error_models(sc.updated({"unit": {"gyro_scale_ppm": 0.0, "accel_misalignment_arcsec": 0.0}}), 1)
    np.testing.assert_array_equal(m.sensors.gyro.spec.matrix, typed.sensors.gyro.spec.matrix + sc.unit.gyro_matrix)
    np.testing.assert_array_equal(m.sensors.accel.spec.matrix, typed.sensors.accel.spec.matrix + sc.unit.accel_matrix)
    other = error_models(sc.updated({"unit": {"seed": 9}}), 1)
    assert not np.array_equal(other.sensors.gyro.spec.matrix, m.sensors.gyro.spec.matrix)
    np.testing.assert_array_equal(other.sensors.gyro.bias_fixed, m.sensors.gyro.bias_fixed)
    np.testing.assert_array_equal(error_models(sc, 2).sensors.gyro.spec.matrix, m.sensors.gyro.spec.matrix)
