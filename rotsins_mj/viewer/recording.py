"""What the viewer shows: a recorded run (run directory or dataset file) or a live run.

A :class:`Recording` answers two kinds of question: one epoch (the truth that poses the model and
the schemes' vehicle attitudes for the ghosts) and a window of the truth motion for the charts.
Both read only the rows asked for, from HDF5 (``H5Store``) or from the arrays a live run fills
(``LiveStore``): a 24 h run (17 million epochs) is never loaded whole, in the server or the
browser. The small tables (evaluation series, summary, scenario text) are read once, at opening.

Units: SI (s, rad, m); quaternions w-first, q_nb rotates the vehicle frame b to ENU.
"""

import threading
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..io import open_dataset
from ..io.dataset_reader import is_playback, open_playback
from ..io.run_dir import DATASET, PLAYBACK, RunDir
from ..rotations import dcm_to_euler, quat_to_dcm
from ..refusal import UserError, reason

#: The truth the model is posed with.
TRUTH = ("truth/q_nb", "truth/turntable_angle", "truth/mount")
MAX_CHART_POINTS = 4000      # rows of a whole-run chart sent to the browser


@dataclass
class Epoch:
    """One epoch: t (s), vehicle attitude q_nb (4,), turntable angles (k,) rad, mount (6,) m/rad,
    and each scheme's estimated q_nb (NaN where the scheme has none)."""

    t: float
    q_nb: np.ndarray
    turntable: float
    mount: np.ndarray
    nav: dict


@dataclass
class RunInfo:
    """A run's small tables: name, seed, scenario and error TOML text, summary.json (or None), and
    per scheme an evaluation series (M, 12): t_s and evaluation.track.TRACK_COLUMNS, thinned to
    MAX_CHART_POINTS."""

    name: str
    seed: int
    scenario_toml: str
    errors_toml: str
    summary: dict | None = None
    evaluation: dict = field(default_factory=dict)

    @property
    def nav_start(self):
        """When the navigation starts (s): the end of the scenario's self-alignment, 0 without one."""
        alignment = tomllib.loads(self.scenario_toml).get("alignment") if self.scenario_toml else None
        return 0.0 if alignment is None else alignment["duration_h"] * 3600.0


class H5Store:
    """Rows of a dataset's or a playback file's truth and navigation arrays, read on request
    (h5py slices); a dataset gives every epoch, a playback file every playback row.

    The file is opened and checked by the project's reader (``rotsins_mj.io.open_dataset`` or
    ``open_playback``), which refuses, in one line, anything that is not a finished file of the
    documented format.
    """

    done = True                                      # a file does not grow (LiveStore's does)
    error = None

    def __init__(self, path):
        self.path = Path(path)
        self.ds = open_playback(self.path) if is_playback(self.path) else open_dataset(self.path)
        self.axes = self.ds.axes                     # the turntable's, outer to inner
        self.rate = float(self.ds.rate)
        self.n = self.ds.n + 1
        self.schemes = tuple(s for s, v in self.ds.nav.items() if v.q_nb is not None)
        self.arrays = {"truth/q_nb": self.ds.truth.q_nb, "truth/turntable_angle": self.ds.truth.turntable_angle,
                       "truth/mount": self.ds.truth.mount,
                       **{f"nav/{s}/q_nb": self.ds.nav[s].q_nb for s in self.schemes}}
        for key in self.arrays:                      # a corrupt chunk at either end fails here
            self.rows(key, 0, 1), self.rows(key, self.n - 1, self.n)
        self.lock = threading.Lock()

    def rows(self, key, i0, i1, step=1):
        """Rows i0, i0 + step, .. below i1 of array ``key`` (a copy; HDF5 reads only the chunks
        that hold them)."""
        try:
            return self.arrays[key][i0:i1:step]
        except OSError as exc:
            raise UserError(f"{self.path}: corrupt HDF5 data in /{key} ({reason(exc)})") from None

    def info(self):
        a = self.ds.attrs
        return RunInfo(name=str(a["scenario_name"]), seed=int(a["seed"]), scenario_toml=str(a["scenario_toml"]),
                       errors_toml=str(a["errors_toml"]))


