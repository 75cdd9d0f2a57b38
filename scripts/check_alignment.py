"""The self-alignment in the physics against its static limits: one line per case of
rotsins_mj.verify.alignment_check.CASES (still parked, still four positions, swing with either
velocity measurement), 1 h each, constant biases, no noise.

    python scripts/check_alignment.py [--hours 1]
"""

import argparse

from rotsins_mj import units
from rotsins_mj.verify.alignment_check import EPS, check


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args()
    print("| case | final phi E, N, U (arcsec) | static limit (arcsec) | gyro drift x, y estimated (deg/h; true "
          f"{EPS[0] / units.DEG_PER_H:g}, {EPS[1] / units.DEG_PER_H:g}) |\n|---|---|---|---|")
    for case, (phi, lim, g) in check(hours=a.hours).items():
        f = lambda v: ", ".join(f"{x / units.ARCSEC:+.3f}" for x in v)
        print(f"| {case} | {f(phi)} | {f(lim)} | {g[0] / units.DEG_PER_H:+.5f}, {g[1] / units.DEG_PER_H:+.5f} |", flush=True)


if __name__ == "__main__":
    main()
