"""Closure of the core pipeline: the strapdown fed with the ideal increments of
swing-four-position (mount active, 200 Hz) reproduces the truth.

Bounds, from the precision budget (docs/validation.md): attitude 0.01 arcsec, a twentieth of
the 0.2 arcsec tilt at which the chain's own inconsistency would equal a 1e-6 g accelerometer
error; velocity 2e-4 m/s and position 0.2 m over 1 h (0.02 arcsec, 2e-4 m/s, 0.5 m over 24 h),
two orders below the navigation errors the paper studies (0.6 m/s, 1 nmi). The measured closure
is far inside them (docs/validation.md): a failure here is a frame, sign, timing or constant
that is wrong.
"""

import numpy as np
import pytest

from rotsins_mj import scenario, units
from rotsins_mj.studies.closure import run_closure
from rotsins_mj.studies import DUAL_AXIS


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
