"""The navigation schemes on the physical model: closure with ideal data, the mount's deflection,
an encoder that fails, an encoder error.

Bounds: the closure bounds of the core pipeline (0.01 arcsec, 2e-4 m/s, 0.2 m per hour; here
half an hour). The vehicle attitude is compared with the INS case's.
"""

import re

import numpy as np
import pytest
from rotsins_mj import scenario, units
from rotsins_mj.evaluation.nav_error import nav_errors as errors
from rotsins_mj.evaluation.nav_error import position_error
from rotsins_mj.evaluation.track import RunningMax
from rotsins_mj.sim.model import DEFAULT_MODEL
from rotsins_mj.pipeline import error_models, stream
from rotsins_mj.rotations import quat_about_z, quat_mul

SWING = scenario.load("swing-four-position").source


def _scenario(tmp_path, hours, rigid=False, **errors_):
    import tomllib
    tab = tomllib.loads(open(SWING).read())
    tab["duration_h"] = hours
    tab.pop("alignment")                                    # from the truth, no initial error
    tab["nav"] = {"initial_level_arcsec": 0.0, "initial_heading_arcmin": 0.0}
    tab["errors"] = errors_
    if rigid:
        path = tmp_path / "rigid.xml"
        path.write_text(re.sub(r'\s*<joint name="mount_[a-z]+"[^>]*/>', "", DEFAULT_MODEL.read_text()))
        tab["physics"] = {"model": str(path)}
    return scenario.from_dict(tab)


def _run(sc, off="all", seed=0):
    acc = {k: RunningMax() for k in ("conventional", "conventional-encoder", "improved", "improved_imu")}
    mount_tilt = RunningMax()
    for step in stream(sc, error_models(sc, seed, off)):
        tr, outs = step.truth, step.nav
        for name, o in outs.items():
            acc[name].add(errors(o.i0, o.q_nb, o.vel_enu, o.lla, tr, tr.q_nb))
        o = outs["improved"]
        acc["improved_imu"].add(errors(o.i0, o.q_ns, o.vel_enu, o.lla, tr, tr.q_ns))
        # what no scheme can see with a perfect encoder: the IMU's attitude to the case beyond Rz(alpha)
        j = o.i0 - tr.i0
        nominal = quat_mul(tr.q_ns[j:], quat_about_z(-tr.turntable_angle[j:, 0]))
        mount_tilt.add(errors(o.i0, nominal, o.vel_enu, o.lla, tr, tr.q_nb))
    return acc, mount_tilt


def _closes(a, attitude=True):
    if attitude:
        assert np.all(a.att < 0.01 * units.ARCSEC), a.att / units.ARCSEC
    assert np.all(a.vel[:2] < 2e-4), a.vel
    assert a.pos_h < 0.2, a.pos_h


def test_rigid_mount_perfect_encoder_both_schemes_close(tmp_path):
    acc, tilt = _run(_scenario(tmp_path, 0.5, rigid=True))
    _closes(acc["conventional-encoder"])
    _closes(acc["improved"])
    _closes(acc["improved_imu"])
    assert np.all(tilt.att < 1e-12)                   # rigid: the IMU is exactly Rz(alpha) off the case


def test_flexing_mount_reaches_only_the_vehicle_attitude(tmp_path):
    """With the shock absorber active, the IMU's attitude relative to the case is Rz(alpha) times
    the mount's deflection (static sag, and the imbalance tilt that turns with the rotor: tens of
    arcsec). Neither scheme can see it: both vehicle attitudes err by exactly that deflection
    (to 0.01 arcsec), while the IMU attitude, velocity and position still close, in both schemes:
    the conventional scheme on the encoder's angle integrates the frame s Rz(-alpha), which is a
    frame like any other."""
    acc, tilt = _run(_scenario(tmp_path, 0.5))
    assert tilt.att[:2].max() > 20 * units.ARCSEC      # the mount really deflects
    for name in ("conventional-encoder", "improved"):
        np.testing.assert_allclose(acc[name].att, tilt.att, atol=0.01 * units.ARCSEC)
        _closes(acc[name], attitude=False)
    _closes(acc["improved_imu"])


