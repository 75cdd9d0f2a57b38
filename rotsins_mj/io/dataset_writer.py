"""The dataset writer: a run streamed to HDF5 chunk by chunk, under a temporary name until complete.

The format, every group, array, attribute, frame, unit and sign, is docs/dataset-format.md; as
data (rows, shapes, units) it is :mod:`rotsins_mj.io.dataset_format`, and the checking reader is
:mod:`rotsins_mj.io.dataset_reader`. A Monte Carlo member adds its provenance attributes
(rotsins_mj.jobs.montecarlo).
"""

import os
from pathlib import Path

import mujoco
import numpy as np
import tomli_w

from .. import __version__
from ..refusal import UserError
from ..sensors.aiding import SERIES as AIDING_SERIES, series_of
from ..sensors.error_models import ENCODER_ERROR, SERIES, TRIADS
from .dataset_format import LAYOUT, NAV_FIELDS, SCHEMA_VERSION, aiding_layout, nav_fields, rows, shape
from .streamed_h5 import StreamedH5

# Uncompressed (the default) the arrays are contiguous: a streamed write is one plain write into
# the file, faster than into chunks (no chunk index or chunk cache in the way). Compressed, they
# are chunked by the pipeline's chunk of epochs, so that each streamed write completes chunks,
# with a chunk cache (per array) of a few chunks that evicts completed ones first: the data are
# compressed as they stream and little is left at close (an interrupted run stops quickly). The
# increments and noise are near-random doubles: gzip level 1 saves about 40 % and costs about
# half of the physics' own time (docs/performance.md).
# Every _DROP_EVERY chunks (about 250 MB of a run.h5) the file's pages that the kernel has already
# written back leave the page cache (posix_fadvise DONTNEED; dirty ones stay until written). A run
# writes each byte once and never reads it back, and a page cache grown past a few GB makes every
# later write several times slower on a small machine (docs/performance.md).
_DROP_EVERY = 100
_DROP = getattr(os, "posix_fadvise", None)         # Linux; elsewhere the cache is left to the system
_TRUTH = [k[6:] for k in LAYOUT if k.startswith("truth/")]


def dataset_bytes(n, schemes, k, aiding=None):
    """The data of a dataset of n intervals with the /nav groups of ``schemes`` for a turntable of
    k axes and the aiding series ``aiding`` (name -> (rows m, width), sensors.aiding.series_of), bytes."""
    values = sum((1 if kind == "run" else rows(kind, n)) * int(np.prod(shape(trailing, k)))
                 for kind, trailing, _ in LAYOUT.values())
    values += sum((n + 1) * NAV_FIELDS[f][0][0] for s in schemes for f in nav_fields(s))
    values += sum(m * int(np.prod(trailing)) for name, (m, _) in (aiding or {}).items()
                  for trailing, _ in aiding_layout(name).values())
    return 8 * values


def scenario_bytes(scenario, schemes):
    """dataset_bytes of a dataset of ``scenario`` with the /nav groups of ``schemes``."""
    return dataset_bytes(scenario.n_epochs, schemes, len(scenario.turntable.axes),
                         series_of(scenario.aiding, scenario.imu_rate, scenario.n_epochs))


def width(path, k):
    """The row width of LAYOUT's array ``path`` for k turntable axes (0: one value per row)."""
    return (shape(LAYOUT[path][1], k) or (0,))[0]


