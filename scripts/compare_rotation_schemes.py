"""Rotation schemes compared on the physical swing table: every built-in rotation schedule, on the
still base and under the swing, with the same sensor draws (rotsins_mj.studies.rotation_study).

    python scripts/compare_rotation_schemes.py [--hours 24] [--draws 20] [--jobs 2] [--seed 0]
                                               [--out runs/rotation-schemes] [--entries LABEL ...]
    python scripts/compare_rotation_schemes.py --calibrated [--hours 24] [--unit-seed 1] [--threads 2]
                                               [--out runs/rotation-schemes] [--entries LABEL ...]

Writes OUT/rotation-schemes.md (the table), .png (the figure) and .json (every draw's maxima, the
linear model's prediction of draw 0 and its error budget), and prints the table and the wall time.
With --calibrated: the entries still, four-position and still, continuous (or --entries) with a unit
drawn at the calibration acceptance's sheet, uncalibrated and after its single- and dual-axis
calibrations, side by side (rotsins_mj.studies.calibrated); writes OUT/rotation-schemes-calibrated.md
and .json.
"""

import argparse
import os
import sys
import time

from rotsins_mj.jobs.interrupt import exit_status, signal_name, stop_on_signals
from rotsins_mj.studies.rotation_study import CALIBRATED, STUDY, run_calibrated, run_study


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=os.cpu_count())
    ap.add_argument("--out", default="runs/rotation-schemes")
    ap.add_argument("--entries", nargs="+", choices=list(STUDY), default=None, metavar="LABEL")
    ap.add_argument("--calibrated", action="store_true")
    ap.add_argument("--unit-seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    t0 = time.perf_counter()
    if a.calibrated:
        run_calibrated(a.out, a.entries or CALIBRATED, a.hours, a.unit_seed, a.threads,
                       report=lambda line: print(line, flush=True))
        print(open(os.path.join(a.out, "rotation-schemes-calibrated.md")).read())
        print(f"{(time.perf_counter() - t0) / 60:.1f} min wall")
        return
    a.entries = a.entries or list(STUDY)
    stop_on_signals()
    try:
        run_study(a.out, a.entries, a.hours, a.draws, a.seed, a.jobs, report=lambda line: print(line, flush=True))
    except KeyboardInterrupt as exc:                    # its pool's workers are stopped by then
        print(f"compare_rotation_schemes: stopped by {signal_name(exc)}; nothing written", file=sys.stderr)
        sys.stderr.flush()
        os._exit(exit_status(exc))
    print(open(os.path.join(a.out, "rotation-schemes.md")).read())
    print(f"{len(a.entries)} schedules, {a.draws} draws each, {a.hours:g} h: {(time.perf_counter() - t0) / 60:.1f} min "
          f"wall on {a.jobs} processes")


if __name__ == "__main__":
    main()