def test_encoder_failure(tmp_path):
    """The encoder stops at 60 s. The improved scheme's position is bit-identical to
    the run without failure and its vehicle attitude is reported unavailable from then on; the
    conventional scheme flags everything invalid (NaN) from the first missing reading and says
    when it stopped."""
    runs = {}
    for fail in (-1.0, 60.0):
        sc = _scenario(tmp_path, 0.03, encoder={"fail_after_s": fail, "harmonics": [{"order": 1, "amplitude_arcsec": 10.0}]})
        outs = [s.nav for s in stream(sc, error_models(sc, 0, ()))]
        runs[fail] = {f"{name}_{k}": np.concatenate([getattr(o[name], k) for o in outs])
                      for name in ("improved", "conventional") for k in ("lla", "q_nb")}
    ok, failed = runs[-1.0], runs[60.0]
    k = 60 * 200
    np.testing.assert_array_equal(failed["improved_lla"], ok["improved_lla"])
    assert np.isfinite(failed["improved_q_nb"][:k]).all() and np.isnan(failed["improved_q_nb"][k:]).all()
    assert np.isfinite(failed["conventional_lla"][:k]).all() and np.isnan(failed["conventional_lla"][k:]).all()
    assert np.isfinite(ok["conventional_lla"]).all()


def test_encoder_error_only_offsets_the_vehicle_attitude():
    """The encoder used throughout (the conventional-encoder scheme, and the improved one): a once-per-revolution encoder
    error of 10 arcsec, 1 arcmin and 10 arcmin, every other error off, on static-reversal. The
    improved scheme's position is bit-identical across the three and its vehicle heading error is
    the encoder error (to 1 %). The conventional-encoder scheme's heading error is the encoder error too,
    and its velocity stays at closure level (< 1e-6 m/s), as its linear model says: resolving with
    a wrong angle and removing that same angle's rotation is exact navigation of another frame,
    s Rz(-alpha_m). (The paper's model predicts a degradation; it appears only when the two angles
    disagree: the paper's conventional scheme, nav/schemes/conventional.py.)"""
    from rotsins_mj.sensors.error_models import TERMS
    base = scenario.load("static-reversal", hours=0.1)
    lla = {}
    for amp in (10.0, 60.0, 600.0):
        tab = {**base.resolved, "nav": {"initial_level_arcsec": 0.0, "initial_heading_arcmin": 0.0}}
        tab["errors"] = {**base.resolved["errors"], "encoder": {"harmonics": [{"order": 1, "amplitude_arcsec": amp}]}}
        sc = scenario.from_dict(tab)
        acc = {k: RunningMax() for k in ("conventional-encoder", "improved")}
        rows = []
        for step in stream(sc, error_models(sc, 0, [t for t in TERMS if t != "encoder.harmonics"])):
            tr, outs = step.truth, step.nav
            for name in acc:
                o = outs[name]
                acc[name].add(errors(o.i0, o.q_nb, o.vel_enu, o.lla, tr, tr.q_nb))
            rows.append(outs["improved"].lla)
        lla[amp] = np.concatenate(rows)
        for name in ("improved", "conventional-encoder"):
            np.testing.assert_allclose(acc[name].att[2], amp * units.ARCSEC, rtol=0.01)
            assert acc[name].vel[:2].max() < 1e-6, (name, amp, acc[name].vel)
    np.testing.assert_array_equal(lla[10.0], lla[60.0])
    np.testing.assert_array_equal(lla[10.0], lla[600.0])


def test_the_encoder_consistent_scheme_equals_the_improved_one_in_velocity_and_position(tmp_path):
    """Every error on, the swing and the mount flexing: the conventional scheme on the encoder's
    angle navigates s Rz(-alpha_m), a frame that differs from the IMU's by a rotation about the
    IMU's own z axis, so its velocity and position are the improved scheme's, but for the
    residual of its third-order resolving of the increments (measured over these 0.1 h: 1.1e-6
    m/s and 13 micrometres, from the turntable's starts and stops under the swing). Bounds: ten
    times that, 1e-5 m/s and 1e-4 m, twenty times below the closure bounds of the core pipeline.
    The paper's conventional scheme, removing the commanded rotation, differs by orders more."""
    sc = scenario.load("swing-four-position", hours=0.1, alignment_hours=0)
    _encoder_consistent(sc)


