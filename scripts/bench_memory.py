"""Peak resident memory against run length: of `rotsins dataset` (constant by streaming), and of
the linear model's prediction at a run's end on the 30-day voyage's grid (bounded by its window).

    python scripts/bench_memory.py [--hours 0.5 2] [--linear-hours 12 72 720]

Each run is a fresh process; prints its peak RSS and the ratio to the shortest run; for the linear
model, the peak above the process before it (the scenario and error models loaded).
"""

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CODE = ("import resource, sys; from rotsins_mj.cli import main; r = main(sys.argv[1:]); "
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0); sys.exit(r)")


def peak_rss_mb(hours, out):
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", CODE, "dataset", "swing-four-position", "--hours", str(hours),
                        "--out", str(out), "--quiet"], capture_output=True, text=True, check=True)
    return float(r.stdout.strip().splitlines()[-1]), time.perf_counter() - t0


LINEAR = ("import resource, sys, time; from rotsins_mj import scenario; "
          "from rotsins_mj.evaluation.linear import predict_track; from rotsins_mj.pipeline import error_models; "
          "sc = scenario.load('voyage-30-day', hours=float(sys.argv[1])); m = error_models(sc, 0); "
          "r0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss; t0 = time.perf_counter(); "
          "rows = predict_track(sc, 'improved', m.sensors); "
          "print((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - r0) / 1024.0, time.perf_counter() - t0, len(rows))")


def linear_peak_mb(hours):
    """The linear model's peak above the process (MB), its wall (s) and rows, for ``hours`` of navigation."""
    r = subprocess.run([sys.executable, "-c", LINEAR, str(hours)], capture_output=True, text=True, check=True)
    mb, wall, rows = r.stdout.split()
    return float(mb), float(wall), int(rows)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, nargs="*", default=[0.5, 2.0])
    ap.add_argument("--linear-hours", type=float, nargs="*", default=[])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        rows = [(h, *peak_rss_mb(h, Path(d) / f"run{h}.h5")) for h in args.hours]
    for h, mb, wall in rows:
        print(f"{h:6g} h: peak RSS {mb:7.1f} MB  ({mb / rows[0][1]:.3f} x the {args.hours[0]:g} h run), wall {wall:.0f} s")
    for h in args.linear_hours:
        mb, wall, n = linear_peak_mb(h)
        print(f"linear model, voyage-30-day, {h:6g} h of navigation: {mb:7.1f} MB above the process, "
              f"{n} rows, {wall:.1f} s")


if __name__ == "__main__":
    main()
