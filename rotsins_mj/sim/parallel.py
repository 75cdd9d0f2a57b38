"""Parallel-in-time physics: the run cut into segments simulated at once on several cores.

The system is driven by profiles that are functions of absolute time, its servos and mount are
damped, and every random input of the physics (the turntable drive's rate noise) is a function
of the step index. So a segment started a warm-up early from the references of that time
(physics.knots) reproduces the sequential run's knots to rounding, and the IdealChunks of the
segments, taken in order, are the sequential stream (tests/test_parallel.py shows it including
the rate noise). The drive's noise state at each warm-up's start comes from one lead drive
walked from step 0 as the segments are submitted: the sequential run's state to the bit, each
stretch of noise iterated once (a segment fast-forwarding its own drive would iterate the
drive's 4e6-step memory again for each of a 24 h run's 48 segments).

Each segment also returns its joint positions on the MARGIN knots either side of its start and
of its end; consecutive segments share those knots, and they must agree to CONVERGED. If they do
not (a warm-up that did not converge: a model with slow or undamped modes), the stream says so
on stderr and simulates the rest sequentially from the run's start, yielding from where the
segments stopped: the same stream, at sequential speed.

Segments run on threads of this process: MuJoCo's rollout and the compiled kernels (numba,
nogil) release the GIL, so the threads step on separate cores while the consumer navigates,
and a segment's chunks reach the consumer as they are, with no copy (processes cost each
segment a pickle of its 86 MB through a pipe and each worker its own start-up). The stream
yields the segments in order, with at most ``threads + 1`` in flight, so memory stays bounded
by a few segments whatever the run's length; if the consumer stops (an error, a signal), the
running segments stop at their next block, and the stream does not wait for them: a segment
may be in a numba compilation, tens of seconds on a loaded machine, before its next block.

On a Dask cluster (``cluster``, a jobs.cluster.Cluster) each segment is a task on a worker
process instead: the same function on the same arguments (the drive's state from the lead
walked here), so the same bytes (on workers whose CPU and software are this machine's: numba
compiles for each host's CPU). A task returns its segment's IdealChunks, not its knots: the
knots are 5 physics steps of 10 joint positions an epoch (the swing table's model), against 28
numbers an epoch in the chunks, and the chunks spare this process the IdealImu's work. A
result stays on its worker until the stream reaches it; the stream fetches one segment at a
time (81 MB pickled for a 1800 s segment at 200 Hz) and lets each chunk go as it is consumed,
with at most ``slots + 1`` segments in flight, so this process's memory does not grow with the
run's length; once a segment is consumed, the C library is told to give the heap's free pages
back (_give_back_freed), so that its resident size follows what it holds. A worker lost mid-run
(killed, its machine gone) loses nothing: Dask runs its segments again on another worker, from
the same arguments, and they give the same bytes.
Workers on one machine share the numba cache (the package's, keyed by the sources' hash): the
first to make a chunk compiles the kernels, holding a lock in the cache directory, and the
others load them after it (_compiling_once).

The cut into segments depends on the scenario alone (segment_length), never on the thread
count, and each segment is simulated from its own start the same way on whichever thread runs
it: the stream's bytes are the same for every ``threads`` (tests/test_parallel.py), one thread
running the segments one after another. A run no longer than one segment is one segment from
step 0: the sequential stream to the bit. A longer one differs from the sequential stream at
rounding (the 1e-13 of tests/test_parallel.py).
"""

import contextlib
import ctypes
import os
import sys
import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..chunks import CHUNK_EPOCHS
from . import physics
from .disturbances import turntable_drive
from .ideal_imu import MARGIN, IdealImu
from .model import open_rig
from .sequential import ideal_stream, progress_bar

SEGMENT_S = (300.0, 1800.0)     # simulated seconds per segment: the 10 s warm-up costs 3.3-0.6 %
PER_RUN = 8                     # segments a run is cut into, as far as SEGMENT_S allows
CONVERGED = 1e-14               # rad or m: shared knots of two segments agree to this (rounding is 1e-16)


