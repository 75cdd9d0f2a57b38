"""A run's physics on a Dask cluster (rotsins_mj.jobs.cluster with sim.parallel): the threads'
bytes from a real LocalCluster of two worker processes, a worker SIGKILLed mid-run losing
nothing, and the addresses that cannot be had refused in one line with nothing written.

The streams compared are 20 min of swing-four-position with the turntable's rate noise, cut in
ten 2 min segments (the turntable leaving its first dwell at 300 s, inside the third): every
IdealChunk array bit for bit, no tolerance, since each segment is the same function of the same
arguments wherever it runs.
"""

import dataclasses
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ROTSINS, cli
from rotsins_mj import scenario
from rotsins_mj.pipeline import error_models
from rotsins_mj.sim.parallel import parallel_ideal_stream, segments

pytestmark = pytest.mark.dask
SEGMENT_S = 120
SEED = 5


@pytest.fixture(scope="module")
def run():
    """The scenario, its error models and its stream on two threads of this process."""
    sc = scenario.load("swing-four-position", hours=20 / 60, alignment_hours=0)
    models = error_models(sc, SEED)
    assert len(segments(sc, SEGMENT_S)) == 10
    threads = list(parallel_ideal_stream(sc, models.resolved, SEED, threads=2, segment_s=SEGMENT_S))
    assert np.abs(threads[-1].truth.drive).max() > 0          # the rate noise is in the compared stream
    return sc, models, threads


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("dask.distributed")
    from rotsins_mj.jobs.cluster import Cluster
    with Cluster("local:2") as c:
        yield c


def _assert_same_bytes(one, two):
    assert [c.imu.i0 for c in one] == [c.imu.i0 for c in two]
    for a, b in zip(one, two):
        for src in ("imu", "truth"):
            for f in dataclasses.fields(getattr(a, src)):
                x, y = getattr(getattr(a, src), f.name), getattr(getattr(b, src), f.name)
                assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (src, f.name, a.imu.i0)


def test_segments_on_a_local_cluster_are_the_threads_bytes(run, cluster):
    """Two worker processes, each with the package's numba cache of this process (one cache per
    source hash, shared); the stream is the threads' bit for bit."""
    sc, models, threads = run
    assert cluster.slots == 2 and len(set(cluster.worker_pids().values()) | {os.getpid()}) == 3
    caches = cluster.client.run(lambda: os.environ.get("NUMBA_CACHE_DIR"))
    assert set(caches.values()) == {os.environ["NUMBA_CACHE_DIR"]}
    _assert_same_bytes(threads, list(parallel_ideal_stream(sc, models.resolved, SEED, segment_s=SEGMENT_S,
                                                           cluster=cluster)))


def test_the_command_keeps_nothing_of_its_finished_tasks(cluster):
    """Tasks submitted one after another, as a run's segments are, leave nothing behind in the
    command's process (the client and a local cluster's scheduler): 200 tasks of a 100 kB
    argument each grow its traced memory by under 2 MB (measured 0.7 MB). distributed's
    developer logs, left on, keep every task's pickled arguments, in the client's stream and in
    the scheduler's, until 1000 batches are full: 42 MB here."""
    import tracemalloc
    arg = {"payload": "x" * 100_000}
    cluster.submit(len, arg).result()
    tracemalloc.start()
    try:
        for _ in range(200):
            assert cluster.submit(len, arg).result() == 1
        time.sleep(0.5)
        grown = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    assert grown < 2e6, grown


@pytest.mark.slow          # a cluster of its own, a worker restarted beside the ten segments: about 30 s
def test_a_worker_killed_mid_run_loses_nothing(run):
    """A LocalCluster this test starts, addressed as --scheduler tcp://HOST:PORT would be: once
    the first segment's chunks arrive, a worker that has a segment assigned (running or queued
    on it) is SIGKILLed; Dask runs its segments again on a worker alive (its nanny restarts it),
    and the completed stream is the threads' bit for bit."""
    dd = pytest.importorskip("dask.distributed")
    from rotsins_mj.jobs.cluster import Cluster
    sc, models, threads = run
    with dd.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as local, \
            Cluster(local.scheduler_address) as cluster:
        assert local.scheduler_address.startswith("tcp://") and cluster.slots == 2
        stream = parallel_ideal_stream(sc, models.resolved, SEED, segment_s=SEGMENT_S, cluster=cluster)
        got = [next(stream)]
        busy = [w for w, keys in cluster.client.processing().items() if keys]
        assert busy, "no segment running when the first one came back"
        pid = cluster.worker_pids()[busy[0]]
        os.kill(pid, signal.SIGKILL)
        got += list(stream)
        assert pid not in cluster.worker_pids().values()
    _assert_same_bytes(threads, got)


