"""Closure of the core pipeline: the strapdown fed with the ideal increments of
swing-four-position (mount active, 200 Hz) reproduces the truth.

Bounds, from the precision budget (docs/validation.md): attitude 0.01 arcsec, a twentieth of
the 0.2 arcsec tilt at which the chain's own inconsistency would equal a 1e-6 g accelerometer
error; velocity 2e-4 m/s and position 0.2 m over 1 h (0.02 arcsec, 2e-4 m/s, 0.5 m over 24 h),
two orders below the navigation errors the seed studies (0.6 m/s, 1 nmi). The measured closure
is far inside them (docs/validation.md): a failure here is a frame, sign, timing or constant
that is wrong.
"""

import numpy as np
import pytest

from rotsins_mj import scenario, units
from rotsins_mj.verify.closure import run_closure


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