def _encoder_consistent(sc):
    """Every error on (seed 4): the conventional-encoder scheme's velocity and position within
    1e-5 m/s and 1e-4 m of the improved scheme's, the paper's conventional scheme over 1e-3 m/s
    from it."""
    out = {k: [] for k in ("conventional", "conventional-encoder", "improved")}
    for step in stream(sc, error_models(sc, 4)):
        for k in out:
            out[k].append(np.hstack([step.nav[k].vel_enu, step.nav[k].lla]))
    v = {k: np.concatenate(x) for k, x in out.items()}
    d = v["conventional-encoder"] - v["improved"]
    north, east = position_error(d[:, 3], d[:, 4], v["improved"][:, 3], v["improved"][:, 5])
    assert np.abs(d[:, :2]).max() < 1e-5 and max(np.abs(north).max(), np.abs(east).max()) < 1e-4
    assert np.abs(v["conventional"][:, :2] - v["improved"][:, :2]).max() > 1e-3


def _rotation_axis_heading(turntable, hours=0.1):
    """The improved scheme's IMU heading error (rad, phi_U) at the end of ``hours`` of the still
    table with a 10 ppm scale-factor error on the rotation-axis gyro alone, and the turntable's
    turn over that time (rad)."""
    from rotsins_mj.rotations import attitude_error
    sc = scenario.load("static-reversal", hours=hours).aligned().updated(
        {"turntable": turntable, "errors": {"gyro": {"scale_ppm": [0.0, 0.0, 10.0]}}})
    models = error_models(sc, 0, [t for t in ("gyro.bias", "gyro.arw", "accel.bias", "accel.vrw", "accel.scale",
                                              "encoder.harmonics", "turntable.rate_instability")])
    for step in stream(sc, models, ["improved"]):
        last = step
    o, tr = last.nav["improved"], last.truth
    turned = sc.turntable(np.array([sc.duration]))[0][0, 0] - sc.turntable(np.zeros(1))[0][0, 0]
    return attitude_error(o.q_ns[-1], tr.q_ns[-1])[2], turned


def test_rotation_axis_scale_factor_is_a_heading_drift_that_the_reversal_cancels():
    """Issue 21: a unidirectional rotation (one step of 3600 deg at 6 deg/s, repeated) with a
    10 ppm scale factor on the rotation axis's gyro turns the IMU's estimate by the scale factor
    times the angle turned: |phi_U| = 10e-6 x (6 deg/s x 360 s), 78 arcsec, within 0.1 %
    (measured 0.026 %, of which the Earth rate's coupling over 6 min explains 0.01 %; the run is
    deterministic, and the bound lets the measured value grow fourfold). The reversal turns back: its error
    follows the net angle (within 5 % or 0.1 arcsec; measured 1.15 against 1.12 arcsec at 31 deg),
    bounded by the scale factor times its span (13 arcsec), so it cancels what the spin accumulates."""
    sf = 10e-6
    spin, turned = _rotation_axis_heading({"schedule": "steps", "steps": [{"angle_deg": 3600.0, "rate_dps": 6.0}]})
    assert abs(spin) == pytest.approx(sf * abs(turned), rel=0.001), (spin / units.ARCSEC, turned)
    back, net = _rotation_axis_heading({"schedule": "reversal", "span_deg": 360.0, "rate_dps": 6.0})
    assert abs(abs(back) - sf * abs(net)) <= max(0.05 * sf * abs(net), 0.1 * units.ARCSEC), (back / units.ARCSEC, net)
    assert abs(back) < sf * 2 * np.pi < 0.2 * abs(spin)


def test_on_the_dual_axis_model_the_encoder_consistent_scheme_equals_the_improved_one():
    """The same on the dual-axis model, both axes indexing with 10 s dwells (every axis turned
    within the 72 s), every error on: the conventional scheme on the encoders' angles navigates
    s C_sb(alpha_m), so velocity and position are the improved scheme's but for the residual of
    resolving through the moving chain (measured 8.6e-7 m/s and 5 micrometres: the turntable's
    starts and stops under the swing, as on one axis); bounds those of one axis, 1e-5 m/s and
    1e-4 m. The paper's conventional scheme, removing the commanded rotation of both axes,
    differs by orders more (measured 0.02 m/s)."""
    from rotsins_mj.studies import DUAL_AXIS
    sc = scenario.load("swing-four-position", hours=0.02, alignment_hours=0,
                       changes=[DUAL_AXIS]).with_steps(dwell_before_s=10.0)
    assert sc.turntable.axes == ("z", "x")
    _encoder_consistent(sc)


