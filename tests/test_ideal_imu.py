"""The ideal IMU against analytic cases: a static base, a constant-rate spin with lever arm, and
independence of the result from the chunking of the stream."""

import tomllib

import numpy as np
import pytest

from rotsins_mj import earth, scenario
from rotsins_mj.sim import physics, spline
from rotsins_mj.sim.ideal_imu import MARGIN, IdealImu
from rotsins_mj.sim.model import DEFAULT_MODEL
from rotsins_mj.sim.model import open_rig
from rotsins_mj.sim.sequential import ideal_stream
from rotsins_mj.rotations import quat_to_dcm

SITE = {"latitude_deg": 30.0, "longitude_deg": 110.0, "height_m": 50.0}


def _collect(sc, chunk=1000):
    chunks = list(ideal_stream(sc, chunk=chunk))
    cat = lambda get: np.concatenate([get(c) for c in chunks])
    imu = {k: cat(lambda c: getattr(c.imu, k)) for k in ("dtheta", "dvel")}
    truth = {k: cat(lambda c: getattr(c.truth, k)) for k in ("q_ns", "lla", "turntable_angle", "vel_enu")}
    return imu, truth


def test_static_base_reads_earth_rate_and_gravity():
    """Static base: swing table and turntable still, mount settled: w = C_sn w_ie^n and
    f = C_sn (0, 0, g) to 1e-8 relative. Budget: a settled mount moves by < 1e-12 m, rounding of
    the increments is 1e-16 relative; 1e-8 leaves room only for a wrong frame, sign or constant."""
    sc = scenario.from_dict({"name": "static", "duration_h": 0.005, "site": SITE,
                             "turntable": {"schedule": "parked", "angle_deg": 37.0}})
    imu, tr = _collect(sc)
    T = 1.0 / sc.imu_rate
    C_sn = np.swapaxes(quat_to_dcm(tr["q_ns"][1:]), -1, -2)
    lat, h = tr["lla"][1:, 0], tr["lla"][1:, 2]
    w_exp = (C_sn @ earth.omega_ie_n(lat)[..., None])[..., 0]
    f_exp = (C_sn @ np.stack([0 * lat, 0 * lat, earth.gravity(lat, h)], -1)[..., None])[..., 0]
    assert np.abs(imu["dtheta"] / T - w_exp).max() < 1e-8 * earth.OMEGA_IE
    assert np.abs(imu["dvel"] / T - f_exp).max() < 1e-8 * earth.gravity(lat[0], h[0])
    # the reading is the gyrocompass one: the horizontal Earth rate points north
    C_ns = quat_to_dcm(tr["q_ns"][1:])
    w_n = (C_ns @ (imu["dtheta"] / T)[..., None])[..., 0]
    np.testing.assert_allclose(w_n.mean(0), [0.0, earth.OMEGA_IE * np.cos(lat[0]), earth.OMEGA_IE * np.sin(lat[0])],
                               atol=1e-8 * earth.OMEGA_IE)


IMU_INERTIAL = '<inertial pos="0.01 0.005 0" mass="6.0"'


def _spin(model_path):
    sc = scenario.from_dict({"name": "spin", "duration_h": 0.05, "site": SITE,
                             "physics": {"model": str(model_path)},
                             "turntable": {"schedule": "reversal", "span_deg": 3600.0, "rate_dps": 6.0,
                                           "accel_dps2": 10.0}})
    imu, tr = _collect(sc)
    T = 1.0 / sc.imu_rate
    sl = slice(60 * sc.imu_rate, 170 * sc.imu_rate)       # steady spin, start transient decayed
    rate = np.diff(tr["turntable_angle"][:, 0])[sl] / T

    def mean_over_interval(vec_n):
        """s-frame components of an n-frame vector field, averaged over each interval (the mean of
        its two ends: the increments are interval integrals, and the s-frame turns by w T)."""
        C_sn = np.swapaxes(quat_to_dcm(tr["q_ns"]), -1, -2)
        v_s = (C_sn @ vec_n[..., None])[..., 0]
        return (0.5 * (v_s[:-1] + v_s[1:]))[sl]

    lat, h = tr["lla"][:, 0], tr["lla"][:, 2]
    w_ie_s = mean_over_interval(earth.omega_ie_n(lat))
    g_s = mean_over_interval(np.stack([0 * lat, 0 * lat, earth.gravity(lat, h)], -1))
    v_s = mean_over_interval(tr["vel_enu"])
    tilt = quat_to_dcm(tr["q_ns"][1:][sl])[:, :2, 2]       # horizontal part of the IMU's z axis in n
    return (rate, imu["dtheta"][sl] / T - w_ie_s, imu["dvel"][sl] / T - g_s - 2.0 * np.cross(w_ie_s, v_s),
            tilt, imu["dtheta"][sl] / T)


