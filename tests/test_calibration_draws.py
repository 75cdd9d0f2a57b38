"""Issue 30's calibration acceptance over ten unit draws (studies.calibration_draws): slow, about
2 min of physics per draw on one core."""

import pytest

from rotsins_mj.studies.calibration_draws import calibrate_draw, table, verdict

DRAWS = range(1, 11)


@pytest.fixture(scope="module")
def rows():
    return table([calibrate_draw(seed, threads=2) for seed in DRAWS])


@pytest.mark.slow
def test_every_observed_residual_within_three_sigma_in_nine_draws_of_ten(rows):
    """Each state the schedule observes in every draw: its residual within 3 of the filter's
    1-sigma in at least 90 % of the draws (the filter's sigma is what it claims)."""
    assert verdict(rows)["inconsistent"] == []


@pytest.mark.slow
def test_observed_residuals_within_the_budgets(rows):
    """The acceptance's budgets (jobs.calibrate.GROUPS: 1 ppm and 1 arcsec for the gyros, 5 ppm
    and 3 arcsec for the accelerometers, 3 micro-g, 2 mm) on every observed state in every draw,
    the gyro biases aside (the next test)."""
    assert [s for s in verdict(rows)["over_budget"] if not s.startswith("eps")] == []


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="the gyros' angle random walk (0.001 deg/sqrt(h), the paper's noise) "
                                       "leaves a bias 1-sigma of 0.001 deg/h after the 1.7 h schedule: "
                                       "residuals to 0.0022 deg/h, 60-80 % of the draws within 0.001 "
                                       "(docs/validation.md)")
def test_gyro_bias_within_its_budget(rows):
    """The acceptance's 0.001 deg/h on every gyro bias in every draw."""
    assert not [s for s in verdict(rows)["over_budget"] if s.startswith("eps")]


@pytest.mark.slow
def test_what_the_dual_axis_schedule_cannot_see_is_marked(rows):
    """The x column of the accelerometer matrix and the x quadratic term (s_x is level on the
    still base: no input along it) are reported unobserved in every draw, never as estimates."""
    unseen = {r["state"] for r in rows if r["observed"] == 0.0}
    assert {"Ka_xx", "Ka_yx", "Ka_zx", "ka2_x"} <= unseen
