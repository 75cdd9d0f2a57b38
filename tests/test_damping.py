"""The damping network (nav.damping) on an exact analytic stream against free inertial and against
the linear model of the damped loop (evaluation.linear), no physics.

A level IMU parked on a still base at 30 deg, no sensor error, started with a 15 arcsec tilt about
east and north (and for azimuth damping a 1 arcmin heading error), navigated 4.25 h (three Schuler
periods of 84.4 min and a little) by the strapdown with the truth's velocity (zero) as the
reference. Budgets:

- decay: the damped loop's envelope falls as exp(-xi w_s t), 0.045 per Schuler period at
  xi = 0.5, so a free tilt's 0.8 m/s is 2e-3 m/s in the third period; what remains there is the
  24 h loop the tilt also rings (phi_U grows by W cos L phi_E; the gyrocompass coupling turns it
  into v_N = R W cos L phi_U / (1 + k_t)), measured 0.021 m/s, 2.6 % of the free amplitude: the
  bound 10 % is the issue's.
- the linear model: the strapdown's and the model's neglected terms are second order (1e-4
  relative for a 15 arcsec tilt) and the network's forward Euler on 5 ms O(k_v T) = 1e-5: every
  component's history within 0.1 % of its maximum (measured 0.025 % at most; the bound leaves
  four times that).
"""

import numpy as np
import pytest

from rotsins_mj import earth, scenario, units
from rotsins_mj.evaluation.linear import grid, network_rows, propagate
from rotsins_mj.nav.damping import AZIMUTH, FREE, HORIZONTAL, Damper, DampingGains, KEYS
from rotsins_mj.nav.strapdown import NavState, Strapdown
from rotsins_mj.rotations import attitude_error, quat_mul, rotvec_to_quat
from rotsins_mj.studies.synthetic import spinning_increments

LAT, T, HOURS, STEP = np.deg2rad(30.0), 0.005, 4.25, 12000
TILT = np.array([15.0, 15.0, 0.0]) * units.ARCSEC


def _scenario(modes):
    return scenario.load("static-four-position", hours=HOURS).updated({"nav": {"modes": modes}})


def _navigate(sc, phi0):
    """Rows (t, phi (3), v_E, v_N, d_N, d_E) every STEP intervals of the parked IMU under the
    scenario's mode schedule, the reference velocity zero (the truth)."""
    nav = Strapdown(NavState.start(quat_mul(rotvec_to_quat(-phi0), [1.0, 0, 0, 0]), np.zeros(3), [LAT, 1.9, 0.0]), T)
    damper = Damper(sc.damping, T)
    starts = np.array([round(m.start / T) for m in sc.modes])
    codes = np.array([FREE] + [m.code for m in sc.modes])
    r_m, r_n = earth.radii(LAT)
    rows = []
    for i in range(0, int(round(HOURS * 3600 / T)), STEP):
        dth, dv = spinning_increments(i, STEP, T, LAT, 0.0, 0.0)
        which = np.searchsorted(starts, i + np.arange(STEP), side="right") - 1
        mode = codes[which + 1]                            # before the first entry: free
        o = nav.step(dth, dv, np.zeros(STEP), np.zeros(STEP), damper.plan(mode, np.zeros((STEP, 3))))
        rows.append([(i + STEP) * T, *attitude_error(o.q[-1], [1.0, 0, 0, 0]), *o.vel_enu[-1, :2],
                     (o.lla[-1, 0] - LAT) * r_m, (o.lla[-1, 1] - 1.9) * r_n * np.cos(LAT)])
    return np.array(rows)


def _linear(sc, phi0, rows):
    t, tm = grid(0.0, HOURS * 3600, min(10.0, sc.damping.tau), [m.start for m in sc.modes])
    lin = propagate(t, np.zeros((len(tm), 3)), np.zeros((len(tm), 3)), LAT, 0.0, phi0, network_rows(sc, t))
    k = np.searchsorted(t, rows[:, 0] - 1e-6)
    return np.column_stack([lin.phi[k], lin.dv[k], lin.dpos[k]])


def _third_period(rows):
    """max |v_E|, |v_N| (m/s) in the third Schuler period."""
    p = earth.schuler_period(LAT, 0.0)
    sel = (rows[:, 0] > 2 * p) & (rows[:, 0] <= 3 * p)
    return np.abs(rows[sel, 4:6]).max()


@pytest.fixture(scope="module")
def free():
    return _navigate(_scenario([]), TILT)