def test_constant_rate_spin_with_lever_arm(tmp_path):
    """Turntable spinning at 6 deg/s on a still table, IMU balanced on the rotor axis: the s-frame
    rate is the rotor rate about z plus the Earth rate, and the horizontal specific force of the
    x and y accelerometers is the centripetal -w^2 r of the site's lever arm r = (0.05, 0.02) m
    plus, for each, dw/dt x r_i + w x (w x r_i) of its own arm r_i from the site (the MJCF), w
    the gyros' rate w_is (the Earth rate in it, which turns in s: dw/dt by central differences,
    1e-7 relative), less the gravity gradient over r_i (G about diag(-g/R, -g/R, 2 g/R),
    isotropic in the level: 5e-8 m/s^2 at 3 cm). Budget: the
    mount's sag and its twist under the drive's friction are constant (no rate); the Coriolis term
    2 w_ie x v (8e-7 m/s^2) is removed; what is left is below 1e-10 rad/s and 1e-8 m/s^2."""
    text = DEFAULT_MODEL.read_text()
    assert IMU_INERTIAL in text
    balanced = tmp_path / "balanced.xml"
    balanced.write_text(text.replace(IMU_INERTIAL, '<inertial pos="0 0 0" mass="6.0"'))
    rate, w, f, _, w_is = _spin(balanced)
    np.testing.assert_allclose(rate, np.deg2rad(6.0), rtol=1e-6)
    assert np.abs(w[:, 2] - rate).max() < 1e-10
    assert np.abs(w[:, :2]).max() < 1e-10
    arms = open_rig(scenario.load("static-continuous")).lever_arms
    dw = np.gradient(w_is, 1.0 / 200, axis=0)
    G = np.diag(np.diag(earth.LocalTangent(*(np.deg2rad(SITE[k]) for k in ("latitude_deg", "longitude_deg")),
                                           SITE["height_m"]).gravity_linear()[1]))
    own = np.stack([(np.cross(dw, r) + np.cross(w_is, np.cross(w_is, r)) - G @ r)[:, i] for i, r in enumerate(arms)], -1)
    np.testing.assert_allclose(f[:, :2], -rate[:, None] ** 2 * np.array([0.05, 0.02]) + own[:, :2], atol=1e-8)
    assert np.abs(f[:, 2] - own[:, 2]).max() < 1e-8


def test_rotor_imbalance_cones_the_imu():
    """The shipped IMU block has its centre of mass 1.1 cm off the rotor axis: gravity's moment
    tilts the compliant mount (about 14 arcsec) in a direction turning with the rotor, so the IMU
    cones: the s-frame sees a steady horizontal rate equal to the tilt amplitude times the rotor
    rate. Real physics that the encoder cannot see (the servo-held gimbals give way a little too).
    Checked against the truth attitude: the precessing part of the IMU z axis's tilt over whole
    turns, times the rotor rate, within 1 % (the rate also carries the tilt's small nutation)."""
    rate, w, _, tilt, _ = _spin(DEFAULT_MODEL)
    turns = int(len(rate) * np.deg2rad(6.0) / 200.0 / (2 * np.pi))
    n = int(round(turns * 2 * np.pi / np.deg2rad(6.0) * 200.0))
    precessing = tilt[:n] - tilt[:n].mean(0)
    amplitude = np.sqrt(2.0 * (precessing ** 2).sum(1).mean() / 2.0)
    coning = np.hypot(w[:n, 0], w[:n, 1])
    assert amplitude > 3e-5                               # about 14 arcsec: the effect is there
    np.testing.assert_allclose(coning.mean(), amplitude * np.deg2rad(6.0), rtol=0.01)
    assert coning.std() < 0.05 * coning.mean()


