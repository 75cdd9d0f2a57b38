"""A run's physics on a local Dask cluster: speed against workers, and the client's memory against
the run's length, in one go (the same machine, minutes apart).

    python scripts/bench_cluster.py [--scenario swing-four-position] [--hours 1] [--workers 1 2]
        [--memory-hours 1 2] [--segment-s 300]

Speed: the IdealChunk stream (sim.parallel: physics and ideal IMU, no navigation) of ``--hours``
on one thread of this process (the baseline), then on a LocalCluster of N worker processes for
each N of ``--workers`` (``--scheduler local:N``); each wall time and its ratio to the baseline.
A cluster's start-up (its processes, their imports) is timed apart, and each cluster first streams
one short segment so that its workers have loaded the compiled kernels (from the package's
cache) before the timed stream.

Memory: the same stream on a LocalCluster of the largest N, consumed and dropped, for each run
length of ``--memory-hours``, each in a fresh process: the client's peak RSS (its own, not its
workers') and its ratio to the shortest run's. ``--segment-s`` fixes the cut for every length
(the default cut grows with the run up to 4 h), so that only the length differs.
"""

import argparse
import subprocess
import sys
import time

from rotsins_mj import scenario
from rotsins_mj.jobs.cluster import Cluster
from rotsins_mj.pipeline import error_models
from rotsins_mj.sim.parallel import parallel_ideal_stream, segment_length

SEED = 1
MEMORY = """
import resource, sys
from rotsins_mj import scenario
from rotsins_mj.jobs.cluster import Cluster
from rotsins_mj.pipeline import error_models
from rotsins_mj.sim.parallel import parallel_ideal_stream
name, hours, workers, segment_s = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
sc = scenario.load(name, hours=hours, alignment_hours=0)
models = error_models(sc, 1)
with Cluster(f"local:{workers}") as cluster:
    for c in parallel_ideal_stream(sc, models.resolved, 1, segment_s=segment_s, cluster=cluster):
        pass
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
"""


def stream_s(sc, models, **kw):
    """Wall time of the whole IdealChunk stream, consumed and dropped."""
    t0 = time.perf_counter()
    for _ in parallel_ideal_stream(sc, models.resolved, SEED, **kw):
        pass
    return time.perf_counter() - t0


def speed(name, hours, workers):
    sc = scenario.load(name, hours=hours, alignment_hours=0)
    warm = scenario.load(name, hours=60 / 3600, alignment_hours=0)
    models, warm_models = error_models(sc, SEED), error_models(warm, SEED)
    stream_s(warm, warm_models, threads=1)                                  # the kernels compiled or loaded
    base = stream_s(sc, models, threads=1)
    print(f"{name}, {hours:g} h ({sc.n_epochs} epochs, segments of {segment_length(sc):g} s), physics and ideal IMU")
    print("| how | start-up, s | stream wall, s | ratio to one thread |\n| --- | --- | --- | --- |")
    print(f"| one thread of this process (baseline) | - | {base:.1f} | 1.00 |")
    for n in workers:
        t0 = time.perf_counter()
        with Cluster(f"local:{n}") as cluster:
            start = time.perf_counter() - t0
            stream_s(warm, warm_models, cluster=cluster)
            wall = stream_s(sc, models, cluster=cluster)
        print(f"| LocalCluster, {n} worker process{'es' if n > 1 else ''} | {start:.1f} | {wall:.1f} | "
              f"{wall / base:.2f} |")


def memory(name, hours, workers, segment_s):
    rows = []
    for h in hours:
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", MEMORY, name, str(h), str(workers), str(segment_s)],
                           capture_output=True, text=True, check=True)
        rows.append((h, float(r.stdout.strip().splitlines()[-1]), time.perf_counter() - t0))
    print(f"\nthe client's peak RSS, LocalCluster of {workers} workers, segments of {segment_s:g} s")
    print("| run | segments | peak RSS, MB | ratio to the shortest | wall, s |\n| --- | --- | --- | --- | --- |")
    for h, mb, wall in rows:
        print(f"| {h:g} h | {round(h * 3600 / segment_s)} | {mb:.1f} | {mb / rows[0][1]:.3f} | {wall:.0f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="swing-four-position")
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--memory-hours", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--segment-s", type=float, default=300.0)
    a = ap.parse_args()
    speed(a.scenario, a.hours, a.workers)
    memory(a.scenario, a.memory_hours, max(a.workers), a.segment_s)


if __name__ == "__main__":
    main()