def test_a_dataset_on_local_workers_is_the_threads_dataset(tmp_path):
    """rotsins dataset --scheduler local:2 against the same command on this process's threads:
    every array of the two files equal (72 s of swing-four-position: one segment)."""
    pytest.importorskip("dask.distributed")
    h5py = pytest.importorskip("h5py")
    files = [tmp_path / "threads.h5", tmp_path / "cluster.h5"]
    for f, extra in zip(files, ([], ["--scheduler", "local:2"])):
        r = cli("dataset", "swing-four-position", "--hours", 0.02, "--alignment-hours", 0, "--out", f, "--quiet", *extra)
        assert r.returncode == 0, r.stderr
    arrays = []
    for f in files:
        with h5py.File(f, "r") as h:
            found = {}
            h.visititems(lambda name, obj: found.__setitem__(name, obj[()]) if isinstance(obj, h5py.Dataset) else None)
            arrays.append(found)
    assert arrays[0].keys() == arrays[1].keys() and "imu/dtheta" in arrays[0]
    for name, x in arrays[0].items():
        assert np.array_equal(x, arrays[1][name]), name


@pytest.mark.parametrize("args, words", [
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler tcp://127.0.0.1:9: cannot reach the Dask scheduler"),
    (["--scheduler", "local:0"], "--scheduler local:0: local:N takes N from 1 to 1024"),
    (["--scheduler", "127.0.0.1:8786"], "--scheduler 127.0.0.1:8786: give tcp://HOST:PORT"),
    (["--scheduler", "local:2", "--threads", "2"], "--threads and --scheduler: give one"),
])
def test_a_scheduler_that_cannot_be_had_is_one_line_and_nothing_written(tmp_path, args, words):
    """run and a single dataset: exit 2, one line, neither the run directory nor the dataset
    (nor its .part) made."""
    pytest.importorskip("dask.distributed")
    out = tmp_path / "out"
    commands = [["run", "swing-four-position", "--hours", 0.01, "--out", out, "--quiet", *args]]
    if "--threads" not in args:
        commands.append(["dataset", "swing-four-position", "--hours", 0.01, "--out", out, "--quiet", *args])
    for command in commands:
        r = cli(*command)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and words in lines[0], r.stderr
        assert list(tmp_path.iterdir()) == []


@pytest.mark.slow          # the physics kernels compiled from nothing: about a minute under load
def test_workers_sharing_an_empty_cache_compile_the_kernels_once(tmp_path, monkeypatch):
    """A LocalCluster of two workers started on an empty numba cache directory (inherited from
    this process's environment), four 1 min segments: both workers make chunks, and the IdealImu
    kernel is compiled by one of them only (numba's cache misses), the other loading it."""
    pytest.importorskip("dask.distributed")
    from rotsins_mj.jobs.cluster import Cluster
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    sc = scenario.load("swing-four-position", hours=4 / 60, alignment_hours=0)
    models = error_models(sc, SEED)

    def stats():
        from rotsins_mj.sim import ideal_imu
        st = ideal_imu._kernel.stats
        return len(ideal_imu._kernel.signatures), sum(st.cache_misses.values()), os.environ["NUMBA_CACHE_DIR"]

    with Cluster("local:2") as cluster:
        assert len(list(parallel_ideal_stream(sc, models.resolved, SEED, segment_s=60, cluster=cluster))) > 4
        per_worker = list(cluster.client.run(stats).values())
    assert all(n == 1 and cache == str(tmp_path / "numba") for n, _, cache in per_worker), per_worker
    assert sorted(misses for _, misses, _ in per_worker) == [0, 1], per_worker


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow          # a scheduler and a worker of their own, and a run under way: about 40 s
def test_a_scheduler_lost_mid_run_is_one_line(tmp_path):
    """rotsins run on a scheduler and a worker started as `dask scheduler` and `dask worker`
    would be; the scheduler SIGKILLed once the run's outputs are open: the run ends with one
    line (exit 2) saying the cluster lost a task, its INCOMPLETE saying it failed."""
    pytest.importorskip("dask.distributed")
    address = f"tcp://127.0.0.1:{_free_port()}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", address.rsplit(":", 1)[1], "--no-dashboard"], **quiet)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
                               "--no-dashboard"], **quiet)
    out = tmp_path / "run"
    try:
        run = subprocess.Popen(ROTSINS + ["run", "static-reversal", "--hours", "0.5", "--quiet", "--scheduler", address,
                                          "--out", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 300
        while not (out / "INCOMPLETE").exists():
            assert run.poll() is None and time.monotonic() < deadline, run.communicate()
            time.sleep(0.2)
        time.sleep(2.0)
        scheduler.kill()
        _, err = run.communicate(timeout=120)
    finally:
        for p in (worker, scheduler):
            p.kill()
            p.wait()
    lines = err.strip().splitlines()
    says = f"--scheduler {address}: the Dask cluster lost a task"
    assert run.returncode == 2 and len(lines) == 1 and says in lines[0], err
    assert "failed at" in (out / "INCOMPLETE").read_text() and not (out / "summary.json").exists()
