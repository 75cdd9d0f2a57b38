"""A run directory, written by ``rotsins run`` (and per value by ``rotsins sweep``, without the
playback file) and read by ``compare`` and the viewer.

    summary.json     the comparison (schema: rotsins_mj/io/summary.schema.json)
    report.md        the comparison table first, then the scenario, errors and figures
    *.png            attitude, velocity and position errors against time; the motion
    playback.h5      the truth and each scheme's vehicle attitude at the playback rate (20 Hz): what
                     the viewer and the video show (rotsins_mj.io.playback)
    run.h5           only with --dataset: the full-rate dataset (rotsins_mj.io) with /nav/<scheme>/
    evaluation.h5    /<scheme>/series and /<scheme>/linear (M, 12): t_s, then
                     evaluation.track.TRACK_COLUMNS; /motion (K, 4 + k): t_s, vehicle roll, pitch,
                     heading, the k turntable axes' angles (rad), the motion window at its rate;
                     /turntable_lag (M, 1 + k): t_s, each axis's true minus commanded angle (rad)
                     at 1 Hz (evaluation.track.TurntableLag). Written as the run goes.
    INCOMPLETE       "in progress" while the run is going, left if it stops: "interrupted at
                     T h of D h (SIGNAL)", the files being written then still NAME.part, or
                     "failed at ... (Error)". Finished runs do not have it.
"""

import json
from pathlib import Path

import h5py
import numpy as np

from ..evaluation.track import TRACK_COLUMNS, VEHICLE_COLUMNS
from ..refusal import UserError, reason
from .streamed_h5 import StreamedH5

_ROWS_CHUNK = 4096                    # rows of an evaluation array per HDF5 chunk (400 kB for a series)

SUMMARY, REPORT, DATASET, EVALUATION, PLAYBACK, INCOMPLETE = ("summary.json", "report.md", "run.h5", "evaluation.h5",
                                                             "playback.h5", "INCOMPLETE")


def motion_columns(axes):
    """evaluation.h5's /motion columns for a turntable of ``axes``: one axis's angle is
    turntable_angle_rad, several are turntable_<axis>_rad each."""
    turn = ["turntable_angle_rad"] if len(axes) == 1 else [f"turntable_{a}_rad" for a in axes]
    return " ".join(["t_s", "roll_rad", "pitch_rad", "heading_rad", *turn])


def prepare(out):
    """Create a run directory; refuse one that already holds files."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UserError(f"{out}: already exists and is not an empty directory; choose another --out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{out}: cannot create the run directory ({exc.strerror})") from None
    return out


class RunDir:
    """A finished run directory; opening checks that it is one (one-line UserError otherwise)."""

    def __init__(self, path, need=SUMMARY):
        """``need``: the file that must be there (SUMMARY for a comparison, PLAYBACK for the viewer)."""
        self.path = d = Path(path)
        if not d.is_dir():
            raise UserError(f"{d}: not a run directory")
        if (d / INCOMPLETE).exists():
            raise UserError(f"{d}: the run did not finish, its outputs are incomplete "
                            f"({(d / INCOMPLETE).read_text().strip() or 'INCOMPLETE is there'})")
        if not (d / need).is_file():
            raise UserError(f"{d}: not a run directory (no {need} in it)" if need != SUMMARY else
                            f"{d}: no {SUMMARY}, not a finished run directory")

    def summary(self):
        """summary.json as a dict, or None if there is none."""
        p = self.path / SUMMARY
        if not p.is_file():
            return None
        try:
            return json.loads(p.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise UserError(f"{p}: not valid JSON ({exc})") from None

    def evaluation(self, max_rows=None):
        """read_evaluation of the run's evaluation.h5, or ({}, None) if there is none."""
        p = self.path / EVALUATION
        return read_evaluation(p, max_rows) if p.is_file() else ({}, None)


