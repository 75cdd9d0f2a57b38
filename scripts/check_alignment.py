"""The self-alignment in the physics against its static limits: one line per case of
rotsins_mj.studies.alignment_check.CASES (still parked, still four positions, swing with either
velocity measurement) and scheme (each aligning on its own increments, in the frame it
integrates), 1 h each, constant biases, no noise.

    python scripts/check_alignment.py [--hours 1]
"""

import argparse

from rotsins_mj import units
from rotsins_mj.studies.alignment_check import EPS, check


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=1.0)
    a = ap.parse_args()
    print("| case | scheme | final phi E, N, U (arcsec) | static limit (arcsec) | gyro drift x, y estimated "
          f"(deg/h; true {EPS[0] / units.DEG_PER_H:g}, {EPS[1] / units.DEG_PER_H:g}) |\n|---|---|---|---|---|")
    f = lambda v: ", ".join(f"{x / units.ARCSEC:+.3f}" for x in v)
    for case, schemes in check(hours=a.hours).items():
        for scheme, (phi, lim, g) in schemes.items():
            print(f"| {case} | {scheme} | {f(phi)} | {f(lim)} | {g[0] / units.DEG_PER_H:+.5f}, "
                  f"{g[1] / units.DEG_PER_H:+.5f} |", flush=True)


if __name__ == "__main__":
    main()