def test_two_accelerometers_differ_by_the_centripetal_term_of_their_offset():
    """The size effect (issue 30): the IMU turning at 30 deg/s on the still table, the shipped
    block's accelerometers against a point IMU's on the same knots: the difference of each
    horizontal accelerometer's specific force is the centripetal term -w^2 r of its offset r from
    the site, within 1 % (the acceptance's bound; what else differs is the gravity gradient on 4
    cm, 1e-7 m/s^2, and the mount's coning rate of 1e-5 rad/s in w^2 r: 1e-4 relative)."""
    sc = scenario.from_dict({"name": "spin30", "duration_h": 20.0 / 3600.0, "site": SITE,
                             "turntable": {"schedule": "steps", "steps": [{"angle_deg": 3600.0, "rate_dps": 30.0,
                                                                            "accel_dps2": 20.0}]}})
    rig = open_rig(sc)
    blocks = list(physics.knots(sc, rig, MARGIN, 4000))
    y = np.concatenate([blk.qpos for blk in blocks])[: sc.n_epochs * sc.substeps + 2 * MARGIN + 1]
    built, point = (IdealImu(sc, rig, lever_arms=arms)._chunk(0, sc.n_epochs, y, np.zeros((len(y), 1))).imu
                    for arms in (rig.lever_arms, np.zeros((3, 3))))
    T, sl = 1.0 / sc.imu_rate, slice(-5 * sc.imu_rate, None)   # the last 5 s: at 30 deg/s since 1.5 s
    w = built.dtheta[sl, 2] / T
    np.testing.assert_allclose(w, np.deg2rad(30.0), rtol=1e-3)
    diff = (built.dvel - point.dvel)[sl] / T
    for i in (0, 1):
        np.testing.assert_allclose(diff[:, i], -w ** 2 * rig.lever_arms[i, i], rtol=0.01)
    assert np.abs(diff[:, 2]).max() < 0.01 * w[0] ** 2 * np.abs(rig.lever_arms[:, :2]).max()


def test_a_model_without_the_accelerometer_sites_is_a_point_imu(tmp_path):
    """The three accel_* sites removed from the MJCF: the rig's lever arms are zero (the ideal
    IMU then gives the site's own force, the kernel skipping the size effect)."""
    import re
    from rotsins_mj.sim.model import load_rig
    text = re.sub(r'\s*<site name="accel_[xyz]"[^>]*/>', "", DEFAULT_MODEL.read_text())
    assert '<site name="accel_x"' not in text
    (tmp_path / "point.xml").write_text(text)
    np.testing.assert_array_equal(load_rig(tmp_path / "point.xml").lever_arms, np.zeros((3, 3)))
    assert np.abs(load_rig().lever_arms).max() > 0.02


@pytest.mark.parametrize("chunk", [333, 4000])
def test_stream_is_independent_of_chunking(chunk):
    """The windowed splines agree with one another to rounding: the chunk size is invisible.
    Budget: the spline solve rounds at eps |q| ~ 2e-16 rad, seen in an increment as about
    eps |q| T / dt ~ 1e-15 rad (1e-13 m/s for the velocity increments)."""
    sc = scenario.load("swing-four-position", hours=0.01, alignment_hours=0)
    ref, _ = _collect(sc, chunk=1000)
    got, _ = _collect(sc, chunk=chunk)
    np.testing.assert_allclose(got["dtheta"], ref["dtheta"], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got["dvel"], ref["dvel"], rtol=0, atol=1e-13)