class LiveStore:
    """Rows of a run being simulated now, every ``keep``-th epoch, filled by a background thread.

    The store is a consumer of the run's Steps (``add``); ``run`` is called on the background
    thread with the store and drives the run into it (see viewer.app.live_recording). ``n``
    grows as chunks arrive, ``error`` holds the one-line message if the run stopped on one.
    The arrays are allocated for the whole run up front (untouched pages cost no memory).
    """

    def __init__(self, scenario, run, schemes, keep):
        self.rate = scenario.imu_rate / keep
        self.keep = keep
        self.axes = scenario.turntable.axes
        total = scenario.n_epochs // keep + 1
        self.schemes = tuple(schemes)
        widths = {"truth/q_nb": 4, "truth/turntable_angle": len(self.axes), "truth/mount": 6,
                  **{f"nav/{s}/q_nb": 4 for s in self.schemes}}
        self.arrays = {k: np.empty((total, w)) for k, w in widths.items()}
        self.n = 0
        self.error = None
        self.done = False
        self.lock = threading.Lock()
        self._thread = threading.Thread(target=self._fill, args=(run,), daemon=True)
        self._thread.start()

    def _fill(self, run):
        try:
            run(self)
        except UserError as exc:
            self.error = str(exc)
        except Exception as exc:                           # noqa: BLE001  shown in the page, not lost
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self.done = True

    def add(self, navigated):
        tr = navigated.truth
        self._put(tr.i0, {"truth/q_nb": tr.q_nb, "truth/turntable_angle": tr.turntable_angle,
                          "truth/mount": tr.mount})
        for s in self.schemes:
            self._put(navigated.nav[s].i0, {f"nav/{s}/q_nb": navigated.nav[s].q_nb})
        self.n = (tr.i0 + len(tr) - 1) // self.keep + 1

    def _put(self, i0, cols):
        first = -i0 % self.keep                      # first kept epoch of this chunk, relative
        for key, v in cols.items():
            kept = v[first::self.keep]
            j = (i0 + first) // self.keep
            self.arrays[key][j:j + len(kept)] = kept

    def rows(self, key, i0, i1, step=1):
        return self.arrays[key][i0:min(i1, self.n):step].copy()


class Recording:
    """A run to show, over a store (H5Store or LiveStore) and its RunInfo."""

    def __init__(self, store, info):
        self.store, self.info = store, info

    @property
    def schemes(self):
        return self.store.schemes

    @property
    def axes(self):
        """The turntable's axes, outer to inner."""
        return self.store.axes

    @property
    def duration(self):
        """Time of the last epoch available, s."""
        return max(self.store.n - 1, 0) / self.store.rate

    def index(self, t):
        """The epoch nearest to t (s), within the available ones."""
        return int(np.clip(round(t * self.store.rate), 0, max(self.store.n - 1, 0)))

    def epoch(self, t):
        """The Epoch nearest to t (s)."""
        i = self.index(t)
        with self.store.lock:
            row = {k: self.store.rows(k, i, i + 1)[0] for k in TRUTH}
            nav = {s: self.store.rows(f"nav/{s}/q_nb", i, i + 1)[0] for s in self.schemes}
        return Epoch(i / self.store.rate, row["truth/q_nb"], row["truth/turntable_angle"], row["truth/mount"], nav)

    def window(self, t0, t1, points):
        """Truth motion over [t0, t1] s at about ``points`` samples, read strided (a 24 h window
        touches each chunk once, never the whole arrays): dict of arrays t (s), roll, pitch, yaw
        (rad, the gimbal angles of C_nb = Rz(yaw) Rx(pitch) Ry(roll)), turntable angles (m, k) rad
        and rates (m, k) rad/s (the forward difference over one row of the store at each sample)."""
        i0, i1 = self.index(t0), self.index(t1) + 1
        step = max(1, (i1 - i0) // points)
        with self.store.lock:
            q = self.store.rows("truth/q_nb", i0, i1, step)
            a = self.store.rows("truth/turntable_angle", i0, i1, step)
            a_next = self.store.rows("truth/turntable_angle", i0 + 1, i1 + 1, step)
        a_next = np.concatenate([a_next, a[len(a_next):]])          # the last epoch has no next
        roll, pitch, yaw = dcm_to_euler(quat_to_dcm(q))
        t = (i0 + np.arange(len(q)) * step) / self.store.rate
        return {"t": t, "roll": roll, "pitch": pitch, "yaw": np.unwrap(yaw), "turntable": a,
                "rate": (a_next - a) * self.store.rate}


def open_recording(path):
    """A run directory (playback.h5, or run.h5 where it has no playback file; evaluation.h5,
    summary.json) or a dataset or playback file -> Recording.

    Raises UserError, one line naming the file: no such path, a directory without either or with
    the INCOMPLETE marker of an interrupted run, a file
    that is not HDF5 or is corrupt, a dataset without the truth the model is posed with, an
    unfinished run, a broken summary.json or evaluation.h5.
    """
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such run directory or dataset file")
    run = None
    if path.is_dir():            # its playback file; a run written before there were any: its run.h5
        full_only = (path / DATASET).is_file() and not (path / PLAYBACK).is_file()
        run = RunDir(path, need=DATASET if full_only else PLAYBACK)
        path = run.path / (DATASET if full_only else PLAYBACK)
    store = H5Store(path)
    info = store.info()
    if run is not None:
        info.summary = run.summary()
        info.evaluation = {scheme: series for scheme, (series, _) in run.evaluation(MAX_CHART_POINTS)[0].items()}
    return Recording(store, info)
