"""Closure of the core pipeline: the strapdown fed with the ideal increments of
swing-four-position (mount active, 200 Hz) reproduces the truth, on the still base and along a
route (the moving base), where pyins, an independent strapdown, checks it as well.

Bounds, from the precision budget (docs/validation.md): attitude 0.01 arcsec, a twentieth of
the 0.2 arcsec tilt at which the chain's own inconsistency would equal a 1e-6 g accelerometer
error; velocity 2e-4 m/s and position 0.2 m over 1 h (0.02 arcsec, 2e-4 m/s, 0.5 m over 24 h),
two orders below the navigation errors the paper studies (0.6 m/s, 1 nmi). The measured closure
is far inside them (docs/validation.md): a failure here is a frame, sign, timing or constant
that is wrong.
"""

import numpy as np
import pytest

from rotsins_mj import earth, scenario, units
from rotsins_mj.chunks import CHUNK_EPOCHS
from rotsins_mj.rotations import quat_to_dcm
from rotsins_mj.sim import physics
from rotsins_mj.sim.ideal_imu import MARGIN, IdealImu
from rotsins_mj.sim.model import open_rig
from rotsins_mj.studies.closure import run_closure
from rotsins_mj.studies import DUAL_AXIS, VOYAGE


def test_closure_six_minutes():
    """The still base over 0.1 h (the turntable's first turn and the swing): the 1 h bounds scaled
    by the error budget's growth as the dual-axis and voyage closures' (attitude and velocity
    linear, position quadratic): 0.001 arcsec, 2e-5 m/s, 2 mm. Measured: 1.3e-5 arcsec,
    1.1e-6 m/s, 0.03 mm. The hour is a slow test."""
    acc = run_closure(scenario.load("swing-four-position", hours=0.1, alignment_hours=0))
    assert np.all(acc.att < 1e-3 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-5), acc.vel
    assert acc.pos_h < 2e-3, acc.pos_h


@pytest.mark.slow          # 1 h of physics: 13-17 s of the default suite's 300 s
def test_closure_one_hour():
    acc = run_closure(scenario.load("swing-four-position", hours=1.0, alignment_hours=0))
    assert np.all(acc.att < 0.01 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-4), acc.vel
    assert acc.pos_h < 0.2, acc.pos_h


@pytest.mark.slow
def test_closure_24_hours_bounded():
    acc = run_closure(scenario.load("swing-four-position", hours=24.0, alignment_hours=0))
    assert np.all(acc.att < 0.02 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-4), acc.vel
    assert acc.pos_h < 0.5, acc.pos_h
    # no secular growth: the last 6 h are no worse than twice the worst of the first 18 h
    s = acc.series()
    late = s[:, 0] >= 18 * 3600 * 200
    pos = np.hypot(s[:, 7], s[:, 8])
    assert pos[late].max() < 2.0 * max(pos[~late].max(), 0.01)


def _dual_axis_closure(hours, dwell_s):
    """The closure on the dual-axis model under the swing of swing-four-position, its turntable
    indexing both axes (studies/dual_axis.toml), the improved scheme on the ideal increments."""
    sc = scenario.load("swing-four-position", hours=hours, alignment_hours=0,
                       changes=[DUAL_AXIS]).with_steps(dwell_before_s=dwell_s)
    turned = np.ptp(sc.turntable(np.linspace(0.0, sc.duration, 2001))[0], axis=0)
    assert np.all(turned > 0.99 * np.pi), turned                # each axis turns through 180 deg
    return run_closure(sc)


def test_dual_axis_closure_six_minutes():
    """The dual-axis model, both axes indexing with 30 s dwells (each turned through 180 deg and
    back within the 6 min), the swing on: the 1 h bounds scaled to 0.1 h by the error budget's
    growth (attitude and velocity linear, position quadratic, as the format's own closure test
    scales them): 0.001 arcsec, 2e-5 m/s, 2 mm. Measured: 2.1e-5 arcsec, 2.1e-6 m/s, 0.2 mm; a
    wrong inner axis, sign or chain order turns the IMU by degrees."""
    acc = _dual_axis_closure(0.1, 30.0)
    assert np.all(acc.att < 1e-3 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-5), acc.vel
    assert acc.pos_h < 2e-3, acc.pos_h


