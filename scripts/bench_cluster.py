"""A run's physics on a local Dask cluster: speed against workers, and the client's memory against
the run's length, in one go (the same machine, minutes apart).

    python scripts/bench_cluster.py [--scenario swing-four-position] [--hours 1] [--workers 1 2]
        [--memory-hours [1 2 ...]] [--segment-s 300]

Speed: the IdealChunk stream (sim.parallel: physics and ideal IMU, no navigation) of ``--hours``
on one thread of this process (the baseline), then on a LocalCluster of N worker processes for
each N of ``--workers`` (``--scheduler local:N``), measured between two runs on N threads of this
process (``--threads N``, the default's way); each wall time and its ratios to the baseline and to
the N threads around it (the machine's speed drifts: the two runs bracket it),
and the CPU time of the stream (this process's, and the workers' together), whose ratio to the
baseline's is the cluster's overhead whatever else the machine runs (the wall's ratio is not);
beside it Dask's own CPU while idle (heartbeats, the scheduler and the nannies in this process,
the workers' monitors), as a share of one core: the part of the overhead that grows with the wall.
A cluster's start-up is timed apart: its processes, and in each a 20 s stream on one thread (the
imports, the model, the compiled kernels loaded from the package's cache).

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
IDLE_S = 10.0                   # the idle cluster's CPU measured over this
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


def stream_s(sc, models, cluster=None, **kw):
    """Wall time and CPU time (this process's and ``cluster``'s workers') of the whole IdealChunk
    stream, consumed and dropped."""
    cpu0, t0 = _cpu_s(cluster), time.perf_counter()
    for _ in parallel_ideal_stream(sc, models.resolved, SEED, cluster=cluster, **kw):
        pass
    return time.perf_counter() - t0, _cpu_s(cluster) - cpu0


def _cpu_s(cluster):
    """CPU seconds of this process and of the cluster's workers so far."""
    workers = 0.0 if cluster is None else sum(cluster.client.run(time.process_time).values())
    return time.process_time() + workers


def warm(name):
    """In a worker (or here): a 20 s stream on one thread, its kernels compiled or loaded."""
    sc = scenario.load(name, hours=20 / 3600, alignment_hours=0)
    stream_s(sc, error_models(sc, SEED), threads=1)


def speed(name, hours, workers):
    sc = scenario.load(name, hours=hours, alignment_hours=0)
    models = error_models(sc, SEED)
    warm(name)
    base, base_cpu = stream_s(sc, models, threads=1)
    print(f"{name}, {hours:g} h ({sc.n_epochs} epochs, segments of {segment_length(sc):g} s), physics and ideal IMU")
    print("| how | start-up, s | stream wall, s | wall ratio to one thread | against N threads here, around it | "
          "CPU, s | CPU ratio | Dask idle, of a core |\n| --- | --- | --- | --- | --- | --- | --- | --- |")
    print(f"| one thread of this process (baseline) | - | {base:.1f} | 1.00 | - | {base_cpu:.1f} | 1.00 | - |")
    for n in workers:
        before = stream_s(sc, models, threads=n)
        t0 = time.perf_counter()
        with Cluster(f"local:{n}") as cluster:
            cluster.client.run(warm, name)
            start = time.perf_counter() - t0
            wall, cpu = stream_s(sc, models, cluster=cluster)
            cpu0 = _cpu_s(cluster)
            time.sleep(IDLE_S)
            idle = (_cpu_s(cluster) - cpu0) / IDLE_S
        after = stream_s(sc, models, threads=n)
        around = (before[0] + after[0]) / 2
        print(f"| {n} thread{'s' if n > 1 else ''} of this process (before, after) | - | {before[0]:.1f}, {after[0]:.1f} | "
              f"{around / base:.2f} | - | {before[1]:.1f}, {after[1]:.1f} | {(before[1] + after[1]) / 2 / base_cpu:.2f} | - |")
        print(f"| LocalCluster, {n} worker process{'es' if n > 1 else ''} | {start:.1f} | {wall:.1f} | "
              f"{wall / base:.2f} | {wall / around:.2f} | {cpu:.1f} | {cpu / base_cpu:.2f} | {100 * idle:.1f} % |")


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
    ap.add_argument("--memory-hours", type=float, nargs="*", default=[1.0, 2.0], help="none: no memory runs")
    ap.add_argument("--segment-s", type=float, default=300.0)
    a = ap.parse_args()
    speed(a.scenario, a.hours, a.workers)
    if a.memory_hours:
        memory(a.scenario, a.memory_hours, max(a.workers), a.segment_s)


if __name__ == "__main__":
    main()
