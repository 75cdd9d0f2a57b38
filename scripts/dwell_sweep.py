"""How an indexing schedule's dwell sets its cycle against the Schuler period, by the linear model
(no physics): the scenario's steps with every dwell set to each value, the paper's constant biases
alone (0.004 deg/h, 10 micro-g on every axis; studies.linear_check.PAPER_BIASES), no initial error,
the improved scheme (rotsins_mj.studies.dwell).

    python scripts/dwell_sweep.py [--scenario static-sixteen-position] [--hours 24]
                                  [--dwell-s 30 60 100 150 200 250 280 300 350 400 500]

Prints a markdown table: dwell, cycle, cycle over the Schuler period, the maximum horizontal
position error and the maximum east and north velocity errors.
"""

import argparse
import sys

from rotsins_mj import scenario, units
from rotsins_mj.earth import schuler_period
from rotsins_mj.keys import fail
from rotsins_mj.refusal import UserError
from rotsins_mj.studies.dwell import sweep


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="static-sixteen-position")
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--dwell-s", type=float, nargs="+", default=[30, 60, 100, 150, 200, 250, 280, 300, 350, 400, 500])
    a = ap.parse_args()
    try:
        sc = scenario.load(a.scenario, hours=a.hours, alignment_hours=0)
        if sc.resolved["turntable"]["schedule"] != "steps":
            fail(sc.source, "turntable.schedule", f"= {sc.resolved['turntable']['schedule']!r}: allowed 'steps' (a sweep sets each step's dwell)")
    except UserError as e:                 # a user's mistake: one line, exit status 2
        print(e, file=sys.stderr)
        sys.exit(2)
    t_s = schuler_period(sc.latitude, sc.height)
    print(f"{a.scenario}, {a.hours:g} h, the paper's constant biases, improved scheme; Schuler period {t_s / 60:.1f} min\n")
    print("| dwell (s) | cycle (min) | cycle / Schuler | max horizontal position (nmi) | max velocity E, N (m/s) |")
    print("|---|---|---|---|---|")
    for dwell, cycle, d_h, v_e, v_n in sweep(sc, a.dwell_s):
        print(f"| {dwell:g} | {cycle / 60:.1f} | {cycle / t_s:.2f} | {d_h / units.NMI:.4f} | {v_e:.3f}, {v_n:.3f} |")


if __name__ == "__main__":
    main()