def default_threads():
    """The physics threads by default: the cores this process may run on."""
    return len(os.sched_getaffinity(0))


def segment_length(scenario):
    """Seconds per segment: a PER_RUN-th of the run, within SEGMENT_S; the scenario's alone, so
    that the stream's bytes do not depend on the thread count.

    Eight segments are four per thread on 2 threads (the cut the parallel stream had there), so
    the last ones overlap the navigation, and one per thread on 8; a 24 h run has 48 of 30 min,
    six per thread on 8. Shorter than 300 s the 10 s warm-up would cost more than 3.3 % of a
    thread's physics; longer than 1800 s a segment's chunks (86 MB) held in flight would grow
    the memory with no gain (0.6 %)."""
    return min(max(scenario.duration / PER_RUN, SEGMENT_S[0]), SEGMENT_S[1])


def segments(scenario, segment_s, chunk=CHUNK_EPOCHS):
    """IMU epoch ranges [(start, stop), ...] covering the run, cut at whole chunks so that the
    chunks are the sequential run's."""
    n = scenario.n_epochs
    step = max(chunk, round(segment_s * scenario.imu_rate / chunk) * chunk)
    return [(a, min(a + step, n)) for a in range(0, n, step)]


_LOADING = threading.Lock()     # MJCF parsing, one thread at a time (MuJoCo does not promise more)


_COMPILED = threading.Event()   # this process has made a chunk: its physics kernels are compiled or loaded
COMPILE_LOCK = "compile.lock"   # in the numba cache directory


@contextlib.contextmanager
def _compiling_once():
    """Around a process's first chunk (where the physics kernels compile, or load from the cache):
    an exclusive lock on COMPILE_LOCK in the numba cache directory, so that the processes sharing
    the cache (a Dask cluster's workers on one machine) compile the kernels once, the first to
    come, and the others load them after it instead of compiling them each at once (a minute
    each under load). Nothing once this process has made a chunk, nor where the directory cannot
    be written or the system has no flock."""
    if _COMPILED.is_set():
        yield
        return
    try:
        import fcntl
        cache = Path(os.environ["NUMBA_CACHE_DIR"])
        cache.mkdir(parents=True, exist_ok=True)
        lock = open(cache / COMPILE_LOCK, "a")
    except (ImportError, KeyError, OSError):
        yield
        return
    with lock:
        fcntl.flock(lock, fcntl.LOCK_EX)        # released as the file closes
        yield
    _COMPILED.set()


_MALLOC_TRIM = getattr(ctypes.CDLL(None), "malloc_trim", None)     # glibc's; None elsewhere


def _give_back_freed():
    """The heap's free pages given back to the system (glibc's malloc_trim(0); nothing where
    the C library has none): a segment's chunks (86 MB at 30 min) are freed as they are
    consumed, and glibc keeps what is freed, so that the command's resident size rose to its
    largest transient (two segments held at once) and stayed there."""
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


class _Stopped(Exception):
    """A segment abandoned because its consumer stopped."""


def _segment(sc, errors, seed, start, stop, chunk, warmup_s, drive, stopped=None):
    """The IdealChunks of epochs start .. stop, as a list, and the joint positions on the knots
    within MARGIN of the segment's first and last knot, (head, tail); the physics carries the
    turntable errors of ``errors`` (a resolved [errors] table) and the gravity disturbance drawn
    from ``seed``, the drive
    starting from ``drive`` (a TurntableDrive.state, or None: from step 0); raises _Stopped at
    the first block after ``stopped`` (a threading.Event, or None: never) is set."""
    with _LOADING:
        rig = open_rig(sc, errors)
    own = turntable_drive(sc, errors, seed)
    if drive is not None:
        own.resume(drive)
    sub = sc.substeps
    edges = {start * sub: [], stop * sub: []}

    def recorded(blocks):
        for b in blocks:
            if stopped is not None and stopped.is_set():
                raise _Stopped
            for k, rows in edges.items():
                lo, hi = max(k - MARGIN - b.k0, 0), min(k + MARGIN + 1 - b.k0, len(b.qpos))
                if lo < hi:
                    rows.append(b.qpos[lo:hi])
            yield b

    blocks = physics.knots(sc, rig, MARGIN, chunk * sub, own, start * sub, stop * sub, warmup_s)
    made = IdealImu(sc, rig, chunk, seed=seed).run(recorded(blocks), start, stop)
    with _compiling_once():
        chunks = [next(made)]
    chunks += made
    head, tail = (np.concatenate(rows) for rows in edges.values())
    return chunks, head, tail


