"""The motion references: the physics' evaluation of the swing profiles (SwingProfile.at_steps)
against the direct one, and the turntable schedule against its own definition."""

import numpy as np
import pytest

from rotsins_mj import earth, scenario
from rotsins_mj.sim.profiles import ANCHOR


def _at_steps(profile, k0, n, rate):
    angle, omega = np.empty(n), np.empty(n)
    profile.at_steps(k0, n, rate, angle, omega)
    return angle, omega


def test_anchored_recurrence_is_the_profile_and_a_function_of_the_step():
    """Budget: the recurrence rounds by about 1e-16 per step over at most ANCHOR steps, 1e-13 of
    the amplitude (6 deg = 0.1 rad here: 1e-14 rad); the direct evaluation rounds w t by
    eps w t, 1e-13 rad at t = 3000 s. Bound 2e-13 rad and rad/s at 3000 s. A block started
    anywhere gives the very bits of the block that covers it (parallel segments rely on it)."""
    sc = scenario.load("swing-four-position", alignment_hours=0)
    rate = sc.physics_rate
    for axis in ("roll", "pitch", "azimuth"):
        p = sc.swing[axis]
        for k0 in (0, 12_345, 3_000_000):
            angle, omega = _at_steps(p, k0, 3 * ANCHOR + 17, rate)
            direct, direct_omega = p(np.arange(k0, k0 + len(angle)) / rate)
            assert np.abs(angle - direct).max() < 2e-13, axis
            assert np.abs(omega - direct_omega).max() < 2e-13, axis
        whole = _at_steps(p, 2_999_000, 5000, rate)
        part = _at_steps(p, 3_000_777, 1500, rate)
        for w, q in zip(whole, part):
            np.testing.assert_array_equal(q, w[1777:3277])


def test_turntable_schedule_moves_rest_to_rest_within_its_limits():
    """Four-position schedule [0, 180, 270, 90] deg at 9 deg/s, 10 deg/s^2, dwell 300 s, over two
    cycles: the angle dwells at each position and ends each move there; the rate is the angle's
    derivative (central differences at 1 ms: truncation h^2 |a'| / 6 ~ 1e-8 rad/s), never above
    the limit, continuous, and its change never above the acceleration limit. A time at the
    very end of a cycle (rounding of t mod cycle) still lies in the last move."""
    sc = scenario.load("swing-four-position", alignment_hours=0)
    tt = sc.turntable
    deg = np.pi / 180.0
    h = 1e-3
    t = np.arange(0.0, 2 * tt.cycle, h)
    angle, rate = (x[:, 0] for x in tt(t))                 # the single axis z
    assert np.isfinite(angle).all() and np.isfinite(rate).all()
    np.testing.assert_allclose(np.gradient(angle, h)[1:-1], rate[1:-1], atol=1e-7)
    assert np.abs(rate).max() <= 9.0 * deg * (1 + 1e-12)
    assert np.abs(np.diff(rate)).max() <= 10.0 * deg * h * (1 + 1e-6)
    dwell = rate == 0.0                                    # the dwells: runs of exact rest
    edges = np.flatnonzero(np.diff(dwell.astype(int)))
    runs = np.split(np.arange(len(t)), edges + 1)
    runs = [r for r in runs if dwell[r[0]]]
    assert len(runs) == 8                                  # four per cycle
    for run, target in zip(runs, (0.0, 180.0, 270.0, 90.0) * 2):
        assert abs(len(run) * h - 300.0) < 2 * h
        np.testing.assert_allclose(angle[run], target * deg, atol=1e-12)
    a, r = tt(np.array([np.nextafter(tt.cycle, 0.0)]))
    np.testing.assert_allclose(a, 0.0, atol=1e-9)
    np.testing.assert_allclose(r, 0.0, atol=1e-9)


def test_turntable_steps_are_the_shorthands_and_accumulate_their_net_turn():
    """The positions shorthand and the same cycle written as [[turntable.steps]] give the same
    reference to the bit; a step schedule with a net turn per cycle (two +360 deg turns, one with
    a dwell after it) accumulates it cycle after cycle, and its rate is the angle's derivative."""
    deg = np.pi / 180.0
    sc = scenario.load("swing-four-position", alignment_hours=0)
    angles = sc.resolved["turntable"]["angles_deg"]
    steps = [{"angle_deg": b - a, "rate_dps": 9.0, "accel_dps2": 10.0, "dwell_before_s": 300.0}
             for a, b in zip(angles, angles[1:] + angles[:1])]
    as_steps = sc.updated({"turntable": {"schedule": "steps", "angle_deg": angles[0], "steps": steps}})
    t = np.linspace(0.0, 3 * sc.turntable.cycle, 200001)
    for got, want in zip(as_steps.turntable(t), sc.turntable(t)):
        np.testing.assert_array_equal(got, want)
    assert as_steps.turntable_rate == sc.turntable_rate
    spin = sc.updated({"turntable": {"schedule": "steps", "angle_deg": 10.0, "steps": [
        {"angle_deg": 360.0, "rate_dps": 6.0}, {"angle_deg": 360.0, "rate_dps": 12.0, "dwell_after_s": 20.0}]}})
    tt = spin.turntable
    assert tt.net == pytest.approx(720.0 * deg)
    a, r = tt(np.array([0.0, tt.cycle, 5 * tt.cycle, 5 * tt.cycle + 1e-3]))
    np.testing.assert_allclose(a[:3, 0], (10.0 + 720.0 * np.array([0, 1, 5])) * deg, rtol=0, atol=1e-9)
    h = 1e-3
    t = np.arange(0.0, 2 * tt.cycle, h)
    angle, rate = (x[:, 0] for x in tt(t))
    np.testing.assert_allclose(np.gradient(angle, h)[1:-1], rate[1:-1], atol=1e-7)
    assert np.abs(rate).max() <= 12.0 * deg * (1 + 1e-12)


