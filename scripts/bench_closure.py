"""Closure of the ideal chain over a long run, with wall time: docs/validation.md's closure rows.

    python scripts/bench_closure.py [--scenario swing-four-position] [--hours 24] [--no-size-effect]

Prints the maximum IMU attitude error (arcsec, per ENU axis), horizontal velocity error (m/s) and
horizontal position error (m), the same per 6 h block (a bounded Schuler residual shows no growth
from block to block), and the wall time against real time. ``--no-size-effect``: the schemes do
not compensate the accelerometers' lever arms (nav.size_effect = false), the closure's error then
the size effect's.
"""

import argparse
import time

import numpy as np

from rotsins_mj import scenario, units
from rotsins_mj.studies.closure import run_closure


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="swing-four-position")
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--no-size-effect", action="store_true", help="no compensation of the accelerometers' lever arms")
    args = ap.parse_args()
    sc = scenario.load(args.scenario, hours=args.hours)
    if args.no_size_effect:
        sc = sc.updated({"nav": {"size_effect": False}})
    t0 = time.perf_counter()
    acc = run_closure(sc, progress=True)
    wall = time.perf_counter() - t0
    print(f"{sc.name}, {args.hours:g} h, size effect {'not ' if args.no_size_effect else ''}compensated, {sc.imu_rate} Hz IMU, {sc.physics_rate} Hz physics: "
          f"wall {wall:.0f} s ({sc.duration / wall:.0f}x real time)")
    print(f"max |phi| E N U (arcsec): {np.array2string(acc.att / units.ARCSEC, precision=5)}")
    print(f"max |v| E N (m/s): {np.array2string(acc.vel[:2], precision=3)}   max horizontal position (m): {acc.pos_h:.4f}")
    s = acc.series()
    block = 6 * 3600 * sc.imu_rate
    for b in range(int(np.ceil(s[-1, 0] / block))):
        r = s[(s[:, 0] >= b * block) & (s[:, 0] < (b + 1) * block)]
        if len(r):
            print(f"  hours {6 * b:3d}-{6 * b + 6:3d}: |phi| {np.abs(r[:, 1:4]).max() / units.ARCSEC:.5f} arcsec, "
                  f"|v| {np.abs(r[:, 4:6]).max():.2e} m/s, pos {np.hypot(r[:, 7], r[:, 8]).max():.4f} m")


if __name__ == "__main__":
    main()
