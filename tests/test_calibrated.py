"""Navigation after calibration (rotsins_mj.studies.calibrated): the budget of what a calibration
leaves, in the frame it navigates, and issue 30's acceptance on it (slow)."""

import dataclasses
import types

import numpy as np
import pytest

from rotsins_mj import scenario, units
from rotsins_mj.calibration.filter import canonical
from rotsins_mj.pipeline import error_models
from rotsins_mj.sensors.compensation import Compensation
from rotsins_mj.studies import calibrated


def _unit(name="static-four-position", hours=1.0):
    sc = calibrated.unit_scenario(scenario.load(name, hours=hours, alignment_hours=0))
    return sc, error_models(sc, calibrated.NAV_SEED)


def test_a_calibration_that_knows_the_unit_leaves_only_its_frame():
    """A compensation holding the unit's drawn matrices in the filter's frame convention (what a
    perfect calibration writes) leaves its misalignment and scale-factor terms at second order
    (below 1e-3 of the uncalibrated ones: (10 arcsec)^2 against 10 arcsec is 5e-5) and the frame
    term, the s'-to-site rotation started from the site's attitude; uncalibrated there is none."""
    sc, models = _unit()
    s = models.sensors
    Kg, Ka = canonical(s.gyro.spec.matrix, s.accel.spec.matrix)
    known = dataclasses.replace(models.compensation, gyro_matrix=Kg, accel_matrix=Ka)
    raw, _ = calibrated.residual_budget(sc, s)
    left, res = calibrated.residual_budget(sc, s, known)
    assert "frame" not in raw and left["frame"]["pos_m"] > 0.0
    for term in ("gyro misalignment", "accel misalignment", "gyro scale"):
        assert left[term]["pos_m"] < 1e-3 * raw[term]["pos_m"], term
    A = s.accel.spec.matrix
    np.testing.assert_allclose(res["frame"], [-A[2, 1], -A[0, 2], A[0, 1]], rtol=1e-3)


def test_observed_only_keeps_the_observed_elements():
    """observed_only takes the nominal compensation's value wherever the schedule observed nothing
    and the estimate wherever it did, field by field; carried moves the lever arms by the
    difference of the drawings only."""
    sc, models = _unit(hours=0.01)
    nominal = models.compensation
    est = dataclasses.replace(nominal, gyro_bias=np.array([1.0, 2.0, 3.0]) * units.DEG_PER_H,
                              gyro_matrix=np.eye(3) + 1e-5, lever_arms=nominal.lever_arms + 1e-3, time_skew=1e-3)
    obs = {k: np.zeros(np.shape(getattr(est, k)), bool) for k in Compensation.field_names()}
    obs["gyro_bias"] = np.array([False, True, False])
    obs["gyro_matrix"] = np.eye(3, dtype=bool)
    obs["time_skew"] = np.array(True)
    cal = dataclasses.make_dataclass("Cal", [("compensation", object), ("observable", dict)])(est, obs)
    got = calibrated.observed_only(cal, nominal).compensation
    np.testing.assert_array_equal(got.gyro_bias, [0.0, 2.0 * units.DEG_PER_H, 0.0])
    np.testing.assert_array_equal(got.gyro_matrix, np.where(np.eye(3, dtype=bool), est.gyro_matrix, np.eye(3)))
    np.testing.assert_array_equal(got.lever_arms, nominal.lever_arms)
    assert got.time_skew == 1e-3
    other = types.SimpleNamespace(lever_arms=models.rig.lever_arms + 0.5)
    moved = calibrated.carried(cal, models.rig, other).compensation
    np.testing.assert_allclose(moved.lever_arms, est.lever_arms + 0.5)


@pytest.fixture(scope="module")
def acceptance():
    """The unit of studies.calibrated (seed 1) calibrated once on each model, the budgets of
    static-four-position and static-continuous, 24 h (linear model only)."""
    cache = {}
    return {name: calibrated.study(calibrated.unit_scenario(scenario.load(name, alignment_hours=0)), physics=False,
                                   cache=cache, report=lambda line: None)
            for name in ("static-four-position", "static-continuous")}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["static-four-position", "static-continuous"])
def test_dual_axis_calibration_cuts_the_matrix_terms_tenfold(acceptance, name):
    """Issue 30's acceptance, navigation after calibration: the budget's misalignment and scale-
    factor terms (gyro scale, gyro misalignment, accel misalignment; the accelerometers' scale
    factors make under a micrometre on a still level base with the height held, calibrated.falls
    leaves them out) fall at least 10 x, 24 h, the paper's biases plus the drawn unit, driven by
    what the dual-axis calibration of the unit left (measured 97 x to 913 x, docs/validation.md
    "Calibration")."""
    falls = calibrated.falls(acceptance[name])["dual-axis"]
    assert set(falls) >= {"gyro scale", "gyro misalignment", "accel misalignment"}
    for term, f in falls.items():
        assert f >= 10.0, (term, f)


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the single-axis schedule turns z only: the horizontal gyros' couplings "
                   "Kg_yx, Kg_yz, Kg_zx, Kg_zy and the accelerometers' misalignments stay at the prior, and the "
                   "filter's frame convention leaves two rotations free that its estimates carry into them "
                   "(docs/validation.md, 'Calibration')")
@pytest.mark.parametrize("name", ["static-four-position", "static-continuous"])
def test_single_axis_calibration_cuts_the_matrix_terms_tenfold(acceptance, name):
    """The same acceptance with the calibration on the single-axis model's own schedule."""
    for term, f in calibrated.falls(acceptance[name])["single-axis"].items():
        assert f >= 10.0, (term, f)