class _Threads:
    """Segments on ``threads`` threads of this process; ``cancel`` makes the running ones stop
    at their next block and does not wait for them."""

    def __init__(self, threads):
        self.slots = threads
        self.stopped = threading.Event()
        self.pool = ThreadPoolExecutor(threads, thread_name_prefix="segment")

    def submit(self, fn, *args):
        return self.pool.submit(fn, *args, stopped=self.stopped)

    def cancel(self, futures):
        self.stopped.set()
        self.pool.shutdown(wait=False, cancel_futures=True)


def parallel_ideal_stream(scenario, errors, seed, threads=None, segment_s=None, chunk=CHUNK_EPOCHS,
                          progress=False, warmup_s=physics.WARMUP_S, cluster=None):
    """Yield the scenario's IdealChunks in order, as ideal_stream would with the turntable
    errors of ``errors`` (a resolved [errors] table) and the gravity disturbance drawn from
    ``seed``, the physics of
    ``threads`` segments (default default_threads) running at once (segments of ``segment_s``
    seconds, default segment_length, each warmed up for ``warmup_s``), or of ``cluster``'s
    slots on a Dask cluster (jobs.cluster.Cluster; ``threads`` unused): the same bytes for
    every ``threads`` and every cluster."""
    pool = _Threads(threads or default_threads()) if cluster is None else cluster
    todo = deque(segments(scenario, segment_s or segment_length(scenario), chunk))
    lead = turntable_drive(scenario, errors, seed)     # walked from step 0
    with progress_bar(scenario, progress) as bar:
        inflight = deque()

        def submit():
            if todo:
                a, b = todo.popleft()
                drive = None
                if a > 0:
                    physics.fast_forward(scenario, lead, physics.warmup_start(scenario, a * scenario.substeps, warmup_s))
                    drive = lead.state()
                inflight.append((a, pool.submit(_segment, scenario, errors, seed, a, b, chunk, warmup_s, drive)))

        for _ in range(pool.slots + 1):
            submit()
        tail = None
        try:
            while inflight:
                start, future = inflight.popleft()
                chunks, head, next_tail = future.result()
                del future                  # the segment released where it was made
                if tail is not None and np.abs(head - tail).max() > CONVERGED:
                    pool.cancel([f for _, f in inflight])
                    print(f"rotsins: the segment at {start / scenario.imu_rate:.0f} s did not converge in its "
                          f"{warmup_s:g} s warm-up (shared knots differ by {np.abs(head - tail).max():.1e}); "
                          "simulating the rest sequentially", file=sys.stderr)
                    yield from _sequential_from(scenario, errors, seed, start, chunk, bar)
                    return
                tail = next_tail
                submit()
                chunks.reverse()
                while chunks:               # each chunk let go as it is consumed
                    c = chunks.pop()
                    bar.update(len(c.imu) / scenario.imu_rate)
                    yield c
                _give_back_freed()
        finally:
            pool.cancel([f for _, f in inflight])     # the running segments stop, not waited for


def _sequential_from(scenario, errors, seed, start, chunk, bar):
    """The fallback: the sequential stream from the run's start, yielding from epoch ``start``."""
    rig = open_rig(scenario, errors)
    for c in ideal_stream(scenario, rig, chunk, False, turntable_drive(scenario, errors, seed), seed=seed):
        if c.imu.i0 >= start:
            bar.update(len(c.imu) / scenario.imu_rate)
            yield c