@pytest.mark.parametrize("name, mean_deg, tol_deg", [("static-four-position", 135.0, 1e-3),
                                                     ("static-eight-position", 0.0, 1e-6),
                                                     ("swing-eight-position", 0.0, 1e-6),
                                                     ("static-sixteen-position", 0.0, 1e-6)])
def test_the_mean_angle_turned_over_a_cycle(name, mean_deg, tol_deg):
    """What the eight-position cycle is derived for (docs/internals.md, "Rotation schemes"): the
    angle turned since the start, averaged over one cycle, is zero (the rotation axis's scale
    factor then leaves no mean heading error); the paper's four positions leave 135 deg, their
    dwells' mean (their turns, of 180 and 90 deg, take not quite 2:1 of the time: 5e-4 deg off).
    Budget for the eight positions' zero: the mirrored turns cancel exactly, the average over 10 ms
    samples of a 42 min cycle to 1e-6 deg; the dual-axis sixteen positions' likewise on both axes."""
    sc = scenario.load(name, alignment_hours=0)
    angle, _ = sc.turntable(np.arange(0.0, sc.turntable.cycle, 0.01))
    np.testing.assert_allclose(np.degrees(angle.mean(0)), mean_deg, atol=tol_deg)       # every axis
    np.testing.assert_allclose(sc.turntable(np.array([sc.turntable.cycle]))[0][0], sc.turntable(np.zeros(1))[0][0], atol=1e-12)


@pytest.mark.parametrize("name", [n for n in scenario.builtin_names() if n != "swing-no-rotation"])
def test_a_rotation_cycle_lies_well_below_the_schuler_period(name):
    """The drifts an indexing cycle modulates drive the Schuler loop at the cycle's frequency and
    its harmonics: a cycle near the Schuler period (84.4 min) rings it near resonance (the sixteen
    positions with 300 s dwells, 85.7 min: 0.34 nmi and 0.75 m/s a day from the paper's biases,
    against 0.006 nmi and 0.02 m/s at 21.7 min; scripts/dwell_sweep.py). Every built-in cycle is
    at most 0.6 of it, so the lowest frequency it drives is 1.67 times the Schuler frequency."""
    sc = scenario.load(name, alignment_hours=0)
    assert sc.turntable.cycle <= 0.6 * earth.schuler_period(sc.latitude, sc.height)


def test_a_step_turns_its_axis_while_the_others_hold():
    """On the dual-axis model (axes z, x) a schedule gives every axis's commanded angle and rate,
    a column each: during a step about x the z column holds its angle at rate 0 and vice versa,
    each axis accumulates its own net turn, and the shorthands turn z alone (x parked at 0)."""
    from rotsins_mj.studies import DUAL_AXIS
    deg = np.pi / 180.0
    sc = scenario.load("swing-four-position", alignment_hours=0, changes=[DUAL_AXIS]).with_steps(dwell_before_s=20.0)
    tt = sc.turntable
    assert tt.axes == ("z", "x") and sc.turntable_rate == 9.0 * deg
    h = 1e-2
    t = np.arange(0.0, 2 * tt.cycle, h)
    angle, rate = tt(t)
    assert angle.shape == rate.shape == (len(t), 2)
    moving = np.abs(rate) > 0
    assert moving[:, 0].any() and moving[:, 1].any() and not (moving[:, 0] & moving[:, 1]).any()
    for j in range(2):
        np.testing.assert_allclose(np.gradient(angle[:, j], h)[1:-1], rate[1:-1, j], atol=1e-5)
        held = ~moving[:, j]
        assert np.all(np.diff(angle[:, j])[held[1:] & held[:-1]] == 0.0)      # rest is rest, exactly
    np.testing.assert_array_equal(tt.net, [0.0, 0.0])                          # each cycle returns
    np.testing.assert_allclose(angle[np.argmin(np.abs(t - 0.5 * tt.cycle))], [180 * deg, 180 * deg], atol=1e-12)
    parked = sc.updated({"turntable": {"schedule": "positions"}}).turntable
    a, r = parked(t)
    assert parked.axes == ("z", "x") and np.ptp(a[:, 0]) > 0 and not a[:, 1].any() and not r[:, 1].any()