@pytest.mark.slow
def test_dual_axis_closure_one_hour():
    """Issue 21's acceptance of the dual-axis model: 1 h of the swing with both axes indexing
    (300 s dwells), the core pipeline's 1 h bounds: 0.01 arcsec, 2e-4 m/s, 0.2 m (measured
    3.1e-5 arcsec, 1.6e-6 m/s, 0.56 mm)."""
    acc = _dual_axis_closure(1.0, 300.0)
    assert np.all(acc.att < 0.01 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-4), acc.vel
    assert acc.pos_h < 0.2, acc.pos_h


def _voyage(hours):
    """swing-four-position on studies.VOYAGE's route from rest at t = 0: turns at 1 deg/s and
    speed changes at 0.2 m/s^2 to 12-20 kn (two of each in the first 5 min, 13 in the hour)."""
    return scenario.load("swing-four-position", hours=hours, alignment_hours=0, changes=[VOYAGE])


def test_voyage_closure_six_minutes():
    """The moving base: the closure along the route's first 6 min (from rest, two speed changes
    and two turns, the transport rate and the ship's Coriolis in the increments), the improved
    scheme on the ideal increments from the truth: the 1 h bounds scaled to 0.1 h as the
    dual-axis check's (0.001 arcsec, 2e-5 m/s, 2 mm). Measured: 1.4e-5 arcsec, 1.2e-6 m/s, 0.04 mm;
    a wrong sign of the transport rate, of the deck's heading rate or of the ship's Coriolis
    term makes metres in the minutes."""
    acc = run_closure(_voyage(0.1))
    assert np.all(acc.att < 1e-3 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-5), acc.vel
    assert acc.pos_h < 2e-3, acc.pos_h


@pytest.mark.slow
def test_voyage_closure_one_hour():
    """Issue 31's acceptance of the moving base: 1 h of the route (13 turns and speed changes, up
    to 20 kn) under the swing, the core pipeline's 1 h bounds: 0.01 arcsec, 2e-4 m/s, 0.2 m
    (measured 5.7e-5 arcsec, 2.6e-6 m/s, 1.7 mm; the still base's dual-axis hour 3.1e-5 arcsec,
    1.6e-6 m/s, 0.56 mm)."""
    acc = run_closure(_voyage(1.0))
    assert np.all(acc.att < 0.01 * units.ARCSEC), acc.att / units.ARCSEC
    assert np.all(acc.vel[:2] < 2e-4), acc.vel
    assert acc.pos_h < 0.2, acc.pos_h