def _gauss_legendre_nodes(ideal, y, pieces):
    """The composite rule's nodes on the spline of knots ``y``: 2-node Gauss-Legendre on each of
    ``pieces`` parts of every physics step. Returns (k, u, g, R, p, v, a, w, al): each node's step
    k and offset u (s) in it, the nodes' offsets g in a step, and the site's motion there
    (kinematics' chain.motion)."""
    dt, M = ideal.dt, MARGIN
    m = spline.second_derivatives(y, dt)
    k = np.arange(M, len(y) - M - 1)
    g = (np.arange(pieces)[:, None] + 0.5 * (1.0 + np.array([-1.0, 1.0]) / np.sqrt(3.0))).ravel() / pieces * dt
    u = np.tile(g, len(k))[:, None]
    k = np.repeat(k, len(g))
    dm = (m[k + 1] - m[k]) / dt
    b = (y[k + 1] - y[k]) / dt - dt * (2.0 * m[k] + m[k + 1]) / 6.0
    q, qd, qdd = y[k] + u * (b + u * (m[k] / 2 + u * dm / 6)), b + u * (m[k] + u * dm / 2), m[k] + u * dm
    return (k, u, g, *ideal.chain.motion(q, qd, qdd)[:6])


def _composite_gauss_legendre(ideal, y, pieces=4):
    """Increments by 2-node Gauss-Legendre on each of ``pieces`` parts of every physics step (its
    error is pieces^4 times smaller than one 2-node rule's, exact for the spline's cubics): the
    reference, written in numpy on the same spline and kinematics."""
    dt, sub, M = ideal.dt, ideal.sub, MARGIN
    k, u, g, R, p, v, a, w, al = _gauss_legendre_nodes(ideal, y, pieces)
    tangent = earth.LocalTangent(ideal.sc.latitude, ideal.sc.longitude, ideal.sc.height)   # the still base's world
    W = tangent.omega_ie_w
    g0, G = tangent.gravity_linear()
    f = a + 2.0 * np.cross(W, v) - g0 - p @ G.T
    per_step = lambda x: np.einsum("nji,nj->ni", R, x).reshape(-1, len(g) * sub, 3).sum(1) * dt / len(g)
    o, dw = w + W, al - np.cross(w, W)                  # w_is and its derivative, in w
    dvel = np.empty((len(k) // len(g) // sub, 3))
    for i, r_s in enumerate(ideal.arms):                # each accelerometer at its own point
        r = R @ r_s
        dvel[:, i] = per_step(f + np.cross(dw, r) + np.cross(o, np.cross(o, r)) - r @ G.T)[:, i]
    return per_step(o), dvel


def test_quadrature_against_composite_gauss_legendre():
    """The kernel's midpoint rule with its end correction against a 4 x 2-node Gauss-Legendre
    reference on the same spline, over the swing and a turntable turn (the largest rate
    derivatives). Budget: dtheta is exact to O(h^4) (7 h^4/5760 |w'''| ~ 1e-15 |w'''|), so within
    1e-15 rad of the reference per interval; dvel keeps the midpoint's h^2 error (h^2/24 times the
    jump of the force's derivative), which does not accumulate: it may take 1/200 of the closure's
    2e-4 m/s (1e-6 m/s) in sum and a tenth of that per interval."""
    table = tomllib.loads(open(scenario.load("swing-four-position").source).read())
    table["duration_h"] = 0.008
    table.pop("alignment")
    table["turntable"]["dwell_s"] = 5.0                      # 90 deg turns from t = 5 s
    sc = scenario.from_dict(table)
    rig = open_rig(sc)
    ideal = IdealImu(sc, rig)
    blocks = list(physics.knots(sc, rig, MARGIN, 4000))
    y = np.concatenate([blk.qpos for blk in blocks])
    n = sc.n_epochs
    y = y[: n * sc.substeps + 2 * MARGIN + 1]
    got = ideal._chunk(0, n, y, np.zeros(len(y))).imu
    dtheta, dvel = _composite_gauss_legendre(ideal, y)
    assert np.abs(got.dtheta - dtheta).max() < 1e-15
    assert np.abs(got.dvel - dvel).max() < 1e-7
    assert np.abs(np.cumsum(got.dvel - dvel, 0)).max() < 1e-6


def _deck_gauss_legendre(ideal, y, i0, pieces=4):
    """The composite Gauss-Legendre reference on the moving base: the site's motion in the deck
    frame composed with the deck's (route.deck_motion at every node), written in numpy from the
    module docstring's formulas: w_is = w_ds + w_id, f = f0 + a + 2 w_id x v + al_id x p +
    w_id x (w_id x p) - Gamma p, each accelerometer at its own point; y's knots from epoch i0's
    less MARGIN."""
    from rotsins_mj.sim.ideal_imu import gravitation_gradient
    from rotsins_mj.sim.route import deck_motion
    dt, sub, M = ideal.dt, ideal.sub, MARGIN
    k, u, g, R, p, v, a, w, al = _gauss_legendre_nodes(ideal, y, pieces)
    deck = deck_motion(ideal.track, (i0 * sub + k - M) * dt + u[:, 0])
    W, L = deck.w_id, deck.al_id
    n_epochs = (len(y) - 2 * M - 1) // sub
    lat_mid = deck_motion(ideal.track, np.array([(i0 + n_epochs // 2) * sub * dt])).lat[0]
    Gn = gravitation_gradient(float(lat_mid), ideal.track.height)
    c, s = deck.cos_psi[:, None, None], deck.sin_psi[:, None, None]
    C_dn = np.zeros((len(c), 3, 3))
    C_dn[:, :2, :2] = np.concatenate([np.concatenate([c, -s], 2), np.concatenate([s, c], 2)], 1)
    C_dn[:, 2, 2] = 1.0
    Gamma = C_dn @ Gn @ np.transpose(C_dn, (0, 2, 1))
    grav = lambda x: np.einsum("nij,nj->ni", Gamma, x)
    f = deck.f0 + a + 2.0 * np.cross(W, v) + np.cross(L, p) + np.cross(W, np.cross(W, p)) - grav(p)
    per_step = lambda x: np.einsum("nji,nj->ni", R, x).reshape(-1, len(g) * sub, 3).sum(1) * dt / len(g)
    o, dw = w + W, al + L - np.cross(w, W)
    dvel = np.empty((len(k) // len(g) // sub, 3))
    for i, r_s in enumerate(ideal.arms):
        r = np.einsum("nij,j->ni", R, r_s)
        dvel[:, i] = per_step(f + np.cross(dw, r) + np.cross(o, np.cross(o, r)) - grav(r))[:, i]
    return per_step(o), dvel


def test_quadrature_on_the_moving_base_against_composite_gauss_legendre():
    """The kernel on a route (studies.VOYAGE, 40 s in its first turn and speed change: the deck's
    rate, its derivative and the ship's acceleration changing within the intervals) against the
    composite Gauss-Legendre reference of the composed motion: the bounds of the still base's
    check (dtheta exact to O(h^4): 1e-15 rad; dvel the midpoint's h^2 error, 1e-7 m/s per
    interval, 1e-6 in sum; measured 3e-19 rad, 1e-10 m/s, 6e-8 m/s). A term of the composition
    the kernel drops or signs wrong (the deck's al_id x p, 1e-4 m/s^2 at 1 deg/s^2 and 6 m; its
    rate in the end correction) fails it."""
    from rotsins_mj.studies import VOYAGE
    sc = scenario.load("swing-four-position", hours=120 / 3600, alignment_hours=0, changes=[VOYAGE])
    rig = open_rig(sc)
    ideal = IdealImu(sc, rig)
    start = 80 * sc.imu_rate                                  # 80 s: the turn begins
    sub = sc.substeps
    blocks = list(physics.knots(sc, rig, MARGIN, 4000, start=start * sub))
    y = np.concatenate([blk.qpos for blk in blocks])
    k0 = blocks[0].k0
    n = sc.n_epochs - start
    lo = start * sub - MARGIN - k0
    y = y[lo: lo + n * sub + 2 * MARGIN + 1]
    got = ideal._chunk(start, n, y, np.zeros((len(y), 1))).imu
    dtheta, dvel = _deck_gauss_legendre(ideal, y, start)
    assert np.abs(got.dtheta - dtheta).max() < 1e-15
    assert np.abs(got.dvel - dvel).max() < 1e-7
    assert np.abs(np.cumsum(got.dvel - dvel, 0)).max() < 1e-6
