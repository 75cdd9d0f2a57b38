"""The 72 h voyage (rotsins_mj.studies.voyage): issue 31's table of free inertial, damped and aided
navigation, single-axis four positions against dual-axis sixteen positions.

    python scripts/voyage.py [--hours 72] [--out runs/voyage] [--seed 0] [--threads N]

Writes OUT/results.json and OUT/report.md (the table and the linear budget of what remains) and
prints the table. An OUT that holds a report already is refused: choose another.
"""

import argparse
import sys
from pathlib import Path

from rotsins_mj.studies.voyage import markdown, study, write


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=72.0)
    ap.add_argument("--out", default="runs/voyage")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=None)
    a = ap.parse_args()
    out = Path(a.out)
    if (out / "report.md").exists():
        print(f"{out}: holds a report already; choose another --out", file=sys.stderr)
        return 2
    results = study(a.hours, a.seed, a.threads, progress=True)
    write(out, results)
    print(markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