def _pyins(sc):
    """pyins (PyPI python-ins), an independent strapdown, on the scenario's ideal increments of a
    point IMU (the accelerometers at the site, so no size effect to compensate), from the truth
    at epoch 0: its trajectory against the truth, max |error| of (attitude rad (3,), velocity N, E
    m/s, horizontal position m). Frames mapped to its forward-right-down body and NED."""
    import pandas as pd
    from pyins import transform
    from pyins.strapdown import Integrator, compute_increments_from_imu
    rig = open_rig(sc)
    ideal = IdealImu(sc, rig, CHUNK_EPOCHS, lever_arms=np.zeros((3, 3)))
    chunks = list(ideal.run(physics.knots(sc, rig, MARGIN, CHUNK_EPOCHS * sc.substeps)))
    dth, dv = (np.concatenate([getattr(c.imu, k) for c in chunks]) for k in ("dtheta", "dvel"))
    q, vel, lla = (np.concatenate([getattr(c.truth, k) for c in chunks]) for k in ("q_ns", "vel_enu", "lla"))
    T = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])     # ENU <-> NED, RFU <-> FRD
    z = np.zeros((1, 3))
    imu = pd.DataFrame(np.hstack([np.vstack([z, dth @ T]), np.vstack([z, dv @ T])]),
                       index=np.arange(len(dth) + 1) / sc.imu_rate,
                       columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    C_true = T @ quat_to_dcm(q) @ T
    rph = transform.mat_to_rph(C_true[0])
    pva = pd.Series({"lat": np.rad2deg(lla[0, 0]), "lon": np.rad2deg(lla[0, 1]), "alt": lla[0, 2],
                     "VN": vel[0, 1], "VE": vel[0, 0], "VD": -vel[0, 2], "roll": rph[0], "pitch": rph[1], "heading": rph[2]})
    integ = Integrator(pva, with_altitude=True)
    integ.integrate(compute_increments_from_imu(imu, "increment"))
    tr = integ.trajectory
    r_m, r_n = earth.radii(lla[:, 0])
    north = (np.deg2rad(tr.lat.to_numpy()) - lla[:, 0]) * (r_m + lla[:, 2])
    east = (np.deg2rad(tr.lon.to_numpy()) - lla[:, 1]) * (r_n + lla[:, 2]) * np.cos(lla[:, 0])
    E = np.einsum("nji,njk->nik", C_true, transform.mat_from_rph(tr[["roll", "pitch", "heading"]].to_numpy()))
    att = np.stack([E[:, 2, 1] - E[:, 1, 2], E[:, 0, 2] - E[:, 2, 0], E[:, 1, 0] - E[:, 0, 1]], -1) / 2
    dvel = np.stack([tr.VN.to_numpy() - vel[:, 1], tr.VE.to_numpy() - vel[:, 0]], -1)
    return np.abs(att).max(0), np.abs(dvel).max(0), np.hypot(north, east).max()


@pytest.mark.filterwarnings("ignore:The copy keyword is deprecated")     # pyins's own use of pandas
def test_pyins_integrates_the_voyage_to_the_truth():
    """An independent check of the moving base's increments: pyins's own strapdown (its two-sample
    coning and sculling, its WGS-84, its transport rate) along the route's first 3 min (from
    rest to 16 kn, a turn of 50 deg, the next speed change begun) agrees with the truth within
    the closure bounds scaled to 0.05 h (5e-4 arcsec, 1e-5 m/s, 0.5 mm); measured 7.9e-6 arcsec,
    1.5e-6 m/s, 0.19 mm, its own precision (its vertical channel, free, is not compared). A
    frame or sign the two strapdowns shared by accident would pass the closure; pyins shares none
    of this package's code."""
    att, vel, pos = _pyins(_voyage(0.05))
    assert np.all(att < 5e-4 * units.ARCSEC), att / units.ARCSEC
    assert np.all(vel < 1e-5), vel
    assert pos < 5e-4, pos


@pytest.mark.slow
@pytest.mark.filterwarnings("ignore:The copy keyword is deprecated")
def test_pyins_integrates_the_voyage_hour_as_it_does_the_still_base():
    """Over the closure's hour pyins's own error under the swing grows past the closure's bounds
    on the still base already (measured there 0.017 arcsec, 8.8e-4 m/s, 0.51 m: its
    mechanization's, e.g. its first-order Coriolis and attitude update; this package's strapdown
    closes to 6e-5 arcsec, 3e-6 m/s, 2 mm on the same increments). So the voyage is judged
    against that: along the route pyins's errors stay within the still base's plus the closure's
    1 h bounds (0.01 arcsec, 2e-4 m/s, 0.2 m); measured on the voyage 0.016 arcsec, 8.7e-4 m/s,
    0.50 m. A wrong term of the moving base (the transport rate's 1.6e-6 rad/s at 10 m/s, the
    ship's Coriolis 1.5e-3 m/s^2) would add metres."""
    still = _pyins(scenario.load("swing-four-position", hours=1.0, alignment_hours=0))
    att, vel, pos = _pyins(_voyage(1.0))
    assert np.all(att < still[0] + 0.01 * units.ARCSEC), (att / units.ARCSEC, still[0] / units.ARCSEC)
    assert np.all(vel < still[1] + 2e-4), (vel, still[1])
    assert pos < still[2] + 0.2, (pos, still[2])