class EvaluationWriter(StreamedH5):
    """evaluation.h5 streamed (a StreamedH5): the consumers' rows appended as the run goes (each
    scheme's series, ``rows``; the turntable's lag), so that the command's memory stays flat
    whatever the run's length (30 days at 1 Hz are 2.6 million rows, 250 MB a scheme), then at the
    end (``finish``) the linear predictions and the motion. ``rows``: the rows a series expects at
    most, for the free-space check (twice: the linear prediction beside it)."""

    def __init__(self, path, schemes, rows, keep_partial=False):
        super().__init__(path, 2 * 8 * (1 + len(TRACK_COLUMNS)) * rows * len(schemes), keep_partial)
        self.expected, self.arrays = rows, {}             # the writer holds the arrays (StreamedH5._drop)

    def rows(self, key, columns):
        """A store of rows (evaluation.track.KeptRows's calls) in the resizable array ``key`` with
        ``columns`` (names)."""
        ds = self.f.create_dataset(key, shape=(0, len(columns)), maxshape=(None, len(columns)), dtype="f8",
                                   chunks=(max(1, min(self.expected, _ROWS_CHUNK)), len(columns)))
        ds.attrs["columns"] = " ".join(columns)
        self.arrays[key] = ds
        return _StoredRows(self, key)

    def finish(self, linear, motion, axes):
        """The linear predictions ({scheme: (K, 12)}) and the motion (K, 4 + k) of a turntable of
        ``axes``; then the file is complete (renamed from its .part)."""
        arrays = [(f"{name}/linear", rows, " ".join(("t_s",) + TRACK_COLUMNS)) for name, rows in linear.items()]
        for key, rows, columns in arrays + [("motion", motion, motion_columns(axes))]:
            self.arrays[key] = self.array(self.f, key, len(rows), rows.shape[1])
            self.arrays[key].attrs["columns"] = columns
            if len(rows):
                self.put(self.arrays[key], 0, rows)    # a write the machine refuses: put's one line
        self.__exit__(None, None, None)


class _StoredRows:
    """EvaluationWriter's array ``key`` as a store: ``append(rows)``, ``read(max_rows=None)`` (what
    it holds so far, strided to at most max_rows). It names the array, not holds it: a failed
    file's arrays must close with it (StreamedH5._drop)."""

    def __init__(self, writer, key):
        self.writer, self.key = writer, key

    def append(self, rows):
        ds = self.writer.arrays[self.key]
        n = ds.shape[0]
        ds.resize(n + len(rows), axis=0)
        self.writer.put(ds, n, rows)

    def read(self, max_rows=None):
        ds = self.writer.arrays[self.key]
        return ds[::max(1, -(-len(ds) // max_rows))] if max_rows and len(ds) else ds[()]


def read_evaluation(path, max_rows=None):
    """A run's evaluation.h5: ({scheme: (series, linear)}, motion), the series and predictions
    (M, 1 + len(TRACK_COLUMNS)) with columns t_s + TRACK_COLUMNS, the motion (K, 4 + k); with
    ``max_rows`` every array is read strided to at most that many rows. A file of a run made
    before the integrated frame's columns were kept (the vehicle's columns only) reads with those
    columns NaN. A file that is not one is a one-line UserError."""
    path = Path(path)
    width, vehicle = 1 + len(TRACK_COLUMNS), 1 + VEHICLE_COLUMNS

    def strided(ds):
        return ds[::max(1, -(-len(ds) // max_rows))] if max_rows else ds[()]

    def take(ds):
        rows = strided(ds)
        return rows if rows.shape[1] == width else np.pad(rows, ((0, 0), (0, width - vehicle)), constant_values=np.nan)

    try:
        with h5py.File(path, "r") as f:
            out = {}
            for scheme, g in f.items():
                if not isinstance(g, h5py.Group):
                    continue
                for k in ("series", "linear"):
                    if g[k].ndim != 2 or g[k].shape[1] not in (width, vehicle):
                        raise UserError(f"{path}: /{scheme}/{k} has shape {g[k].shape}, expected (M, {width}) "
                                        f"with columns t_s {' '.join(TRACK_COLUMNS)}")
                out[scheme] = (take(g["series"]), take(g["linear"]))
            return out, strided(f["motion"])
    except (OSError, KeyError) as exc:
        raise UserError(f"{path}: not a readable run evaluation ({reason(exc)})") from None