def _resolved_exactly(axes, T, n=200):
    """A smooth turn of every axis of ``axes`` (angle 0.3 sin(1.1 t + j) + 0.8 (j + 1) t) and a
    smooth rate x'(t) in s: the increments x_k = int x' over each interval (k = -1 .. n - 1), the
    angles at the epochs (n + 2, k), and by 8-node Gauss-Legendre per interval the exact
    int C_bs x' dt and int w_bs^b dt (n, 3) each."""
    from rotsins_mj.rotations import axes_in_s, dcm_bs
    k = len(axes)
    angle = lambda t: np.stack([0.3 * np.sin(1.1 * t + j) + 0.8 * (j + 1) * t for j in range(k)], -1)
    rate = lambda t: np.stack([0.33 * np.cos(1.1 * t + j) + 0.8 * (j + 1) for j in range(k)], -1)
    xdot = lambda t: np.stack([np.sin(0.7 * t), np.cos(0.5 * t), 9.8 + 0.3 * np.sin(0.9 * t)], -1)
    nodes, weights = np.polynomial.legendre.leggauss(8)
    tq = (np.arange(-1, n)[:, None] + 0.5 * (nodes + 1.0)) * T            # (n + 1, 8)
    w = 0.5 * T * weights
    x = np.einsum("q,nqb->nb", w, xdot(tq))
    C = dcm_bs(angle(tq[1:]), axes)
    exact = np.einsum("q,nqab,nqb->na", w, C, xdot(tq[1:]))
    turn = np.einsum("q,nqj,nqab,nqjb->na", w, rate(tq[1:]), C, axes_in_s(angle(tq[1:]), axes))
    return x, angle(np.arange(-1, n + 1) * T), exact, turn


@pytest.mark.parametrize("axes", [("z",), ("z", "x"), ("x", "y", "z")])
def test_resolving_through_the_chain_is_third_order(axes):
    """nav.resolving's expansion about each interval's middle: on a smooth turn of every axis at
    about 1 rad/s with a rate of g, its error per interval (the resolved dvel against the exact
    integral, and the removed rotation dvel - dtheta for equal increments against int w_bs^b)
    falls 16 times when T halves (O(T^4), third order kept; measured 15.9-16.0), within 12 to 20
    times, and is below 2e-6 m/s on the increments of 0.4 m/s of T = 0.04 s (measured 5e-7 and
    6e-7 for two and three axes; a term of second order left out would be 1e-3)."""
    from rotsins_mj.nav.resolving import to_vehicle
    errors = []
    for T in (0.04, 0.02):
        x, angle, exact, turn = _resolved_exactly(axes, T)
        th, dv, ok = to_vehicle(x[1:], x[1:], x[0], x[0], angle, angle, axes)
        assert ok == len(x) - 1
        errors.append((np.abs(dv - exact).max(), np.abs(dv - th - turn).max()))
    (res0, rot0), (res1, rot1) = errors
    assert res0 < 2e-6 and 12.0 < res0 / res1 < 20.0, errors
    if len(axes) == 1:                                     # about one axis the rotation is exact
        assert rot0 < 1e-14, rot0
    else:
        assert rot0 < 2e-6 and 12.0 < rot0 / rot1 < 20.0, errors


def test_the_chain_kernel_reproduces_the_one_axis_fast_path():
    """For the single axis z the conventional schemes take the fast path (bit for bit the
    single-axis scheme's); the kernel of any chain gives the same to rounding (2e-16 relative),
    measured and commanded angles differing."""
    from rotsins_mj.nav.resolving import _to_vehicle_chain, to_vehicle
    rng = np.random.default_rng(0)
    n = 1000
    dtheta, dvel = rng.normal(size=(n, 3)) * 1e-3, rng.normal(size=(n, 3)) * 0.05
    a = np.cumsum(rng.normal(size=(n + 2, 1)) * 1e-3, 0)
    removed = a + 1e-4 * rng.normal(size=a.shape)
    th, dv, ok = to_vehicle(dtheta, dvel, dtheta[0], dvel[0], a, removed, ("z",))
    th_c, dv_c = np.empty((n, 3)), np.empty((n, 3))
    assert _to_vehicle_chain(dtheta, dvel, dtheta[0], dvel[0], a, removed, np.array([2]), False, th_c, dv_c) == ok == n
    np.testing.assert_allclose(th_c, th, rtol=0, atol=2e-16 * np.abs(th).max())
    np.testing.assert_allclose(dv_c, dv, rtol=0, atol=2e-16 * np.abs(dv).max())
