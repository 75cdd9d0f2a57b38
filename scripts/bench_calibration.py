"""The calibration filter's cost against the physics of its schedule, measured in one run.

    python scripts/bench_calibration.py [--minutes 30] [--scenario static-sixteen-position]

Simulates the first ``--minutes`` of the scenario's calibration schedule (calibration.schedule:
physics, ideal IMU, the sensors' errors: the stream the filter sees) on one thread, timed, keeping
the measured chunks; then feeds them to the calibrator (the coarse alignment, then the 40-state
filter), timed alone after a warm-up pass that compiles its kernels. Both are CPU times of this
process. Prints them, their ratio (bound: the filter at most 10 % of the physics; exit status 1
above it), the samples per second, and what the filter keeps: its state is of fixed size, its
history one row per RECORD_S (bytes per hour).
"""

import argparse
import sys
import time

from rotsins_mj import scenario
from rotsins_mj.calibration.calibrator import Calibrator, prior
from rotsins_mj.calibration.filter import RECORD_S
from rotsins_mj.calibration.schedule import calibration_scenario
from rotsins_mj.pipeline import NavigatedChunk, error_models, ideal_chunks

BOUND = 0.10            # the filter against the physics of the same schedule


def _calibrator(sc, models):
    return Calibrator(sc, models.rig, prior(sc, sc.unit.sheet, models.rig.lever_arms))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--scenario", default="static-sixteen-position")
    a = ap.parse_args()
    sc, _ = calibration_scenario(scenario.load(a.scenario))
    sc = sc.updated({"duration_h": min(a.minutes * 60.0, sc.duration) / 3600.0})
    models = error_models(sc, 0)
    t0 = time.process_time()
    chunks = [NavigatedChunk(models.sensors.measure(c), {}) for c in ideal_chunks(sc, models, threads=1)]
    physics = time.process_time() - t0
    warm = _calibrator(sc, models)
    for c in chunks:                                   # compiled kernels, caches
        warm.add(c)
    cal = _calibrator(sc, models)
    t0 = time.process_time()
    for c in chunks:
        cal.add(c)
    filt = time.process_time() - t0
    n = sc.n_epochs
    ratio = filt / physics
    rows = len(cal.filter.history().t)
    print(f"{sc.name} calibration schedule, {sc.duration / 60:.1f} min, {n} samples")
    print(f"physics (one thread) {physics:.1f} s CPU, {n / physics:.0f} samples/s")
    print(f"filter               {filt:.2f} s CPU, {n / filt:.0f} samples/s")
    print(f"ratio                {100 * ratio:.2f} % (bound {100 * BOUND:.0f} %)")
    print(f"history              {rows} rows, {3600.0 / RECORD_S * 2 * 40 * 8 / 1024:.1f} kB per hour; "
          f"state {cal.filter.P.nbytes + cal.filter.x.nbytes + cal.filter.A.nbytes} bytes, fixed")
    return 0 if ratio <= BOUND else 1


if __name__ == "__main__":
    sys.exit(main())
