"""The main job: one streaming pass of a scenario through physics, errors, both navigation schemes
and the evaluation, writing the run directory.

A run directory holds:

    summary.json     the comparison (schema in rotsins_mj/schemas/summary.schema.json)
    report.md        the comparison table first, then the scenario, errors and figures
    *.png            attitude, velocity and position errors against time; the motion
    run.h5           the dataset of the run (rotsins_mj.dataset) with /nav/<scheme>/
    evaluation.h5    /<scheme>/series and /<scheme>/linear (M, 9): t_s, then
                     evaluate.TRACK_COLUMNS; /motion (K, 5): t_s, vehicle roll, pitch, heading,
                     turntable angle (rad), the first MOTION_WINDOW_S seconds at 10 Hz
    INCOMPLETE       present while the run is going and left if it is interrupted; the
                     dataset is then still run.h5.part. Finished runs do not have it.
"""

import contextlib
import json
import os
import time
from datetime import datetime
from pathlib import Path

import h5py
import numpy as np

from . import report
from .dataset import DatasetWriter
from .evaluate import TRACK_COLUMNS, Track, integrated_frame
from .nav.linear import predict_track
from .pipeline import Navigation, error_models, measured_stream
from .rotations import dcm_to_euler, heading, quat_to_dcm
from .scenario import from_dict
from .userror import UserError

SCHEMES = ("conventional", "improved")
MOTION_WINDOW_S = 1800.0       # the motion figure's window
MOTION_RATE_HZ = 10


def default_dir(scenario_name):
    """runs/<scenario>-<local timestamp>."""
    return Path("runs") / f"{scenario_name}-{datetime.now():%Y%m%d-%H%M%S}"


def prepare_dir(out):
    """Create the run directory; refuse one that already holds files."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UserError(f"{out}: already exists and is not an empty directory; choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create the run directory ({exc.strerror})") from None
    return out


class _Motion:
    """The truth's vehicle attitude and turntable angle over the first window, decimated."""

    def __init__(self, scenario):
        self.every = max(1, round(scenario.imu_rate / MOTION_RATE_HZ))
        self.end = round(min(MOTION_WINDOW_S, scenario.duration) * scenario.imu_rate)
        self.rate = scenario.imu_rate
        self.rows = []

    def add(self, truth):
        idx = np.arange(truth.i0, truth.i0 + len(truth.q_nb))
        keep = (idx % self.every == 0) & (idx <= self.end)
        if keep.any():
            roll, pitch, yaw = dcm_to_euler(quat_to_dcm(truth.q_nb[keep]))
            self.rows.append(np.column_stack([idx[keep] / self.rate, roll, pitch, heading(yaw),
                                              truth.turntable_angle[keep]]))

    def array(self):
        return np.concatenate(self.rows) if self.rows else np.empty((0, 5))


def _write_atomic(path, write):
    """write(tmp_path), then rename to path."""
    tmp = path.with_name(path.name + ".part")
    write(tmp)
    os.replace(tmp, path)


def run(scenario, out, seed=0, ideal=False, dataset=True, progress=True, workers=1, compress=False):
    """Run ``scenario`` into the directory ``out`` (created; must be new or empty); return the summary.

    ``ideal`` switches every error term off and the initial errors too (the closure of the whole
    chain); ``dataset`` False skips run.h5 (sweeps); ``workers`` > 1 runs the physics parallel
    in time on that many threads (the same stream); ``compress`` stores run.h5 with gzip. On
    any exception, KeyboardInterrupt
    included, the directory keeps INCOMPLETE and what was written.
    """
    if ideal:
        scenario = scenario.aligned()
    out = prepare_dir(out)
    marker = out / "INCOMPLETE"
    marker.write_text(f"run of {scenario.name} in progress; started {datetime.now():%Y-%m-%d %H:%M:%S}\n")
    models = error_models(scenario, seed, "all" if ideal else ())
    nav = Navigation(scenario, SCHEMES)
    tracks = {name: Track(scenario.imu_rate, every=scenario.imu_rate) for name in SCHEMES}
    motion = _Motion(scenario)
    writer = (DatasetWriter(out / "run.h5", scenario, seed, models, SCHEMES, keep_partial=True, compress=compress)
              if dataset else None)
    t0, done = time.perf_counter(), 0.0
    try:
        with writer or contextlib.nullcontext():
            for c in measured_stream(scenario, models, progress=progress, workers=workers):
                outs = nav.step(c)
                tr = c.ideal.truth
                for name, o in outs.items():
                    tracks[name].add(o.i0, o.q_nb, o.vel_enu, o.lla, tr, *integrated_frame(name, o, tr))
                motion.add(tr)
                if writer:
                    writer.write(c)
                    writer.write_nav(outs)
                done = (tr.i0 + len(tr.q_nb) - 1) / scenario.imu_rate
    except BaseException as exc:
        what = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"failed ({type(exc).__name__})"
        marker.write_text(f"run of {scenario.name} {what} at {done / 3600:.3f} h of "
                          f"{scenario.duration / 3600:g} h; the outputs here are partial\n")
        raise
    wall = time.perf_counter() - t0
    linear = {name: predict_track(scenario, name, models.sensors, models.resolved["encoder"]) for name in SCHEMES}
    series = {name: t.series() for name, t in tracks.items()}
    _write_atomic(out / "evaluation.h5", lambda p: _write_evaluation(p, series, linear, motion.array()))
    summary = report.summary(scenario, seed, ideal, tracks, wall)
    figures = report.figures(out, scenario, series, linear, motion.array())
    _write_atomic(out / "summary.json", lambda p: p.write_text(json.dumps(summary, indent=1, allow_nan=False)))
    _write_atomic(out / "report.md", lambda p: p.write_text(
        report.markdown(scenario, models.resolved, summary, linear, figures)))
    marker.unlink()
    return summary


def _write_evaluation(path, series, linear, motion):
    with h5py.File(path, "w") as f:
        for name in series:
            for k, v in (("series", series[name]), ("linear", linear[name])):
                f.create_dataset(f"{name}/{k}", data=v).attrs["columns"] = " ".join(("t_s",) + TRACK_COLUMNS)
        m = f.create_dataset("motion", data=motion)
        m.attrs["columns"] = "t_s roll_rad pitch_rad heading_rad turntable_angle_rad"


def run_resolved(table, source, out, seed, dataset):
    """A run of a resolved scenario table, for a worker process (a Scenario holds functions and
    does not pickle): returns (summary, the worker's pid)."""
    return run(from_dict(table, source=source), out, seed=seed, dataset=dataset, progress=False), os.getpid()
