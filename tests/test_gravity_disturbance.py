"""The gravity disturbance (sim.gravity_disturbance): in the ideal IMU's specific force, in the
linear model as an n-frame accelerometer error, its sign, the statistics of its random field, and
the refusal of a bad [gravity] table."""

import numpy as np
import pytest

from conftest import cli
from rotsins_mj import earth, scenario, units
from rotsins_mj.evaluation.linear import error_budget, errors_track
from rotsins_mj.pipeline import error_models, stream
from rotsins_mj.rotations import quat_to_dcm
from rotsins_mj.sensors.error_models import EncoderSpec
from rotsins_mj.sim import physics
from rotsins_mj.sim.gravity_disturbance import GRID, GravityField, GravitySpec, at_site
from rotsins_mj.sim.ideal_imu import MARGIN, IdealImu
from rotsins_mj.sim.model import open_rig

SITE = {"latitude_deg": 30.0, "longitude_deg": 110.0, "height_m": 0.0}
XI, ETA = 5.0, -3.0                 # arcsec


def _still(hours, **gravity):
    """The still swing table, turntable parked, no sensor error, navigated from the truth."""
    return scenario.from_dict({"name": "still", "duration_h": hours, "site": SITE,
                               "turntable": {"schedule": "parked"}, "gravity": gravity})


def test_the_disturbance_vector_of_a_deflection():
    """delta_g^n = (-g eta, -g xi, -anomaly): the plumb line (up) tilted north by xi and east by
    eta, gravity (down) stronger by the anomaly."""
    sc = _still(0.01, model="constant", xi_arcsec=XI, eta_arcsec=ETA, anomaly_mgal=40.0)
    g = earth.gravity(sc.latitude, 0.0)
    want = [-g * ETA * units.ARCSEC, -g * XI * units.ARCSEC, -40.0 * units.MGAL]
    np.testing.assert_allclose(at_site(sc, 0), want, rtol=1e-15)
    assert not at_site(_still(0.01), 0).any()


def test_the_kernel_subtracts_the_disturbance_from_the_specific_force():
    """The same knots through the ideal IMU with and without a constant disturbance: the
    increments differ by -C_sn delta_g^n T, gyros not at all, and the truth records delta_g^n.
    Budget: the kernel applies delta_g in the world frame w, the truth's n is the level at the
    site, turned from w by the site's horizontal offset over R (5 cm: 8e-9 rad; measured 5.2e-9
    of the largest component), the settled mount moves by 1e-12 rad and the increments' rounding is 1e-17 m/s
    against a difference of 2e-6 m/s: 2e-8 relative, a wrong sign or axis is 1."""
    sc = _still(20.0 / 3600.0, model="constant", xi_arcsec=XI, eta_arcsec=ETA, anomaly_mgal=40.0)
    rig = open_rig(sc)
    y = np.concatenate([b.qpos for b in physics.knots(sc, rig, MARGIN, 4000)])[: sc.n_epochs * sc.substeps + 2 * MARGIN + 1]
    drive = np.zeros((len(y), 1))
    with_dg = IdealImu(sc, rig)._chunk(0, sc.n_epochs, y, drive)
    normal = IdealImu(_still(20.0 / 3600.0), rig)._chunk(0, sc.n_epochs, y, drive)
    T, dg_n = 1.0 / sc.imu_rate, at_site(sc, 0)
    C_sn = np.swapaxes(quat_to_dcm(with_dg.truth.q_ns), -1, -2)
    want = -(C_sn[1:] @ dg_n) * T
    diff = with_dg.imu.dvel - normal.imu.dvel
    assert np.abs(diff - want).max() < 2e-8 * np.abs(want).max()
    assert np.array_equal(with_dg.imu.dtheta, normal.imu.dtheta)
    np.testing.assert_array_equal(with_dg.truth.gravity_disturbance, np.broadcast_to(dg_n, (sc.n_epochs + 1, 3)))
    assert not normal.truth.gravity_disturbance.any()


def _physics_errors(sc):
    """The improved scheme's position error (d_N, d_E, m) against the truth at the end of every
    chunk of the physics run of ``sc`` (no sensor error, from the truth), and those times (s)."""
    models = error_models(sc, 0, "all")
    r_m, r_n = earth.radii(sc.latitude)
    t, d = [], []
    for step in stream(sc, models, schemes=("improved",), threads=2):
        nav, tr = step.nav["improved"].lla[-1], step.truth.lla[-1]
        t.append((step.truth.i0 + len(step.truth) - 1) / sc.imu_rate)
        d.append([(nav[0] - tr[0]) * r_m, (nav[1] - tr[1]) * r_n * np.cos(tr[0])])
    return np.array(t), np.array(d)


