"""The calibration over unit draws (issue 30's acceptance): the dual-axis model on the still base,
the paper's sensor grade with its noise (static-sixteen-position's [errors]), units drawn at
1-sigma 10 ppm scale factors, 10 arcsec misalignments, 5 mm lever arms and 1 ms time skew, each
calibrated on the model's schedule (jobs.calibrate.run_calibration) and compared with the unit it
was drawn as (in the filter's frame convention): per state the share of draws whose residual is
within 3 of the filter's 1-sigma, the largest residual against the budget, and which states the
schedule left unobserved. scripts/calibration_draws.py prints it; tests/test_calibration_draws.py
(slow) asserts it.
"""

from dataclasses import dataclass

import numpy as np

from .. import scenario as scenarios
from ..jobs.calibrate import GROUPS, PARAMETERS, drawn_state, group_of, run_calibration
from ..calibration.filter import STATES

SCENARIO = "static-sixteen-position"
SHEET = {"gyro_scale_ppm": 10.0, "gyro_misalignment_arcsec": 10.0, "accel_scale_ppm": 10.0,
         "accel_misalignment_arcsec": 10.0, "lever_arm_mm": 5.0, "time_skew_ms": 1.0}
CONSISTENT = 3.0                   # residual within this many filter sigmas ...
SHARE = 0.9                        # ... in at least this share of the draws


@dataclass(frozen=True)
class Draw:
    """One unit's calibration: its seed, drawn and estimated states (40,), final 1-sigma,
    observed states, the physics' and the filter's CPU time (s) and the run's wall time (s)."""

    unit_seed: int
    drawn: np.ndarray
    estimate: np.ndarray
    sigma: np.ndarray
    observable: np.ndarray
    filter_s: float
    wall_s: float


def unit_scenario(name=SCENARIO):
    """The scenario with the acceptance's data sheet as its [unit] table."""
    return scenarios.load(name).updated({"unit": dict(SHEET)}, source=f"{name} with the acceptance's unit sheet")


def calibrate_draw(unit_seed, name=SCENARIO, threads=None, progress=False):
    """The Draw of one unit (its run seed the unit's)."""
    sc, _, models, cal, filter_s, wall_s = run_calibration(unit_scenario(name), seed=unit_seed, unit_seed=unit_seed,
                                                           threads=threads, progress=progress)
    f = cal.filter
    return Draw(unit_seed, drawn_state(models), f.estimate, f.sigma(), f.observable(),
                filter_s, wall_s)


def table(draws):
    """Per parameter state: {state, term, unit, observed (share of draws), within_3_sigma
    (share), max_residual, budget, within_budget (share)}, residuals in GROUPS' units."""
    rows = []
    for i in range(PARAMETERS.start, PARAMETERS.stop):
        label, unit, div, budget = GROUPS[group_of(STATES[i])]
        res = np.array([d.estimate[i] - d.drawn[i] for d in draws])
        sig = np.array([d.sigma[i] for d in draws])
        obs = np.array([d.observable[i] for d in draws])
        rows.append({"state": STATES[i], "term": label, "unit": unit, "observed": float(obs.mean()),
                     "within_3_sigma": float(np.mean(np.abs(res) <= CONSISTENT * sig)),
                     "max_residual": float(np.max(np.abs(res)) / div), "median_sigma": float(np.median(sig) / div),
                     "budget": budget,
                     "within_budget": None if budget is None else float(np.mean(np.abs(res) / div <= budget))})
    return rows


def verdict(rows):
    """The acceptance on the observed states: those under SHARE within 3 sigma, and those over
    their budget in any draw (names)."""
    seen = [r for r in rows if r["observed"] == 1.0]
    return {"inconsistent": [r["state"] for r in seen if r["within_3_sigma"] < SHARE],
            "over_budget": [r["state"] for r in seen if r["budget"] is not None and r["within_budget"] < 1.0],
            "unobserved": [r["state"] for r in rows if r["observed"] < 1.0]}
