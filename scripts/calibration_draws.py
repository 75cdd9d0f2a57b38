"""The calibration over unit draws (rotsins_mj.studies.calibration_draws): issue 30's acceptance.

    python scripts/calibration_draws.py [--draws 10] [--first-seed 1] [--threads N] [--json FILE]

Calibrates ``--draws`` units (unit seeds first-seed ..) of the dual-axis model on the still base
with the paper's sensor grade and noise, the unit sheet of 10 ppm, 10 arcsec, 5 mm, 1 ms, each on
the model's schedule; prints per state the share of draws observed, the share within 3 filter
sigma, the largest residual against its budget, the median sigma; then the verdict (states under
90 % within 3 sigma, states over budget in any draw, states unobserved) and the filter's CPU time
against the runs' wall time. Exit status 1 when an observed state fails either test.
"""

import argparse
import json
import sys

from rotsins_mj.studies.calibration_draws import calibrate_draw, table, verdict


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--json", help="write the table and verdict here")
    a = ap.parse_args()
    draws = []
    for seed in range(a.first_seed, a.first_seed + a.draws):
        d = calibrate_draw(seed, threads=a.threads)
        draws.append(d)
        print(f"unit seed {seed}: {d.wall_s:.0f} s wall, filter {d.filter_s:.1f} s CPU", flush=True)
    rows = table(draws)
    print("| state | term | unit | observed | within 3 sigma | max residual | budget | median sigma |")
    print("|---|---|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['state']} | {r['term']} | {r['unit']} | {r['observed']:.0%} | {r['within_3_sigma']:.0%} | "
              f"{r['max_residual']:.3g} | {'' if r['budget'] is None else r['budget']} | {r['median_sigma']:.3g} |")
    v = verdict(rows)
    print(json.dumps(v))
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"rows": rows, "verdict": v, "draws": [d.unit_seed for d in draws]}, f, indent=1)
    return 1 if v["inconsistent"] or v["over_budget"] else 0


if __name__ == "__main__":
    sys.exit(main())
