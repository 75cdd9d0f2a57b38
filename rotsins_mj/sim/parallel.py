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

The cut into segments depends on the scenario alone (segment_length), never on the thread
count, and each segment is simulated from its own start the same way on whichever thread runs
it: the stream's bytes are the same for every ``threads`` (tests/test_parallel.py), one thread
running the segments one after another. A run no longer than one segment is one segment from
step 0: the sequential stream to the bit. A longer one differs from the sequential stream at
rounding (the 1e-13 of tests/test_parallel.py).
"""

import os
import sys
import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor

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


class _Stopped(Exception):
    """A segment abandoned because its consumer stopped."""


def _segment(sc, errors, seed, start, stop, chunk, warmup_s, drive, stopped):
    """The IdealChunks of epochs start .. stop, as a list, and the joint positions on the knots
    within MARGIN of the segment's first and last knot, (head, tail); the physics carries the
    turntable errors of ``errors`` (a resolved [errors] table) and the gravity disturbance drawn
    from ``seed``, the drive
    starting from ``drive`` (a TurntableDrive.state, or None: from step 0); raises _Stopped at
    the first block after ``stopped`` (a threading.Event) is set."""
    with _LOADING:
        rig = open_rig(sc, errors)
    own = turntable_drive(sc, errors, seed)
    if drive is not None:
        own.resume(drive)
    sub = sc.substeps
    edges = {start * sub: [], stop * sub: []}

    def recorded(blocks):
        for b in blocks:
            if stopped.is_set():
                raise _Stopped
            for k, rows in edges.items():
                lo, hi = max(k - MARGIN - b.k0, 0), min(k + MARGIN + 1 - b.k0, len(b.qpos))
                if lo < hi:
                    rows.append(b.qpos[lo:hi])
            yield b

    blocks = physics.knots(sc, rig, MARGIN, chunk * sub, own, start * sub, stop * sub, warmup_s)
    chunks = list(IdealImu(sc, rig, chunk, seed=seed).run(recorded(blocks), start, stop))
    head, tail = (np.concatenate(rows) for rows in edges.values())
    return chunks, head, tail


def parallel_ideal_stream(scenario, errors, seed, threads=None, segment_s=None, chunk=CHUNK_EPOCHS,
                          progress=False, warmup_s=physics.WARMUP_S):
    """Yield the scenario's IdealChunks in order, as ideal_stream would with the turntable
    errors of ``errors`` (a resolved [errors] table) and the gravity disturbance drawn from
    ``seed``, the physics of
    ``threads`` segments (default default_threads) running at once (segments of ``segment_s``
    seconds, default segment_length, each warmed up for ``warmup_s``): the same bytes for
    every ``threads``."""
    threads = threads or default_threads()
    todo = deque(segments(scenario, segment_s or segment_length(scenario), chunk))
    stopped = threading.Event()
    lead = turntable_drive(scenario, errors, seed)     # walked from step 0
    pool = ThreadPoolExecutor(threads, thread_name_prefix="segment")
    with progress_bar(scenario, progress) as bar:
        inflight = deque()

        def submit():
            if todo:
                a, b = todo.popleft()
                drive = None
                if a > 0:
                    physics.fast_forward(scenario, lead, physics.warmup_start(scenario, a * scenario.substeps, warmup_s))
                    drive = lead.state()
                inflight.append((a, pool.submit(_segment, scenario, errors, seed, a, b, chunk, warmup_s, drive, stopped)))

        for _ in range(threads + 1):
            submit()
        tail = None
        try:
            while inflight:
                start, future = inflight.popleft()
                chunks, head, next_tail = future.result()
                if tail is not None and np.abs(head - tail).max() > CONVERGED:
                    stopped.set()
                    print(f"rotsins: the segment at {start / scenario.imu_rate:.0f} s did not converge in its "
                          f"{warmup_s:g} s warm-up (shared knots differ by {np.abs(head - tail).max():.1e}); "
                          "simulating the rest sequentially", file=sys.stderr)
                    yield from _sequential_from(scenario, errors, seed, start, chunk, bar)
                    return
                tail = next_tail
                submit()
                for c in chunks:
                    bar.update(len(c.imu) / scenario.imu_rate)
                    yield c
        finally:
            stopped.set()           # the running segments stop at their next block, not waited for
            pool.shutdown(wait=False, cancel_futures=True)


def _sequential_from(scenario, errors, seed, start, chunk, bar):
    """The fallback: the sequential stream from the run's start, yielding from epoch ``start``."""
    rig = open_rig(scenario, errors)
    for c in ideal_stream(scenario, rig, chunk, False, turntable_drive(scenario, errors, seed), seed=seed):
        if c.imu.i0 >= start:
            bar.update(len(c.imu) / scenario.imu_rate)
            yield c
