"""A sweep over a key that does not enter the physics against one run of the same length, timed in
one go (the same machine, minutes apart):

    python scripts/bench_sweep.py [--hours 2] [--scenario static-reversal]
        [--param errors.encoder.harmonics.0.amplitude_arcsec=10,60,300,600]

Prints the wall time of one run (``rotsins run`` as a sweep makes it: no playback file), of the
sweep over the values (one physics pass feeding every value's sensors, schemes and outputs), and
their ratio. The bound is 1.5 x for four values.
"""

import argparse
import tempfile
import time
from pathlib import Path

from rotsins_mj import scenario
from rotsins_mj.jobs.run import run
from rotsins_mj.jobs.sweep import parse_param, sweep


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=2.0)
    ap.add_argument("--scenario", default="static-reversal")
    ap.add_argument("--param", default="errors.encoder.harmonics.0.amplitude_arcsec=10,60,300,600")
    a = ap.parse_args()
    sc = scenario.load(a.scenario, hours=a.hours)
    key, values = parse_param(a.param)
    with tempfile.TemporaryDirectory() as tmp:
        run(sc, Path(tmp) / "warm", progress=False, playback=False)          # compiled kernels, caches
        t0 = time.perf_counter()
        run(sc, Path(tmp) / "one", progress=False, playback=False)
        one = time.perf_counter() - t0
        t0 = time.perf_counter()
        sweep(sc, [(key, values)], Path(tmp) / "sweep", progress=False)
        many = time.perf_counter() - t0
    print(f"one run of {a.hours:g} h: {one:.1f} s; sweep of {len(values)} values of {key}: {many:.1f} s = "
          f"{many / one:.2f} x the run (bound 1.5 x)")


if __name__ == "__main__":
    main()