@pytest.mark.parametrize("modes, phi0", [
    ([{"from_h": 0.0, "mode": "horizontal-damping"}], TILT),
    ([{"from_h": 0.0, "mode": "free"}, {"from_h": 1.0, "mode": "horizontal-damping"}], TILT),
    ([{"from_h": 0.0, "mode": "azimuth-damping"}], TILT + [0.0, 0.0, units.ARCMIN]),
], ids=["horizontal", "switched at 1 h", "azimuth"])
def test_damped_strapdown_follows_the_linear_model(modes, phi0, free):
    sc = _scenario(modes)
    rows = _navigate(sc, phi0)
    pred = _linear(sc, phi0, rows)
    for j in range(7):
        got, want = rows[:, 1 + j], pred[:, j]
        assert np.abs(got - want).max() < 1e-3 * np.abs(want).max(), (j, np.abs(got - want).max() / np.abs(want).max())
    if np.array_equal(phi0, TILT):
        assert _third_period(rows) < 0.10 * np.abs(free[:, 4:6]).max()
        assert _third_period(free) > 0.5 * np.abs(free[:, 4:6]).max()          # the free one still rings


def test_switch_is_bumpless(free):
    """Switched on at 1 h the network starts from zero: the velocity there is the free run's and
    moves from it by at most k_v dv over the first interval (a few 1e-7 m/s), no step."""
    rows = _navigate(_scenario([{"from_h": 1.0, "mode": "horizontal-damping"}]), TILT)
    k = np.searchsorted(rows[:, 0], 3600.0)
    np.testing.assert_array_equal(rows[:k + 1], free[:k + 1])          # free to the switch, to the bit
    assert np.abs(rows[k + 1, 4:6] - free[k + 1, 4:6]).max() < 0.06 * np.abs(free[:, 4:6]).max()
    assert np.abs(rows[k + 1, 4:6] - free[k + 1, 4:6]).max() > 0.0


def test_all_free_plan_is_the_plain_strapdown():
    """A plan with every interval free runs nav.strapdown.integrate itself: the same bytes."""
    sc = _scenario([])
    dth, dv = spinning_increments(0, 4000, T, LAT, 0.0, np.deg2rad(6.0))
    outs = []
    for fb in (None, Damper(sc.damping, T).plan(np.zeros(4000), np.zeros((4000, 3)))):
        nav = Strapdown(NavState.start(rotvec_to_quat(-TILT), np.zeros(3), [LAT, 1.9, 0.0]), T)
        o = nav.step(dth, dv, np.zeros(4000), np.zeros(4000), fb)
        outs.append(np.concatenate([o.q, o.vel_enu, o.lla], 1))
    np.testing.assert_array_equal(outs[0], outs[1])


def test_gains_from_the_damping_ratio():
    """k_v = 2 xi w_s sqrt(1 + k_t); the damped north loop's characteristic roots (tau = 0)
    have the damping ratio xi; the azimuth gain gives the time constant tau_a."""
    tab = {k: v[0] for k, v in KEYS.items()} | {"ratio": 0.7, "transport_gain": 1.0, "filter_s": 0.0}
    g = DampingGains.from_table(tab, LAT, 0.0)
    w_s = 2 * np.pi / earth.schuler_period(LAT, 0.0)
    roots = np.roots([1.0, g.k_v, (1 + g.k_t) * w_s ** 2])
    assert -roots[0].real / abs(roots[0]) == pytest.approx(0.7, rel=1e-9)
    assert g.k_a * earth.OMEGA_IE * np.cos(LAT) / (1 + g.k_t) == pytest.approx(1 / (4 * 3600.0), rel=1e-12)
    assert (HORIZONTAL, AZIMUTH) == (1, 2)


@pytest.mark.slow
def test_physics_damps_the_schuler_oscillation_as_the_linear_model_says():
    """The issue's acceptance on the physics: static-four-position (the turntable indexing), no
    sensor error, a 15 arcsec initial tilt, 4.25 h, the improved scheme, horizontal damping with
    the truth's velocity from the start against free inertial (one physics pass, 3.5-7 min on a
    shared machine). The velocity error's amplitude in the third Schuler period below 10 % of the
    free run's there (measured 2.6 %: 0.021 against 0.80 m/s); every maximum of the damped run
    within 0.2 % of the linear model of the damped loop (test_linear's budget: second-order terms
    and the mount, 0.13 %, with half again as margin; measured 0.005 % at most), peaks within one
    sample of 10 s."""
    from rotsins_mj.studies.damping_check import check

    sc = scenario.load("static-four-position", hours=HOURS).updated(
        {"nav": {"initial_level_arcsec": 15.0, "initial_heading_arcmin": 0.0}})
    r = check(sc)
    assert r["damped"][2] < 0.10 * r["free"][2], (r["damped"], r["free"])
    for comp, c in r["linear"].items():
        assert c["ratio"] == pytest.approx(1.0, abs=0.002), (comp, c)
        assert abs(c["t_peak_nonlinear_h"] - c["t_peak_linear_h"]) <= 10.0 / 3600 + 1e-9, (comp, c)
