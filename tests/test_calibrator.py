"""The calibrator's pieces (calibration.calibrator): the whole-turn closures found in a schedule,
the encoders' small rotation between them, and the prior."""

import numpy as np

from rotsins_mj import scenario, units
from rotsins_mj.calibration import _numba_filter as kernel
from rotsins_mj.calibration.calibrator import FLOORS, angle_change, closures, prior
from rotsins_mj.calibration.schedule import calibration_scenario
from rotsins_mj.rotations import dcm_bs


def _dual():
    return calibration_scenario(scenario.load("static-sixteen-position"))[0]


def test_closures_pair_rests_at_the_same_angles():
    """On the dual-axis schedule: clones and closures alternate, each closure at rest at the
    angles (mod 360 deg) of its clone and after turns (not the same rest), at update epochs; the
    schedule has 24 (two per set of quarter turns and per whole turn of each axis, two halves)."""
    sc = _dual()
    m, T = 200, 1.0 / sc.imu_rate
    epochs, kinds = closures(sc.turntable, 48000, sc.n_epochs, m, T)
    assert list(kinds) == [0, 1] * 24
    assert np.all(np.diff(epochs) > 0) and np.all((epochs - 48000) % m == 0)
    angle, rate = sc.turntable(epochs * T)
    assert np.all(rate == 0.0)
    turned = angle[1::2] - angle[0::2]
    assert np.abs(np.angle(np.exp(1j * turned))).max() < 1e-9                  # whole turns
    assert np.abs(turned).max() > 6.0
    between = [np.abs(sc.turntable(np.linspace(a, b, 200) * T)[1]).max() for a, b in zip(epochs[0::2], epochs[1::2])]
    assert min(between) > 0.0


def test_angle_change_is_the_small_rotation_between_readings():
    """Two whole turns apart the change is zero; 10 arcsec more on the inner axis at an outer
    angle of 90 deg is 10 arcsec about s_x (the inner axis is s_x whatever the outer angle)."""
    axes = ("z", "x")
    a = np.array([np.pi / 2, np.pi])
    assert np.abs(angle_change(a, a + [4 * np.pi, 0.0], axes)).max() < 1e-15
    d = angle_change(a, a + [0.0, 10 * units.ARCSEC], axes)
    np.testing.assert_allclose(d, [-10 * units.ARCSEC, 0.0, 0.0], atol=1e-12)
    C1, C2 = dcm_bs(a[None], axes)[0], dcm_bs((a + [0.0, 10 * units.ARCSEC])[None], axes)[0]
    np.testing.assert_allclose(C1, C2 @ (np.eye(3) + np.array([[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]])),
                               atol=1e-12)


def test_prior_centres_the_lever_arms_on_the_drawing():
    """The prior's lever-arm mean is the drawing's, its 1-sigma 3 of the sheet's (5 mm: 15 mm),
    and a term the sheet does not give (the time skew here) has its floor."""
    sc = _dual().updated({"unit": {"lever_arm_mm": 5.0}})
    arms = np.arange(9.0).reshape(3, 3) * 1e-3
    p = prior(sc, sc.unit.sheet, arms)
    np.testing.assert_array_equal(p.mean[kernel.LEV:kernel.LEV + 9], arms.ravel())
    np.testing.assert_allclose(p.sigma[kernel.LEV:kernel.LEV + 9], 15e-3)
    assert p.sigma[kernel.TAU] == FLOORS["time_skew"]