def _linear_errors(sc, t):
    """The linear model's (d_N, d_E) at times t for the scenario's disturbance alone."""
    zero = np.zeros(3)
    rows = errors_track(sc, "improved", zero, zero, zero, EncoderSpec(), phi0=zero, gravity_disturbance=at_site(sc, 0))
    return np.column_stack([np.interp(t, rows[:, 0], rows[:, 6 + j]) for j in (0, 1)])


def test_a_constant_deflection_moves_the_position_as_the_linear_model_says():
    """20 min of the still base with xi = 5, eta = -3 arcsec: the position error the linear model
    predicts, (g xi / w_s^2)(1 - cos w_s t) north, 142 m at 20 min, and -85 m east.
    Budget: the linear model leaves out second-order terms (the error angle, 2e-5 rad,
    relative: 3 mm) and the navigation's own closure on ideal data (0.2 m in 1 h growing as t^2,
    tests/test_closure.py: 0.02 m at 20 min): within 0.05 m plus 1e-4 of the prediction
    (measured: 0.9 mm). A wrong sign makes the error the other way: 280 m off."""
    sc = _still(20.0 / 60.0, model="constant", xi_arcsec=XI, eta_arcsec=ETA)
    t, got = _physics_errors(sc)
    want = _linear_errors(sc, t)
    R = np.sqrt(np.prod(earth.radii(sc.latitude)))
    ws = 2 * np.pi / earth.schuler_period(sc.latitude, 0.0)
    assert want[-1, 0] == pytest.approx(R * XI * units.ARCSEC * (1 - np.cos(ws * t[-1])), rel=0.02)
    assert want[-1, 0] > 130.0 and want[-1, 1] < -75.0            # north for xi > 0, west for eta < 0
    assert np.abs(got - want).max() < 0.05 + 1e-4 * np.abs(want).max(), np.abs(got - want).max()


@pytest.mark.slow
def test_a_constant_deflection_over_two_schuler_periods():
    """The acceptance: xi = 5 arcsec, 2 Schuler periods (169 min, about 40 s of physics on two
    free cores): the north position error peaks at 2 R xi = 309 m (less the Earth rate's
    coupling: 307 m) and averages R xi = 154 m, the physics within 10 % of the linear model at
    its peak and over the whole run (measured: 1 mm of 307 m at the peak, 3 mm anywhere; the
    mean 153.9 m)."""
    period = earth.schuler_period(np.deg2rad(30.0), 0.0)
    sc = _still(2 * period / 3600.0, model="constant", xi_arcsec=XI)
    t, got = _physics_errors(sc)
    want = _linear_errors(sc, t)
    R = np.sqrt(np.prod(earth.radii(sc.latitude)))
    assert want[:, 0].max() == pytest.approx(2 * R * XI * units.ARCSEC, rel=0.02)
    assert got[:, 0].mean() == pytest.approx(R * XI * units.ARCSEC, rel=0.10)
    assert got[:, 0].max() == pytest.approx(want[:, 0].max(), rel=0.10)
    assert np.abs(got - want).max() < 0.10 * want[:, 0].max()


def test_the_rotation_does_not_average_a_deflection_out():
    """The linear model of the same deflection on the parked and on the rotating turntable
    (static-four-position, 2 h): the same north position error to 1e-8 of it (an n-frame error
    is not turned by the IMU's rotation; what differs is the model's RK4 step, 10 s against the
    0.22 s of a 2 deg turn: measured 8e-10), and
    the error budget holds it as its term "gravity"."""
    zero = np.zeros(3)
    parked = _still(2.0, model="constant", xi_arcsec=XI)
    turning = scenario.load("static-four-position", hours=2.0).updated({"gravity": {"model": "constant",
                                                                                    "xi_arcsec": XI}})
    dg = at_site(parked, 0)
    d = [errors_track(s, "improved", zero, zero, zero, EncoderSpec(), phi0=zero, gravity_disturbance=dg)
         for s in (parked, turning)]
    assert np.abs(d[0][:, 6]).max() > 250.0
    t = d[0][:, 0]
    np.testing.assert_allclose(np.interp(t, d[1][:, 0], d[1][:, 6]), d[0][:, 6], rtol=0, atol=1e-8 * 300)
    budget = error_budget(parked, "improved", zero, zero, phi0=zero, gravity_disturbance=dg)
    np.testing.assert_array_equal(budget["gravity"], d[0])
    assert "gravity" not in error_budget(parked, "improved", zero, zero, phi0=zero)


