"""Reading datasets: ``rotsins_mj.io.open_dataset(path)`` checks a file against the format
(:mod:`rotsins_mj.io.dataset_format`, docs/dataset-format.md) and returns typed views over it.

The views hold h5py datasets, not arrays: nothing is read until sliced (``ds.imu.dtheta[i:j]``),
so a 24 h file opens in milliseconds and streams in constant memory. A file that is not a
finished dataset of this schema is refused with a one-line UserError: still named .part, or
``complete`` not True (the run was interrupted), not HDF5 or truncated, a schema_version it does
not read, a missing attribute, group or array, or an array of the wrong shape or type. A file of
schema_version 1 (single-axis, its turntable arrays 1-D) reads as one of one axis z: its views
give those arrays as one column (N + 1, 1), as a file of today holds them; a file of before
schema_version 4 reads as one without aiding sensors.
"""

from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from .dataset_format import (AIDING_SERIES, ENCODER_ERRORS, LAYOUT, NAV_FIELDS, PLAYBACK_LAYOUT, PLAYBACK_READS, READS,
                             ROOT_ATTRS, aiding_layout, axes_of, in_version, nav_fields, rows, shape)
from ..chunks import AidingSeries, IdealChunk, Increments, Truth
from ..sensors.error_models import CONSTANTS, SERIES, TRIADS
from ..sensors.unit import DRAWS
from ..refusal import UserError, reason


class OneColumn:
    """A 1-D dataset of a file of before several turntable axes, read as one column: slices give
    what the dataset's rows give, each row a (1,) column (h5py-like: shape, dtype, len, slicing)."""

    def __init__(self, ds):
        self.ds = ds
        self.shape, self.dtype, self.ndim = ds.shape + (1,), ds.dtype, 2

    def __len__(self):
        return len(self.ds)

    def __getitem__(self, idx):
        idx = idx if isinstance(idx, tuple) else (idx,)
        rows = np.asarray(self.ds[idx[0] if idx else ()])[..., None]
        return rows[(Ellipsis,) + idx[1:]] if len(idx) > 1 else rows


def _turntable_array(f, path, version):
    """The array at ``path`` of an open file: as stored, or as OneColumn where a version-1 file
    stores one of the turntable's arrays 1-D."""
    return OneColumn(f[path]) if version == 1 and f[path].ndim == 1 else f[path]


@dataclass(frozen=True)
class IncrementsView:
    """Increments over the N intervals, s-frame: dtheta (N, 3) rad, dvel (N, 3) m/s."""

    dtheta: h5py.Dataset
    dvel: h5py.Dataset


@dataclass(frozen=True)
class TruthView:
    """Truth at the N + 1 epochs, at the IMU sensor site (see :class:`rotsins_mj.chunks.Truth`):
    turntable_angle and drive (N + 1, k); gravity_disturbance (N + 1, 3) m/s^2 ENU, None in a
    file of before schema_version 4 (normal gravity)."""

    q_ns: h5py.Dataset
    q_nb: h5py.Dataset
    vel_enu: h5py.Dataset
    lla: h5py.Dataset
    turntable_angle: h5py.Dataset
    mount: h5py.Dataset
    drive: h5py.Dataset
    gravity_disturbance: h5py.Dataset | None = None


@dataclass(frozen=True)
class TriadErrorsView:
    """A triad's realized errors: per interval bias (rate), white and quantization (increment);
    per run matrix (3, 3), scale_asym (3,), bias_fixed (3,); the accelerometers' quadratic (3,)
    s^2/m, lever_arms (3, 3) m (row i accelerometer i from the IMU site, in s), time_skew () s
    (None for the gyros, and in a file of before schema_version 3)."""

    bias: h5py.Dataset
    white: h5py.Dataset
    quantization: h5py.Dataset
    matrix: h5py.Dataset
    scale_asym: h5py.Dataset
    bias_fixed: h5py.Dataset
    quadratic: h5py.Dataset | None = None
    lever_arms: h5py.Dataset | None = None
    time_skew: h5py.Dataset | None = None


@dataclass(frozen=True)
class ErrorsView:
    """Realized errors: gyro and accel triads, encoder_error (N + 1, k) rad, measured minus true."""

    gyro: TriadErrorsView
    accel: TriadErrorsView
    encoder_error: h5py.Dataset


@dataclass(frozen=True)
class NavView:
    """A scheme's navigation output at the N + 1 epochs; q_ns only for the improved scheme."""

    q_nb: h5py.Dataset
    vel_enu: h5py.Dataset
    lla: h5py.Dataset
    q_ns: h5py.Dataset | None


@dataclass(frozen=True)
class AidingView:
    """One aiding series' m measurements (dataset_format.aiding_layout): time (m,) s, value (m,
    k) (NaN where not valid), error (m, k) value less the true quantity; current (m, 2) E, N m/s
    for the log (None otherwise); sigma (k,) the value's attribute, in ``sigma_units``."""

    time: h5py.Dataset
    value: h5py.Dataset
    error: h5py.Dataset
    sigma: np.ndarray
    sigma_units: str
    current: h5py.Dataset | None = None

    def series(self, rate):
        """The whole series read, as the pipeline's AidingSeries (epoch = time x ``rate``, the IMU rate)."""
        value = self.value[()]
        return AidingSeries(np.rint(self.time[()] * rate).astype(np.int64), value, self.sigma.copy(),
                            np.isfinite(value).all(axis=1))


class _OpenFile:
    """An open, checked HDF5 file of the package's: its path, h5py file and root attributes
    (Python scalars and strings); a context manager (or call ``close``)."""

    def __init__(self, path, f):
        self.path, self.file = Path(path), f
        self.attrs = {k: _scalar(v) for k, v in f.attrs.items()}

    def close(self):
        self.file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


class Dataset(_OpenFile):
    """An open, checked dataset. Use as a context manager (or call ``close``).

    attrs : dict of the root attributes (Python scalars and strings).
    n : number of IMU intervals N; rate : IMU rate (Hz); version : its schema_version.
    axes : the turntable axes' names, outer to inner (k of them).
    time : (N + 1,), encoder_angle : (N + 1, k) datasets; imu, imu_ideal : IncrementsView; truth :
    TruthView; errors : ErrorsView; nav : {scheme: NavView} (empty when no navigation was written);
    unit : {draw: dataset} the unit's drawn deviations (sensors.unit.DRAWS; its seed the root
    attribute unit_seed), empty in a file of before schema_version 3.
    aiding : {series: AidingView} the aiding sensors' measurements (the root attribute
    aiding_series names them), empty without aiding sensors and in a file of before schema_version 4.
    """

    def __init__(self, path, f):
        super().__init__(path, f)
        self.n = len(f["time"]) - 1
        self.rate = self.attrs["imu_rate_hz"]
        self.version, self.axes = int(self.attrs["schema_version"]), axes_of(self.attrs)
        at = lambda path: _turntable_array(f, path, self.version)
        self.time = f["time"]
        self.encoder_angle = at("encoder/angle")
        self.imu = IncrementsView(f["imu/dtheta"], f["imu/dvel"])
        self.imu_ideal = IncrementsView(f["imu_ideal/dtheta"], f["imu_ideal/dvel"])
        self.truth = TruthView(**{k: at(f"truth/{k}") for k in TruthView.__dataclass_fields__
                                  if in_version(f"truth/{k}", self.version)})
        triad = lambda s: TriadErrorsView(**{k: f[f"errors/{s}/{k}"] for k in (*SERIES, *CONSTANTS)
                                             if f"errors/{s}/{k}" in f})
        self.errors = ErrorsView(*(triad(s) for s in TRIADS), at(ENCODER_ERRORS))
        self.nav = {name: NavView(**{k: g.get(k) for k in NAV_FIELDS}) for name, g in f.get("nav", {}).items()}
        self.unit = {k: f[f"unit/{k}"] for k in DRAWS if f"unit/{k}" in f}
        self.aiding = {name: _aiding_view(f, name) for name in aiding_names(self.attrs)}

    def ideal_chunks(self, chunk):
        """Replay the file's ideal stream as the pipeline's IdealChunks of ``chunk`` intervals
        (the first chunk's truth also holds epoch 0), read chunk by chunk."""
        for i in range(0, self.n, chunk):
            j = min(i + chunk, self.n)
            e0 = 0 if i == 0 else i + 1
            rows = {k: None if v is None else v[e0:j + 1] for k, v in vars(self.truth).items()}
            truth = Truth(e0, **rows, axes=self.axes)
            yield IdealChunk(Increments(i, self.imu_ideal.dtheta[i:j], self.imu_ideal.dvel[i:j]), truth)



def aiding_names(attrs):
    """The aiding series a file's root attributes name (aiding_series; none before schema_version 4)."""
    return tuple(str(attrs.get("aiding_series", "")).split())


def _aiding_view(f, name):
    g = f[f"aiding/{name}"]
    return AidingView(g["time"], g["value"], g["error"], np.asarray(g["value"].attrs["sigma"], float),
                      _scalar(g["value"].attrs["sigma_units"]), g.get("current"))


def _check_aiding(p, f):
    """Each series the root attribute aiding_series names: a known one, its arrays of one length m
    (float64, the layout's widths), its times on the file's epochs, its value's sigma (k,)."""
    n, rate = f["time"].shape[0] - 1, float(f.attrs["imu_rate_hz"])
    for name in aiding_names({k: _scalar(v) for k, v in f.attrs.items()}):
        if name not in AIDING_SERIES:
            raise UserError(f"{p}: root attribute 'aiding_series' names {name!r}: allowed {', '.join(AIDING_SERIES)}")
        t = f.get(f"aiding/{name}/time")
        if not isinstance(t, h5py.Dataset) or t.ndim != 1:
            raise UserError(f"{p}: missing dataset /aiding/{name}/time (m,)")
        m = t.shape[0]
        for path, (trailing, _) in aiding_layout(name).items():
            ds = f.get(path)
            if not isinstance(ds, h5py.Dataset):
                raise UserError(f"{p}: missing dataset /{path}")
            if ds.shape != (m,) + trailing or ds.dtype != np.float64:
                raise UserError(f"{p}: /{path} is {ds.dtype} {ds.shape}, expected float64 {(m,) + trailing} "
                                f"(m = {m} measurements from /aiding/{name}/time)")
        sigma = f[f"aiding/{name}/value"].attrs.get("sigma")
        if sigma is None or np.shape(sigma) != (AIDING_SERIES[name][0],):
            raise UserError(f"{p}: /aiding/{name}/value has no attribute 'sigma' of shape ({AIDING_SERIES[name][0]},)")
        if m and not (0.0 <= t[0] and t[m - 1] <= n / rate):
            raise UserError(f"{p}: /aiding/{name}/time runs outside the file's time [0, {n / rate}] s")


def _scalar(v):
    """An HDF5 attribute value as a plain Python value."""
    if isinstance(v, bytes):
        return v.decode()
    return v.item() if isinstance(v, np.generic) else v


def open_dataset(path):
    """Open and check a dataset file; returns a :class:`Dataset` (raises UserError if refused)."""
    return _open(path, "dataset", "dataset file", _check, Dataset)


def open_playback(path):
    """Open and check a run's playback file; returns a :class:`Playback` (UserError if refused)."""
    return _open(path, "playback file", "playback file", _check_playback, Playback)


def is_playback(path):
    """Whether an HDF5 file says it is a playback file (a readable file that says nothing is not)."""
    try:
        with h5py.File(path, "r") as f:
            return _scalar(f.attrs.get("kind", "")) == "playback"
    except OSError:
        return False


def _open(path, what, file_noun, check, make):
    p = Path(path)
    if p.name.endswith(".part"):
        raise UserError(f"{p}: an incomplete {what} (still named .part: the run writing it has not finished)")
    if not p.is_file():
        raise UserError(f"{p}: no such {file_noun}")
    try:
        f = h5py.File(p, "r")
    except OSError:
        raise UserError(f"{p}: not a readable HDF5 file (truncated or corrupt)") from None
    try:
        check(p, f)
    except UserError:
        f.close()
        raise
    except (OSError, KeyError, ValueError) as exc:
        f.close()
        raise UserError(f"{p}: unreadable {what} ({reason(exc)})") from None
    return make(p, f)


@dataclass(frozen=True)
class PlaybackTruthView:
    """The truth at the M playback rows: q_nb (M, 4), turntable_angle (M, k), mount (M, 6)."""

    q_nb: h5py.Dataset
    turntable_angle: h5py.Dataset
    mount: h5py.Dataset


@dataclass(frozen=True)
class PlaybackNavView:
    """A scheme's vehicle attitude q_nb (M, 4) at the playback rows."""

    q_nb: h5py.Dataset


class Playback(_OpenFile):
    """An open, checked playback file, read like a Dataset of M - 1 intervals at ``rate`` (the
    playback rate, Hz): attrs, n, rate, axes, time, truth (PlaybackTruthView), nav {scheme:
    PlaybackNavView}; a playback_version 1 file reads as one of one axis z, like a dataset's."""

    def __init__(self, path, f):
        super().__init__(path, f)
        self.n = len(f["time"]) - 1
        self.rate = self.attrs["playback_rate_hz"]
        self.axes = axes_of(self.attrs)
        version = int(self.attrs["playback_version"])
        self.time = f["time"]
        self.truth = PlaybackTruthView(**{k: _turntable_array(f, f"truth/{k}", version)
                                          for k in PlaybackTruthView.__dataclass_fields__})
        self.nav = {name: PlaybackNavView(g["q_nb"]) for name, g in f.get("nav", {}).items()}



def _check_playback(p, f):
    a = f.attrs
    if _scalar(a.get("kind", "")) != "playback":
        raise UserError(f"{p}: not a rotsins-mj playback file (no kind = 'playback' attribute)")
    version = int(a.get("playback_version", -1))
    if version not in PLAYBACK_READS:
        raise UserError(f"{p}: playback_version {a.get('playback_version')}, this reader reads "
                        f"{', '.join(map(str, PLAYBACK_READS))} only")
    if not bool(a.get("complete", False)):
        raise UserError(f"{p}: an incomplete playback file (attribute complete is not True: the run that wrote it "
                        f"was interrupted)")
    for k in ("playback_rate_hz", "scenario_name", "scenario_toml", "errors_toml", "seed"):
        if k not in a:
            raise UserError(f"{p}: missing root attribute {k!r}")
    expected = dict(PLAYBACK_LAYOUT)
    expected.update({f"nav/{name}/q_nb": NAV_FIELDS["q_nb"] for name in f.get("nav", {})})
    if "time" not in f:
        raise UserError(f"{p}: missing dataset /time")
    m, k = f["time"].shape[0], _axes_count(p, a, version)
    for path, (trailing, _) in expected.items():
        ds = f.get(path)
        if not isinstance(ds, h5py.Dataset):
            raise UserError(f"{p}: missing dataset /{path}")
        want = (m,) + shape(trailing, k)
        if ds.shape != want or ds.dtype != np.float64:
            raise UserError(f"{p}: /{path} is {ds.dtype} {ds.shape}, expected float64 {want}")


def _axes_count(p, attrs, version):
    """The width of the turntable's arrays in a file of this version: the number of its
    turntable_axes, or none for a version-1 file (its arrays 1-D); a UserError if it names none."""
    if version == 1:
        return None
    k = len(axes_of(attrs))
    if not k:
        raise UserError(f"{p}: root attribute 'turntable_axes' names no axis (allowed: the axes' names, e.g. 'z x')")
    return k


def _check(p, f):
    a = f.attrs
    if "schema_version" not in a:
        raise UserError(f"{p}: not a rotsins-mj dataset (no schema_version attribute)")
    version = int(a["schema_version"])
    if version not in READS:
        raise UserError(f"{p}: schema_version {version}, this reader reads schema_version "
                        f"{', '.join(map(str, READS))} only")
    if not bool(a.get("complete", False)):
        raise UserError(f"{p}: an incomplete dataset (attribute complete is not True: the run that wrote it "
                        f"was interrupted)")
    for k, t in ROOT_ATTRS.items():
        if not in_version(k, version):
            continue                                   # e.g. before several axes: the axis z
        if k not in a:
            raise UserError(f"{p}: missing root attribute {k!r}")
        if not isinstance(_scalar(a[k]), t if t is not float else (float, int)):
            raise UserError(f"{p}: root attribute {k!r} = {_scalar(a[k])!r} is not of type {t.__name__}")
    axes = _axes_count(p, a, version)
    expected = {path: row for path, row in LAYOUT.items() if in_version(path, version)}
    for name in f.get("nav", {}):
        expected.update({f"nav/{name}/{k}": ("epoch",) + NAV_FIELDS[k] for k in nav_fields(name)})
    if "time" not in f:
        raise UserError(f"{p}: missing dataset /time")
    n = f["time"].shape[0] - 1
    for path, (kind, trailing, _) in expected.items():
        ds = f.get(path)
        if not isinstance(ds, h5py.Dataset):
            raise UserError(f"{p}: missing dataset /{path}")
        want = shape(trailing, axes) if kind == "run" else (rows(kind, n),) + shape(trailing, axes)
        if ds.shape != want or ds.dtype != np.float64:
            raise UserError(f"{p}: /{path} is {ds.dtype} {ds.shape}, expected float64 {want} "
                            f"(N = {n} intervals from /time)")
    rate = float(a["imu_rate_hz"])
    if n < 1 or f["time"][n] != n / rate:
        raise UserError(f"{p}: /time does not run from 0 to N / imu_rate_hz = {n / rate} s")
    _check_aiding(p, f)
