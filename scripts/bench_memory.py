"""Peak resident memory of `rotsins dataset` against run length (constant memory by streaming).

    python scripts/bench_memory.py [--hours 0.5 2]

Each run is a fresh process; prints its peak RSS and the ratio to the shortest run.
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


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, nargs="+", default=[0.5, 2.0])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        rows = [(h, *peak_rss_mb(h, Path(d) / f"run{h}.h5")) for h in args.hours]
    base = rows[0][1]
    for h, mb, wall in rows:
        print(f"{h:6g} h: peak RSS {mb:7.1f} MB  ({mb / base:.3f} x the {args.hours[0]:g} h run), wall {wall:.0f} s")


if __name__ == "__main__":
    main()
