"""Strapdown throughput per navigation mode: updates per second of free inertial, horizontal and
azimuth damping and the aided filter (nav.modes.Feedback) on one stream.

    python scripts/bench_modes.py [--hours 4]

The stream is the exact analytic one of a level IMU turning at 6 deg/s on a static base at 30 deg
(rotsins_mj.studies.synthetic), 200 Hz, generated once (not timed); each mode's plans (the
truth's velocity, zero; the aided filter's measurements at 1 Hz) are built per chunk before the
clock starts, so the time is the kernels' alone, chunk by chunk as the pipeline runs them.
Timed on a shared machine the figures are only indicative.
"""

import argparse
import time
from types import SimpleNamespace

import numpy as np

from rotsins_mj import scenario
from rotsins_mj.nav.modes import Feedback, References
from rotsins_mj.nav.strapdown import NavState, Strapdown
from rotsins_mj.studies.synthetic import spinning_increments

RATE_HZ, LAT, SPIN, CHUNK = 200, np.deg2rad(30.0), np.deg2rad(6.0), 4000
MODES = ("free", "horizontal-damping", "azimuth-damping", "aided")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=4.0)
    args = ap.parse_args()
    n = int(args.hours * 3600 * RATE_HZ) // CHUNK * CHUNK
    dth, dv = spinning_increments(0, n, 1.0 / RATE_HZ, LAT, 0.0, SPIN)
    lla0 = np.array([LAT, 1.9, 0.0])
    zeros, h = np.zeros(CHUNK), np.zeros(CHUNK)
    for mode in MODES:
        sc = scenario.load("static-reversal", hours=args.hours).updated({"nav": {"modes": [{"from_h": 0.0, "mode": mode}]}})
        fb, refs = Feedback(sc, 1.0 / RATE_HZ), References(sc)
        plans = []
        for i in range(0, n, CHUNK):
            truth = SimpleNamespace(i0=i, vel_enu=np.zeros((CHUNK + 1, 3)), lla=np.tile(lla0, (CHUNK + 1, 1)))
            chunk = SimpleNamespace(ideal=SimpleNamespace(truth=truth), encoder=np.zeros((CHUNK + 1, 1)))
            plans.append(refs.plan(chunk, i, CHUNK, None, ("z",)))
        nav = Strapdown(NavState.start([1.0, 0, 0, 0], np.zeros(3), lla0), 1.0 / RATE_HZ)
        t0 = time.perf_counter()
        for k, i in enumerate(range(0, n, CHUNK)):
            nav.step(dth[i:i + CHUNK], dv[i:i + CHUNK], h, zeros, None if mode == "free" else fb.plan(plans[k]))
        wall = time.perf_counter() - t0
        print(f"{mode:20s} {n / wall / 1e6:6.2f} M updates/s ({wall:.2f} s for {args.hours:g} h)")


if __name__ == "__main__":
    main()
