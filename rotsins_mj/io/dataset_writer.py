"""The dataset writer: a run streamed to HDF5 chunk by chunk, under a temporary name until complete.

The format, every group, array, attribute, frame, unit and sign, is docs/dataset-format.md; as
data (rows, shapes, units) it is :mod:`rotsins_mj.io.dataset_format`, and the checking reader is
:mod:`rotsins_mj.io.dataset_reader`. A Monte Carlo member adds its provenance attributes
(rotsins_mj.jobs.montecarlo).
"""

import os
from pathlib import Path

import h5py
import mujoco
import numpy as np
import tomli_w
from h5py import h5s

from .. import __version__
from ..chunks import CHUNK_EPOCHS
from .atomic import part_path
from .dataset_format import LAYOUT, NAV_FIELDS, SCHEMA_VERSION, nav_fields
from ..refusal import UserError

# Uncompressed (the default) the arrays are contiguous: a streamed write is one plain write into
# the file, faster than into chunks (no chunk index or chunk cache in the way). Compressed, they
# are chunked by the pipeline's chunk of epochs, so that each streamed write completes chunks,
# with a chunk cache (per array) of a few chunks that evicts completed ones first: the data are
# compressed as they stream and little is left at close (an interrupted run stops quickly). The
# increments and noise are near-random doubles: gzip level 1 saves about 40 % and costs about
# half of the physics' own time (docs/performance.md).
_ROWS_PER_CHUNK = CHUNK_EPOCHS
# Every _DROP_EVERY chunks (about 250 MB of a run.h5) the file's pages that the kernel has already
# written back leave the page cache (posix_fadvise DONTNEED; dirty ones stay until written). A run
# writes each byte once and never reads it back, and a page cache grown past a few GB makes every
# later write several times slower on a small machine (docs/performance.md).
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
        self.tmp = part_path(self.path)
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
        """Write one chunk's {scheme: SchemeOutput} of the schemes this file records."""
        for name, o in outs.items():
            for k, ds in self.nav.get(name, {}).items():
                _put(ds, o.i0, getattr(o, k))

    def add(self, step):
        """The pipeline's consumer interface: one Step's measured chunk and navigation."""
        self.write(step.chunk)
        self.write_nav(step.nav)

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

