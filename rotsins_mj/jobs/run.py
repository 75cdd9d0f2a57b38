"""The main job: one streaming pass of a scenario through physics, errors, every navigation scheme
and the evaluation, writing the run directory (its files: rotsins_mj.io.run_dir).
"""

import contextlib
import json
import os
import sys
import time
from datetime import datetime
from pathlib import Path

from ..evaluation.track import TRACK_COLUMNS, MotionWindow, SchemeTracks, TurntableLag
from ..io import run_dir
from ..io.atomic import write_text_atomic
from ..io.dataset_format import playback_every
from ..io.dataset_writer import DatasetWriter, scenario_bytes
from ..io.playback import PlaybackWriter, playback_bytes
from ..io.streamed_h5 import check_free
from ..evaluation.linear import predict_track, residual_errors
from ..sim.gravity_disturbance import at_site
from ..io.calibration_file import recorded_attrs
from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from ..scenario import from_dict
from . import report
from .interrupt import signal_name

MOTION_WINDOW_S = 1800.0       # the motion figure's window
MOTION_RATE_HZ = 10
#: Rows of a scheme's series the figures are drawn from at most (strided from evaluation.h5): every
#: 1 Hz row up to 277 h; 30 days every 3 s, which the figures' envelope (1000 bins of 43 min) draws alike.
FIGURE_ROWS = 1_000_000


def default_dir(scenario_name):
    """runs/<scenario>-<local timestamp>."""
    return Path("runs") / f"{scenario_name}-{datetime.now():%Y%m%d-%H%M%S}"


class _Reached:
    """The simulated time the stream has reached (s); a consumer."""

    def __init__(self, rate):
        self.rate, self.t = rate, 0.0

    def add(self, navigated):
        tr = navigated.truth
        self.t = (tr.i0 + len(tr) - 1) / self.rate


class RunOutputs:
    """One run directory being written: its consumers and writers, fed by a Pipeline of the run's
    sensors and navigation, and ``finish`` that writes the evaluation, summary, report and
    figures. Use as a context manager (the writers' files); on an exception the directory keeps
    INCOMPLETE and what was written. Several can share one physics pass (a sweep over keys that
    do not enter the physics). ``calibration`` (io.calibration_file.Calibration, checked against
    the scenario's model already) replaces the nominal compensation of every scheme's increments."""

    def __init__(self, scenario, out, seed, ideal, off, dataset=False, compress=False, playback=True,
                 calibration=None):
        self.sc, self.seed, self.ideal, self.calibration = scenario, seed, ideal, calibration
        self.off = "all" if ideal else tuple(off)
        self.schemes = schemes = scenario.schemes
        check_free(Path(out),
                   (scenario_bytes(scenario, schemes) if dataset and not compress else 0)
                   + (playback_bytes(scenario.n_epochs, schemes, playback_every(scenario.imu_rate),
                                     len(scenario.turntable.axes)) if playback else 0))
        self.out = run_dir.prepare(out)
        self.reached = _Reached(scenario.imu_rate)
        self.files = contextlib.ExitStack()
        self.writers = []
        self.marker = self.out / run_dir.INCOMPLETE
        self.marker.write_text(f"run of {scenario.name} in progress; started {datetime.now():%Y-%m-%d %H:%M:%S}\n")
        try:                                         # from here an exception (an interrupt) is marked
            self.models = error_models(scenario, seed, self.off, calibration)
            self.evaluation = run_dir.EvaluationWriter(self.out / run_dir.EVALUATION, schemes,
                                                       scenario.n_epochs // scenario.imu_rate + 1, keep_partial=True)
            columns = ("t_s",) + TRACK_COLUMNS
            self.tracks = SchemeTracks(schemes, scenario.imu_rate, every=scenario.imu_rate,
                                       stores={name: self.evaluation.rows(f"{name}/series", columns) for name in schemes})
            self.motion = MotionWindow(scenario, MOTION_WINDOW_S, MOTION_RATE_HZ)
            self.lag = TurntableLag(scenario, every=scenario.imu_rate, store=self.evaluation.rows(
                "turntable_lag", ["t_s"] + [f"lag_{a}_rad" for a in scenario.turntable.axes]))
            self.navigation = default_navigation(scenario, schemes)
            if playback:
                self.writers.append(self.files.enter_context(PlaybackWriter(
                    self.out / run_dir.PLAYBACK, scenario, seed, self.models.resolved, schemes, keep_partial=True)))
            if dataset:
                self.writers.append(self.files.enter_context(DatasetWriter(
                    self.out / run_dir.DATASET, scenario, seed, self.models, schemes, keep_partial=True,
                    compress=compress, attrs=recorded_attrs(calibration))))
        except BaseException:
            self.__exit__(*sys.exc_info())
            raise

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and hasattr(self, "evaluation"):
            self.evaluation.__exit__(exc_type, exc, tb)        # finish closes it otherwise
        try:
            self.files.__exit__(exc_type, exc, tb)
        except BaseException as closing:             # a writer that could not finish its file
            self._mark(closing)
            raise
        if exc_type is not None:
            self._mark(exc)
        return False

    def abandon(self, exc):
        """Give the run up unfinished (``exc``: why; another run of its pass failed): its
        evaluation file closed and removed (or kept partial after an interrupt), INCOMPLETE says so."""
        self.evaluation.__exit__(type(exc), exc, None)
        self._mark(exc)

    def _mark(self, exc):
        """INCOMPLETE says how and where the run stopped (``exc``: why)."""
        interrupted = isinstance(exc, KeyboardInterrupt)
        self.marker.write_text(f"run of {self.sc.name} {'interrupted' if interrupted else 'failed'} at "
                               f"{self.reached.t / 3600:.3f} h of {self.sc.duration / 3600:g} h "
                               f"({signal_name(exc) if interrupted else type(exc).__name__}); "
                               "the outputs here are partial\n")

    def pipeline(self):
        """The Pipeline that feeds this run's consumers (the time reached last: what every output holds)."""
        return Pipeline([self.tracks, self.motion, self.lag, *self.writers, self.reached], self.models.sensors,
                        self.navigation, self.models.compensation)

    def finish(self, wall):
        """Write the evaluation, summary, report and figures; remove INCOMPLETE; return the summary."""
        try:
            return self._finish(wall)
        except BaseException as exc:
            self.evaluation.__exit__(type(exc), exc, exc.__traceback__)     # a no-op once it is complete
            self._mark(exc)
            raise

    def _finish(self, wall):
        sc, models, out = self.sc, self.models, self.out
        lag, inits = self.lag.function(), self.navigation.initialisers
        known = models.compensation                  # what the increments got before any scheme
        aligned = None if sc.alignment is None else (inits, residual_errors(models.sensors, known)[:2])
        start = lambda init: {} if init.result is None else {"phi0": init.end_error,
                                                               "compensated": (init.gyro_bias, init.accel_bias)}
        linear = {name: predict_track(sc, name, models.sensors, lag, known=known,
                                      gravity_disturbance=at_site(sc, self.seed),
                                      **({} if sc.alignment is None else start(inits[name])))
                  for name in self.schemes}
        series = {name: t.store.read(FIGURE_ROWS) for name, t in self.tracks.items()}
        self.evaluation.finish(linear, self.motion.array(), sc.turntable.axes)
        stopped = {k: None if i is None else i / sc.imu_rate for k, i in self.navigation.stopped_at().items()}
        summary = report.summary(sc, self.seed, self.ideal, self.tracks, wall,
                                 off=[] if self.ideal else list(self.off), stopped=stopped, linear=linear,
                                 alignment=aligned, calibration=self.calibration)
        figures = report.figures(out, sc, series, linear, self.motion.array(),
                                 alignment=aligned)
        write_text_atomic(out / run_dir.SUMMARY, json.dumps(summary, indent=1, allow_nan=False))
        write_text_atomic(out / run_dir.REPORT, report.markdown(sc, models, summary, linear, figures))
        self.marker.unlink()
        return summary


def run(scenario, out, seed=0, ideal=False, dataset=False, progress=True, threads=None, compress=False, off=(),
        playback=True, calibration=None, cluster=None):
    """Run ``scenario`` into the directory ``out`` (created; must be new or empty); return the summary.

    ``ideal`` switches every error term off and the initial errors too (the closure of the whole
    chain); ``off`` names error terms to switch off (sensors.error_models.TERMS); ``dataset``
    adds the full-rate dataset run.h5 (``compress``: with gzip); ``playback`` False skips
    playback.h5; ``threads`` the physics' threads, parallel in time (default the cores available;
    the same bytes for any number: sim.parallel), or ``cluster`` (jobs.cluster.Cluster, connected)
    the Dask cluster its physics runs on; ``calibration`` a Calibration whose compensation
    replaces the nominal one (RunOutputs). On any exception, KeyboardInterrupt included, the
    directory keeps INCOMPLETE and what was written.
    """
    if ideal:
        scenario = scenario.aligned()
    t0 = time.perf_counter()
    with RunOutputs(scenario, out, seed, ideal, off, dataset, compress, playback, calibration) as r:
        feed(ideal_chunks(scenario, r.models, threads, progress, cluster=cluster), r.pipeline())
    return r.finish(time.perf_counter() - t0)


def run_resolved(table, source, out, seed, threads=None, progress=False, calibration=None):
    """A run of a resolved scenario table for a sweep's worker process (a Scenario holds functions
    and does not pickle; a Calibration does), on ``threads`` physics threads, without its playback
    file: returns (summary, the worker's pid)."""
    return (run(from_dict(table, source=source), out, seed=seed, playback=False, progress=progress, threads=threads,
                calibration=calibration), os.getpid())
