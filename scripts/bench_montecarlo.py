"""Members per minute of a Monte Carlo batch (rotsins dataset --monte-carlo), local pool and Dask
LocalCluster, against one member run alone (a plain `rotsins dataset`: its own physics).

    python scripts/bench_montecarlo.py [--scenario static-reversal] [--hours 0.05] [--members 6] [--workers 2]

A batch's wall time includes its one physics run (truth.h5) and the pool's start-up.
"""

import argparse
import tempfile
import time
from pathlib import Path

from rotsins_mj import scenario
from rotsins_mj.io.dataset_writer import DatasetWriter
from rotsins_mj.jobs.montecarlo import run_batch
from rotsins_mj.pipeline import error_models, stream


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="static-reversal")
    p.add_argument("--hours", type=float, default=0.05)
    p.add_argument("--members", type=int, default=6)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--nav", action="store_true", help="members carry every scheme's navigation")
    a = p.parse_args()
    sc = scenario.load(a.scenario, hours=a.hours)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        models = error_models(sc, 1)
        with DatasetWriter(tmp / "alone.h5", sc, 1, models) as w:
            for c in (s.chunk for s in stream(sc, models, schemes=())):
                w.write(c)
        rows.append(("one member alone (own physics)", 1, time.perf_counter() - t0))
        for label, kw in (("local pool", {"workers": a.workers}), ("Dask LocalCluster", {"dask_workers": a.workers})):
            t0 = time.perf_counter()
            run_batch(sc, tmp / label.replace(" ", "_"), a.members, base_seed=3, nav=a.nav,
                      report=lambda line: None, **kw)
            rows.append((f"{label}, {a.workers} workers, shared truth", a.members, time.perf_counter() - t0))
    print(f"{sc.name}, {a.hours:g} h per member{', with navigation' if a.nav else ''}")
    print("| how | members | wall, s | members per minute |\n| --- | --- | --- | --- |")
    for label, n, wall in rows:
        print(f"| {label} | {n} | {wall:.1f} | {60 * n / wall:.1f} |")


if __name__ == "__main__":
    main()
