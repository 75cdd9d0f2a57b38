"""The unit (sensors.unit): drawn from its own seed, each term from its own stream."""

import numpy as np
import pytest

from rotsins_mj import scenario
from rotsins_mj.refusal import UserError
from rotsins_mj.sensors.unit import Unit, UnitSheet

SHEET = UnitSheet(gyro_scale=10e-6, gyro_misalignment=4.8e-5, accel_scale=10e-6, lever_arm=5e-3, time_skew=1e-3)


def test_the_same_seed_draws_the_same_unit_another_seed_another():
    """Same seed, same draws to the bit; another seed, other draws (a 1-sigma 5 mm lever arm
    drawn twice alike is a zero-probability event)."""
    a, b, c = Unit.draw(SHEET, 7), Unit.draw(SHEET, 7), Unit.draw(SHEET, 8)
    assert a == b
    assert not np.array_equal(a.lever_deviation, c.lever_deviation)


def test_a_term_of_sigma_zero_leaves_the_others_draws_unchanged():
    """Each term draws from its own stream: switching the time skew off keeps the lever arms."""
    a = Unit.draw(SHEET, 7)
    b = Unit.draw(UnitSheet(**{**SHEET.__dict__, "time_skew": 0.0}), 7)
    assert b.time_skew == 0.0 and a.time_skew > 0.0
    np.testing.assert_array_equal(a.lever_deviation, b.lever_deviation)
    np.testing.assert_array_equal(a.gyro_matrix, b.gyro_matrix)


def test_a_units_draw_is_its_streams_first_sample():
    """Each term is sample 0 of its stream RandomStream(seed, "unit.<term>"), drawn alone."""
    from rotsins_mj.noise import RandomStream
    u = Unit.draw(SHEET, 7)
    np.testing.assert_array_equal(u.lever_deviation.ravel(), 5e-3 * RandomStream(7, "unit.lever_arm", 9).normal(0, 1)[0])


def test_the_draws_have_the_sheets_scale():
    """Over 400 units the drawn lever-arm components' spread is the sheet's 5 mm within 5 %
    (3600 draws: the sample sigma's 1-sigma is 1.2 %) and the skew is |N(0, 1 ms)|: its mean
    0.80 ms within 10 % (its 1-sigma 3 %)."""
    units = [Unit.draw(SHEET, s) for s in range(400)]
    assert np.std([u.lever_deviation for u in units]) == pytest.approx(5e-3, rel=0.05)
    assert np.mean([u.time_skew for u in units]) == pytest.approx(1e-3 * np.sqrt(2 / np.pi), rel=0.1)
    assert all(u.gyro_matrix[0, 0] != 0 and u.gyro_matrix[0, 1] != 0 for u in units[:3])


def test_the_scenarios_unit_table():
    """The built-in scenarios' unit is perfect; [unit] draws one; a skew sheet whose draw
    reaches an IMU period is refused in one line naming the key."""
    sc = scenario.load("static-continuous")
    assert sc.unit == Unit.perfect() and sc.size_effect
    drawn = sc.updated({"unit": {"seed": 3, "lever_arm_mm": 5.0}}).unit
    assert drawn == Unit.draw(UnitSheet(lever_arm=5e-3), 3)
    with pytest.raises(UserError, match="unit.time_skew_ms.*below one IMU period"):
        sc.updated({"unit": {"time_skew_ms": 900.0}})
