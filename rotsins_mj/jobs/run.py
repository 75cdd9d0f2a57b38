"""The main job: one streaming pass of a scenario through physics, errors, every navigation scheme
and the evaluation, writing the run directory (its files: rotsins_mj.io.run_dir).
"""

import contextlib
import json
import os
import time
from datetime import datetime
from pathlib import Path

from ..evaluation.track import MotionWindow, SchemeTracks
from ..io import run_dir
from ..io.atomic import write_text_atomic
from ..io.dataset_format import playback_every
from ..io.dataset_writer import DatasetWriter, dataset_bytes
from ..io.playback import PlaybackWriter, playback_bytes
from ..io.streamed_h5 import check_free
from ..nav.linear import predict_track
from ..nav.navigation import Navigation
from ..nav.schemes import SCHEMES
from ..pipeline import Chain, drive, error_models, ideal_chunks
from ..scenario import from_dict
from . import report

MOTION_WINDOW_S = 1800.0       # the motion figure's window
MOTION_RATE_HZ = 10


def default_dir(scenario_name):
    """runs/<scenario>-<local timestamp>."""
    return Path("runs") / f"{scenario_name}-{datetime.now():%Y%m%d-%H%M%S}"


class _Reached:
    """The simulated time the stream has reached (s); a consumer."""

    def __init__(self, rate):
        self.rate, self.t = rate, 0.0

    def add(self, step):
        tr = step.truth
        self.t = (tr.i0 + len(tr) - 1) / self.rate


def run(scenario, out, seed=0, ideal=False, dataset=False, progress=True, workers=1, compress=False, off=(),
        playback=True):
    """Run ``scenario`` into the directory ``out`` (created; must be new or empty); return the summary.

    ``ideal`` switches every error term off and the initial errors too (the closure of the whole
    chain); ``off`` names error terms to switch off (sensors.error_models.TERMS); ``dataset``
    adds the full-rate dataset run.h5 (``compress``: with gzip); ``playback`` False skips
    playback.h5 (sweeps); ``workers`` > 1 runs the physics parallel in time on that many threads
    (the same stream). On any exception, KeyboardInterrupt included, the directory keeps
    INCOMPLETE and what was written.
    """
    if ideal:
        scenario = scenario.aligned()
    schemes = tuple(SCHEMES)
    off = "all" if ideal else tuple(off)
    check_free(Path(out),
               (dataset_bytes(scenario.n_epochs, schemes) if dataset and not compress else 0)
               + (playback_bytes(scenario.n_epochs, schemes, playback_every(scenario.imu_rate)) if playback else 0))
    out = run_dir.prepare(out)
    marker = out / run_dir.INCOMPLETE
    marker.write_text(f"run of {scenario.name} in progress; started {datetime.now():%Y-%m-%d %H:%M:%S}\n")
    models = error_models(scenario, seed, off)
    tracks = SchemeTracks(schemes, scenario.imu_rate, every=scenario.imu_rate)
    motion = MotionWindow(scenario, MOTION_WINDOW_S, MOTION_RATE_HZ)
    reached = _Reached(scenario.imu_rate)
    t0 = time.perf_counter()
    try:
        with contextlib.ExitStack() as files:
            writers = []
            if playback:
                writers.append(files.enter_context(PlaybackWriter(out / run_dir.PLAYBACK, scenario, seed, models.resolved,
                                                                  schemes, keep_partial=True)))
            if dataset:
                writers.append(files.enter_context(DatasetWriter(out / run_dir.DATASET, scenario, seed, models, schemes,
                                                                 keep_partial=True, compress=compress)))
            navigation = Navigation(scenario, schemes)
            chain = Chain([tracks, motion, *writers, reached], models.sensors, navigation)   # reached last: the
            # time every output holds
            drive(ideal_chunks(scenario, models, workers, progress), chain)
    except BaseException as exc:
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"failed ({type(exc).__name__})"
        marker.write_text(f"run of {scenario.name} {what} at {reached.t / 3600:.3f} h of "
                          f"{scenario.duration / 3600:g} h; the outputs here are partial\n")
        raise
    wall = time.perf_counter() - t0
    linear = {name: predict_track(scenario, name, models.sensors, models.resolved["encoder"]) for name in schemes}
    series = {name: t.series() for name, t in tracks.items()}
    run_dir.write_evaluation(out / run_dir.EVALUATION, series, linear, motion.array())
    stopped = {k: None if i is None else i / scenario.imu_rate for k, i in navigation.stopped_at().items()}
    summary = report.summary(scenario, seed, ideal, tracks, wall, off=[] if ideal else list(off), stopped=stopped)
    figures = report.figures(out, scenario, series, linear, motion.array())
    write_text_atomic(out / run_dir.SUMMARY, json.dumps(summary, indent=1, allow_nan=False))
    write_text_atomic(out / run_dir.REPORT, report.markdown(scenario, models, summary, linear, figures))
    marker.unlink()
    return summary


def run_resolved(table, source, out, seed):
    """A run of a resolved scenario table for a sweep's worker process (a Scenario holds functions
    and does not pickle), without its playback file: returns (summary, the worker's pid)."""
    return run(from_dict(table, source=source), out, seed=seed, playback=False, progress=False), os.getpid()