class DatasetWriter(StreamedH5):
    """Write a run to ``path`` chunk by chunk; the file appears under its name only when complete.

    Use as a context manager; ``write(chunk)`` takes MeasuredChunks in order, ``write_nav(outs)``
    the schemes' SchemeOutputs of the same chunk (``schemes`` names them); ``add(step)`` both.
    On an exception the temporary file is removed, or with ``keep_partial`` kept under its .part
    name after an interrupt (see StreamedH5). ``models`` are the run's pipeline.ErrorModels; ``attrs``
    extra root attributes (a Monte Carlo member's provenance); ``compress`` stores the arrays
    with gzip level 1 and byte shuffle (about 40 % smaller, several times slower to write).
    """

    def __init__(self, path, scenario, seed, models, schemes=(), keep_partial=False, attrs=None, compress=False):
        n, k = scenario.n_epochs, len(scenario.turntable.axes)
        series = models.sensors.aiding.series(n)
        super().__init__(path, dataset_bytes(n, schemes, k, series), keep_partial, compress)
        try:
            self.sc = scenario
            self._written = 0
            f = self.f
            f.attrs.update(schema_version=SCHEMA_VERSION, **root_attrs(scenario, seed, models.resolved),
                           aiding_series=" ".join(series), **(attrs or {}))
            self.time = self.array(f, "time", n + 1, 0)     # written with the truth: memory is not O(run)
            g = f.create_group("imu_ideal")
            self.imu = {k: self.array(g, k, n, 3) for k in ("dtheta", "dvel")}
            g = f.create_group("truth")
            self.truth = {name: self.array(g, name, n + 1, width(f"truth/{name}", k)) for name in _TRUTH}
            g = f.create_group("imu")
            self.meas = {k: self.array(g, k, n, 3) for k in ("dtheta", "dvel")}
            self.encoder = self.array(f.create_group("encoder"), "angle", n + 1, k)
            e = f.create_group("errors")
            self.realized = {f"{t}/{s}": self.array(e, f"{t}/{s}", n, 3) for t in TRIADS for s in SERIES}
            self.realized[ENCODER_ERROR] = self.array(e, ENCODER_ERROR, n + 1, k)
            for name, v in models.sensors.per_run().items():
                e.create_dataset(name, data=v)
            u = f.create_group("unit")               # the unit as measured: its seed is unit_seed
            for name, v in models.sensors.unit.draws().items():
                u.create_dataset(name, data=v)
            self.aiding = self._aiding_arrays(f, series, models.sensors.aiding.sigmas())
            self.nav = {}
            for name in schemes:
                g = f.create_group(f"nav/{name}")
                self.nav[name] = {fld: self.array(g, fld, n + 1, NAV_FIELDS[fld][0][0])
                                  for fld in nav_fields(name)}
                for fld, ds in self.nav[name].items():
                    ds.attrs["units"] = NAV_FIELDS[fld][1]
            for path, (_, _, units) in LAYOUT.items():
                f[path].attrs["units"] = units
        except BaseException:
            self._drop()
            raise

    def write(self, chunk):
        ideal, tr = chunk.ideal.imu, chunk.ideal.truth
        i = ideal.i0
        for k in ("dtheta", "dvel"):
            self.put(self.imu[k], i, getattr(ideal, k))
            self.put(self.meas[k], i, getattr(chunk.imu, k))
        self.put(self.time, tr.i0, np.arange(tr.i0, tr.i0 + len(tr), dtype=np.int64) / self.sc.imu_rate)
        for k, ds in self.truth.items():
            v = getattr(tr, k)
            self.put(ds, tr.i0, np.zeros((len(tr), 3)) if v is None else v)     # None: normal gravity
        self.put(self.encoder, tr.i0, chunk.encoder)
        for k, ds in self.realized.items():
            self.put(ds, tr.i0 if k == ENCODER_ERROR else i, chunk.realized[k])
        self._write_aiding(chunk)
        self._written += 1
        if _DROP and self._written % _DROP_EVERY == 0:
            _DROP(self.f.id.get_vfd_handle(), 0, 0, os.POSIX_FADV_DONTNEED)

    def _aiding_arrays(self, f, series, sigmas):
        """The /aiding/<series>/ arrays (dataset_format.aiding_layout) of each series, name ->
        {array: dataset}; the rows written so far of each, ``self.aiding_rows``."""
        out = {}
        for name, (m, _) in series.items():
            out[name] = {path.rsplit("/", 1)[1]: self.array(f, path, m, (trailing or (0,))[0])
                         for path, (trailing, _) in aiding_layout(name).items()}
            for path, (_, units) in aiding_layout(name).items():
                f[path].attrs["units"] = units
            out[name]["value"].attrs.update(sigma=sigmas[name], sigma_units=AIDING_SERIES[name][2])
        self.aiding_rows = dict.fromkeys(series, 0)
        return out

    def _write_aiding(self, chunk):
        """One chunk's aiding measurements, appended to each series' rows."""
        for name, s in chunk.aiding.items():
            arrays, row = self.aiding[name], self.aiding_rows[name]
            self.put(arrays["time"], row, s.epoch / self.sc.imu_rate)
            self.put(arrays["value"], row, s.value)
            for term, ds in arrays.items():
                if term not in ("time", "value"):
                    self.put(ds, row, chunk.realized[f"aiding/{name}/{term}"])
            self.aiding_rows[name] = row + len(s)

    def write_nav(self, outs):
        """Write one chunk's {scheme: SchemeOutput} of the schemes this file records."""
        for name, o in outs.items():
            for k, ds in self.nav.get(name, {}).items():
                self.put(ds, o.i0, getattr(o, k))

    def add(self, navigated):
        """The pipeline's consumer interface: one NavigatedChunk's measured chunk and navigation."""
        self.write(navigated.chunk)
        self.write_nav(navigated.nav)


def check_writable(path):
    """Fail early, before any physics, if ``path`` cannot be written or is there already (no file
    is overwritten: like a run's --out, a new name); create its directory."""
    path = Path(path)
    if path.is_dir():
        raise UserError(f"{path}: is a directory, not an output file name")
    if path.exists() or path.is_symlink():
        raise UserError(f"{path}: already exists; choose another --out (no file is overwritten)")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"{path}: cannot write the output file (cannot create {path.parent}: "
                        f"{exc.strerror})") from None
    if not os.access(path.parent, os.W_OK):
        raise UserError(f"{path}: cannot write the output file (directory {path.parent} is not writable)")


def root_attrs(scenario, seed, errors):
    """The root attributes every output of a run carries (dataset_format.ROOT_ATTRS but
    ``complete`` and ``schema_version``): the scenario, the errors as resolved, the seed, the
    turntable's axes, the unit's seed."""
    return dict(scenario_toml=scenario.to_toml(), scenario_name=scenario.name, seed=-1 if seed is None else int(seed),
                imu_rate_hz=scenario.imu_rate, physics_rate_hz=scenario.physics_rate,
                latitude_rad=scenario.latitude, longitude_rad=scenario.longitude, height_m=scenario.height,
                rotsins_version=__version__, mujoco_version=mujoco.__version__, errors_toml=tomli_w.dumps(errors),
                turntable_axes=" ".join(scenario.turntable.axes), unit_seed=scenario.unit.seed)