def test_the_gauss_markov_field_has_its_sigma_and_correlation_distance():
    """A track of 4000 correlation distances (80,000 km at 20 km), sampled every d / 8 between
    the grid's nodes: each component's standard deviation and its correlation at one correlation
    distance, exp(-1). Tolerances, 4 sigma of the estimates: of a sigma from a record of L = 4000 d,
    sqrt(d / (2 L)) = 1.1 % relative (4.5 %); of the correlation at lag d, Bartlett's variance
    for a first-order process, sqrt(1 / N_eff) about 0.022 (0.09 absolute). The interpolation
    between nodes lowers the variance by under 0.8 %."""
    spec = GravitySpec.from_table({"model": "gauss-markov", "xi_arcsec": 0.0, "eta_arcsec": 0.0, "anomaly_mgal": 0.0,
                                   "sigma_dov_arcsec": 4.5, "sigma_anomaly_mgal": 30.0, "correlation_km": 20.0})
    field = GravityField(spec, seed=7)
    d, L = spec.correlation, 4000 * spec.correlation
    s = np.arange(0.0, L, d / 8) + d / (3 * GRID)          # off the nodes
    c = field.components(np.zeros_like(s), np.zeros_like(s), s)
    sigma = np.array([spec.sigma_dov, spec.sigma_dov, spec.sigma_anomaly])
    np.testing.assert_allclose(c.std(0), sigma, rtol=4 * np.sqrt(d / (2 * L)))
    lag = 8                                                  # samples in one correlation distance
    phi = np.exp(-1.0 / 8)
    n = len(s)
    bartlett = ((1 + phi ** 2) * (1 - phi ** (2 * lag)) / (1 - phi ** 2) - 2 * lag * phi ** (2 * lag)) / n
    x = c - c.mean(0)
    rho = (x[:-lag] * x[lag:]).mean(0) / x.var(0)
    np.testing.assert_allclose(rho, np.exp(-1.0), atol=4 * np.sqrt(bartlett))
    assert np.abs(np.corrcoef(c.T) - np.eye(3)).max() < 0.1        # independent components


def test_the_field_is_a_function_of_the_seed_and_the_distance_alone():
    """The same seed gives the same bytes, in whatever order the distances are asked for; another
    seed another field; a still base sees the field's first node."""
    spec = GravitySpec(model="gauss-markov", sigma_dov=4.5 * units.ARCSEC, sigma_anomaly=30 * units.MGAL,
                       correlation=20e3)
    s = np.linspace(0.0, 500e3, 1001)
    zeros = np.zeros_like(s)
    one = GravityField(spec, 3).vector(zeros, zeros, s)
    other = GravityField(spec, 3)
    other.vector(zeros[:1], zeros[:1], s[-1:])              # the far end first
    assert np.array_equal(other.vector(zeros, zeros, s), one)
    assert not np.allclose(GravityField(spec, 4).vector(zeros, zeros, s), one)
    sc = _still(0.01, model="gauss-markov")
    assert np.array_equal(at_site(sc, 3), GravityField(sc.gravity, 3).vector(sc.latitude, sc.longitude, 0.0)[0])
    assert np.any(at_site(sc, 3) != 0)


@pytest.mark.parametrize("line, says", [('model = "egm2008"', "'gravity.model' = 'egm2008' is not allowed"),
                                        ("xi_arcsec = 500.0", "'gravity.xi_arcsec' = 500.0 is out of range"),
                                        ('model = "gauss-markov"\ncorrelation_km = 0.0', "'gravity.correlation_km'")])
def test_a_bad_gravity_table_is_one_line(tmp_path, line, says):
    p = tmp_path / "bad.toml"
    p.write_text(f'name = "bad"\nduration_h = 0.01\n[site]\nlatitude_deg = 30.0\nlongitude_deg = 110.0\n'
                 f"[gravity]\n{line}\n")
    r = cli("run", p, "--out", tmp_path / "out", "--quiet")
    assert r.returncode == 2 and says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out").exists()
