"""Parallel-in-time physics: the run cut into segments simulated at once on several cores.

The system is driven by profiles that are functions of absolute time, its servos and mount are
damped, and every random input of the physics (the turntable drive's rate noise) is a function
of the step index. So a segment started a warm-up early from the references of that time
(physics.knots) reproduces the sequential run's knots to rounding, and the IdealChunks of the
segments, taken in order, are the sequential stream (tests/test_parallel.py shows it including
the rate noise).

Segments go to a process pool; the stream yields them in order, with at most ``workers``
segments in flight, so memory stays bounded by a few segments whatever the run's length.
"""

import multiprocessing
from collections import deque
from concurrent.futures import ProcessPoolExecutor

from .pipeline import CHUNK_EPOCHS, error_models, ideal_stream, progress_bar
from .scenario import from_dict

SEGMENT_S = 1800.0          # simulated seconds per segment: a warm-up of 30 s costs 1.7 %


def segments(scenario, segment_s=SEGMENT_S, chunk=CHUNK_EPOCHS):
    """IMU epoch ranges [(start, stop), ...] covering the run, cut at whole chunks so that the
    chunks are the sequential run's."""
    n = scenario.n_epochs
    step = max(chunk, round(segment_s * scenario.imu_rate / chunk) * chunk)
    return [(a, min(a + step, n)) for a in range(0, n, step)]


def _segment(table, source, seed, off, start, stop, chunk):
    """Worker: the IdealChunks of epochs start .. stop, as a list."""
    sc = from_dict(table, source=source)
    models = error_models(sc, seed, off)
    return list(ideal_stream(sc, models.rig, chunk, False, models.drive, start, stop))


def parallel_ideal_stream(scenario, seed, off=(), workers=2, segment_s=SEGMENT_S, chunk=CHUNK_EPOCHS,
                          progress=False):
    """Yield the scenario's IdealChunks in order, as ideal_stream with the error models of
    (seed, off) would, the physics of ``workers`` segments running at once."""
    todo = deque(segments(scenario, segment_s, chunk))
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool, progress_bar(scenario, progress) as bar:
        inflight = deque()

        def submit():
            if todo:
                a, b = todo.popleft()
                inflight.append(pool.submit(_segment, scenario.resolved, scenario.source, seed, off, a, b, chunk))

        for _ in range(workers + 1):
            submit()
        try:
            while inflight:
                chunks = inflight.popleft().result()
                submit()
                for c in chunks:
                    bar.update(len(c.imu) / scenario.imu_rate)
                    yield c
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise
