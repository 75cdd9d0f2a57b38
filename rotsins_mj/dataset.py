"""HDF5 datasets: streaming writer (temporary name, renamed when complete); the reader is
:func:`open` (from :mod:`rotsins_mj.reader`). The format in full, with frames, units and sign
conventions, is docs/dataset-format.md; as data it is :mod:`rotsins_mj.layout`.

Layout (schema_version 1; frames and units as in :mod:`rotsins_mj.stream`; every array carries
a ``units`` attribute):

    /time                    (N+1,)    s, epoch i at i / imu_rate
    /imu_ideal/dtheta        (N, 3)    rad, s-frame, row k over [time[k], time[k+1]]
    /imu_ideal/dvel          (N, 3)    m/s, s-frame
    /truth/q_ns, /truth/q_nb (N+1, 4)  w-first, s->n and b->n, n = ENU at the IMU
    /truth/vel_enu           (N+1, 3)  m/s
    /truth/lla               (N+1, 3)  rad, rad, m
    /truth/turntable_angle   (N+1,)    rad
    /truth/mount             (N+1, 6)  m (x, y, z slides), rad (x, y, z hinges)
    /truth/drive             (N+1,)    rad, turntable drive's commanded angle perturbation
    /imu/dtheta, /imu/dvel   (N, 3)    measured increments, as /imu_ideal
    /encoder/angle           (N+1,)    rad, measured rotor angle at each epoch
    /errors/{gyro,accel}/bias          (N, 3)  rad/s or m/s^2, the slowly varying bias realized
    /errors/{gyro,accel}/white         (N, 3)  rad or m/s, white increment noise realized
    /errors/{gyro,accel}/quantization  (N, 3)  rad or m/s, quantized minus unquantized output
    /errors/{gyro,accel}/matrix        (3, 3)  I + scale factors + misalignment, per run
    /errors/{gyro,accel}/scale_asym    (3,)    asymmetric scale factor, per run
    /errors/{gyro,accel}/bias_fixed    (3,)    constant + turn-on bias, per run
    /errors/encoder/error    (N+1,)    rad, measured minus true rotor angle
    /nav/<scheme>/q_nb       (N+1, 4)  a navigation scheme's vehicle attitude (b->n), when written
    /nav/<scheme>/vel_enu, lla         (N+1, 3) as /truth; /nav/improved/q_ns its IMU attitude
    attributes: complete (False until the last chunk is written; a file that is still .part or
    says False is not a finished run), schema_version, scenario_toml (errors switched off already zeroed in
    errors_toml), errors_toml, scenario_name, seed, imu_rate_hz, physics_rate_hz, latitude_rad,
    longitude_rad, height_m, rotsins_version, mujoco_version; a Monte Carlo member adds its
    provenance (see rotsins_mj.montecarlo)
"""

import os
from pathlib import Path

import h5py
import mujoco
import numpy as np
import tomli_w
from h5py import h5s

from . import __version__
from .layout import LAYOUT, NAV_FIELDS, SCHEMA_VERSION, nav_fields
from .userror import UserError

# Uncompressed (the default) the arrays are contiguous: a streamed write is one plain write into
# the file, 30 % faster than into chunks (HDF5's chunk index and cache; measured in issue 8).
# Compressed, they are chunked by the pipeline's 4000 epochs, so that each streamed write
# completes chunks, with a chunk cache (per array) of a few chunks that evicts completed ones
# first: the data are compressed as they stream and little is left at close (an interrupted run
# stops quickly). Compression is off by default: the increments and noise are near-random
# doubles, gzip level 1 saves about 40 % of the size and costs about half of the physics' own
# time (scripts/bench_pipeline.py; measured in issue 8).
_ROWS_PER_CHUNK = 4000
# Every _DROP_EVERY chunks (about 250 MB of a run.h5) the file's pages that the kernel has already
# written back leave the page cache (posix_fadvise DONTNEED; dirty ones stay until written). A run
# writes each byte once and never reads it back, and a page cache grown past a few GB made every
# later write 6 x slower on the 2-core machine of issue 8 (a 24 h run writes 11 GB: its writes
# took 86.5 s, 2-3 ms a chunk up to 4 GB and 12-16 ms after; with the drops 22.6 s, flat).
_DROP_EVERY = 100
_DROP = getattr(os, "posix_fadvise", None)         # Linux; elsewhere the cache is left to the system
_CACHE = {"rdcc_nbytes": 1 << 19, "rdcc_w0": 1.0}
_TRUTH = {k[6:]: (shape or (0,))[0] for k, (_, shape, _) in LAYOUT.items() if k.startswith("truth/")}
_PER_INTERVAL = [f"{s}/{k}" for s in ("gyro", "accel") for k in ("bias", "white", "quantization")]


def _create(group, name, n, width, compress):
    shape = (n,) if width == 0 else (n, width)
    chunks = (min(n, _ROWS_PER_CHUNK),) + shape[1:] if n and compress else None
    return group.create_dataset(name, shape=shape, dtype="f8", chunks=chunks, **_filters(n and compress))


def _put(ds, start, rows):
    """ds[start:start + len(rows)] = rows through HDF5's own call: h5py's slicing costs about
    100 us per write, four times the low-level call, and a run makes dozens per chunk."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    fspace = ds.id.get_space()
    fspace.select_hyperslab((start,) + (0,) * (rows.ndim - 1), rows.shape)
    ds.id.write(h5s.create_simple(rows.shape), fspace, rows)


def _filters(compress):
    return {"compression": "gzip", "compression_opts": 1, "shuffle": True} if compress else {}


class DatasetWriter:
    """Write a run to ``path`` chunk by chunk; the file appears under its name only when complete.

    Use as a context manager; ``write(chunk)`` takes MeasuredChunks in order, ``write_nav(outs)``
    the schemes' SchemeOutputs of the same chunk (``schemes`` names them). On an exception the
    temporary file is removed, or with ``keep_partial`` kept under its .part name (an interrupted
    run's data up to where it stopped). ``models`` are the run's pipeline.ErrorModels; ``attrs``
    extra root attributes (a Monte Carlo member's provenance); ``compress`` stores the arrays
    with gzip level 1 and byte shuffle (about 40 % smaller, several times slower to write).
    """

    def __init__(self, path, scenario, seed, models, schemes=(), keep_partial=False, attrs=None, compress=False):
        self.path = Path(path)
        self.tmp = self.path.with_name(self.path.name + ".part")
        self.sc = scenario
        self.keep_partial = keep_partial
        self._written = 0
        n = scenario.n_epochs
        try:
            self.f = h5py.File(self.tmp, "w", **_CACHE)
        except OSError as exc:
            reason = exc.strerror or str(exc).split(":")[-1].strip()
            raise UserError(f"{self.path}: cannot write the output file ({reason})") from None
        f = self.f
        f.attrs.update(complete=False, schema_version=SCHEMA_VERSION, scenario_toml=scenario.to_toml(),
                       scenario_name=scenario.name, seed=-1 if seed is None else int(seed),
                       imu_rate_hz=scenario.imu_rate, physics_rate_hz=scenario.physics_rate,
                       latitude_rad=scenario.latitude, longitude_rad=scenario.longitude,
                       height_m=scenario.height, rotsins_version=__version__,
                       mujoco_version=mujoco.__version__, errors_toml=tomli_w.dumps(models.resolved),
                       **(attrs or {}))
        self.time = _create(f, "time", n + 1, 0, compress)     # written with the truth: memory is not O(run)
        g = f.create_group("imu_ideal")
        self.imu = {k: _create(g, k, n, 3, compress) for k in ("dtheta", "dvel")}
        g = f.create_group("truth")
        self.truth = {k: _create(g, k, n + 1, w, compress) for k, w in _TRUTH.items()}
        g = f.create_group("imu")
        self.meas = {k: _create(g, k, n, 3, compress) for k in ("dtheta", "dvel")}
        self.encoder = _create(f.create_group("encoder"), "angle", n + 1, 0, compress)
        e = f.create_group("errors")
        self.realized = {k: _create(e, k, n, 3, compress) for k in _PER_INTERVAL}
        self.realized["encoder/error"] = _create(e, "encoder/error", n + 1, 0, compress)
        for k, v in models.sensors.per_run().items():
            e.create_dataset(k, data=v)
        self.nav = {}
        for name in schemes:
            g = f.create_group(f"nav/{name}")
            self.nav[name] = {k: _create(g, k, n + 1, NAV_FIELDS[k][0][0], compress)
                             for k in nav_fields(name)}
            for k, ds in self.nav[name].items():
                ds.attrs["units"] = NAV_FIELDS[k][1]
        for path, (_, _, units) in LAYOUT.items():
            f[path].attrs["units"] = units

    def write(self, chunk):
        ideal, tr = chunk.ideal.imu, chunk.ideal.truth
        i = ideal.i0
        for k in ("dtheta", "dvel"):
            _put(self.imu[k], i, getattr(ideal, k))
            _put(self.meas[k], i, getattr(chunk.imu, k))
        _put(self.time, tr.i0, np.arange(tr.i0, tr.i0 + len(tr), dtype=np.int64) / self.sc.imu_rate)
        for k, ds in self.truth.items():
            _put(ds, tr.i0, getattr(tr, k))
        _put(self.encoder, tr.i0, chunk.encoder)
        for k, ds in self.realized.items():
            _put(ds, tr.i0 if k.startswith("encoder") else i, chunk.realized[k])
        self._written += 1
        if _DROP and self._written % _DROP_EVERY == 0:
            _DROP(self.f.id.get_vfd_handle(), 0, 0, os.POSIX_FADV_DONTNEED)

    def write_nav(self, outs):
        """Write one chunk's {scheme: SchemeOutput}."""
        for name, o in outs.items():
            for k, ds in self.nav[name].items():
                _put(ds, o.i0, getattr(o, k))

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.f.attrs["complete"] = True
        self.f.close()
        if exc_type is None:
            os.replace(self.tmp, self.path)
        elif not self.keep_partial:
            self.tmp.unlink(missing_ok=True)
        return False


def check_writable(path):
    """Fail early, before any physics, if ``path`` cannot be written; create its directory."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a directory, not an output file name")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{path}: cannot write the output file (cannot create {path.parent}: "
                        f"{exc.strerror})") from None
    if not os.access(path.parent, os.W_OK):
        raise UserError(f"{path}: cannot write the output file (directory {path.parent} is not writable)")


from .reader import open  # noqa: E402, F401  the reader, re-exported: rotsins_mj.dataset.open(path)
