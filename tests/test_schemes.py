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
    s Rz(-alpha_m). (The seed's model predicts a degradation; it appears only when the two angles
    disagree: the seed's conventional scheme, nav/schemes/conventional.py.)"""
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
    The seed's conventional scheme, removing the commanded rotation, differs by orders more."""
    sc = scenario.load("swing-four-position", hours=0.1, alignment_hours=0)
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
    times the angle turned: |phi_U| = 10e-6 x (6 deg/s x 360 s), 78 arcsec, within 5 % (the Earth
    rate's coupling over 6 min is 1e-4 of it; measured 0.03 %). The reversal turns back: its error
    follows the net angle (within 5 % or 0.1 arcsec; measured 1.15 against 1.12 arcsec at 31 deg),
    bounded by the scale factor times its span (13 arcsec), so it cancels what the spin accumulates."""
    sf = 10e-6
    spin, turned = _rotation_axis_heading({"scheme": "steps", "steps": [{"angle_deg": 3600.0, "rate_dps": 6.0}]})
    assert abs(spin) == pytest.approx(sf * abs(turned), rel=0.05), (spin / units.ARCSEC, turned)
    back, net = _rotation_axis_heading({"scheme": "reversal", "span_deg": 360.0, "rate_dps": 6.0})
    assert abs(abs(back) - sf * abs(net)) <= max(0.05 * sf * abs(net), 0.1 * units.ARCSEC), (back / units.ARCSEC, net)
    assert abs(back) < sf * 2 * np.pi < 0.2 * abs(spin)
