"""HDF5 files written as a stream of row blocks, under a temporary name until complete: the one
place for how the package's HDF5 outputs are created, written and finished, and for the machine
refusing them (a full disk, a file size limit, an unwritable directory).

Before anything is written the file's size is checked against the free space of its
filesystem (for uncompressed files, whose size is known: every array is allocated whole); a write
that fails all the same is one UserError naming the file and the cause, and the partial file is
removed.
"""

import os
import shutil
from pathlib import Path

import h5py
import numpy as np
from h5py import h5s

from ..chunks import CHUNK_EPOCHS
from ..refusal import UserError, reason
from .atomic import part_path

_CACHE = {"rdcc_nbytes": 1 << 19, "rdcc_w0": 1.0}
_ROWS_PER_CHUNK = CHUNK_EPOCHS
_SLACK = 1 << 20                     # bytes of metadata beyond the arrays' data


def check_free(path, nbytes):
    """Refuse, in one line, ``nbytes`` of output at ``path`` (a file, or a run directory) that its
    filesystem has no room for (the free space of the nearest directory above it that exists)."""
    path = Path(path).absolute()
    where = path.parent
    while not where.exists() and where != where.parent:
        where = where.parent
    try:
        free = shutil.disk_usage(where).free
    except OSError:
        return                                       # the output's own creation reports it
    if nbytes + _SLACK > free:
        raise UserError(f"{path}: needs {_mb(nbytes + _SLACK)} MB, and {where} has {_mb(free)} MB free; "
                        f"free some space or choose another --out")


def _mb(n):
    return f"{n / 1e6:.1f}" if n < 1e8 else f"{n / 1e6:.0f}"


class StreamedH5:
    """An HDF5 output streamed to NAME.part and renamed to NAME when complete (root attribute
    ``complete`` False until then). Use as a context manager. ``nbytes`` is the size of its data,
    checked against the free space before the file is created (None: not known beforehand, a
    compressed file). On an exception the .part file is removed, or, with ``keep_partial``, kept
    after an interrupt (KeyboardInterrupt: the run's data up to where it stopped)."""

    def __init__(self, path, nbytes=None, keep_partial=False, compress=False):
        self.path = Path(path)
        self.tmp = part_path(self.path)
        self.keep_partial, self.compress = keep_partial, compress
        self.failed = False
        if nbytes is not None and not compress:
            check_free(self.path, nbytes)
        try:
            self.f = h5py.File(self.tmp, "w", **_CACHE)
        except OSError as exc:
            raise UserError(f"{self.path}: cannot write the output file ({reason(exc)})") from None
        self.f.attrs["complete"] = False

    def array(self, group, name, n, width):
        """A float64 array of n rows (width 0: scalars) in ``group``, contiguous, or chunked by
        the pipeline's chunk of rows and compressed with gzip level 1 and byte shuffle."""
        shape = (n,) if width == 0 else (n, width)
        chunks = (min(n, _ROWS_PER_CHUNK),) + shape[1:] if n and self.compress else None
        filters = {"compression": "gzip", "compression_opts": 1, "shuffle": True} if n and self.compress else {}
        return group.create_dataset(name, shape=shape, dtype="f8", chunks=chunks, **filters)

    def put(self, ds, start, rows):
        """ds[start:start + len(rows)] = rows through HDF5's own call (h5py's slicing costs four times
        the low-level call, docs/performance.md, and a run makes dozens per chunk); a
        failed write is a UserError naming the file and the cause."""
        rows = np.ascontiguousarray(rows, dtype=np.float64)
        fspace = ds.id.get_space()
        fspace.select_hyperslab((start,) + (0,) * (rows.ndim - 1), rows.shape)
        try:
            ds.id.write(h5s.create_simple(rows.shape), fspace, rows)
        except OSError as exc:
            self.failed = True
            raise UserError(f"{self.path}: the write failed ({reason(exc)}); the partial file is removed") from None

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            try:
                self.f.attrs["complete"] = True
                self.f.close()
            except (OSError, RuntimeError) as e:         # HDF5's flush at the close (h5py: RuntimeError)
                self.failed = True
                self._drop()
                raise UserError(f"{self.path}: the write failed ({reason(e)}); the partial file is removed") from None
            os.replace(self.tmp, self.path)
            return False
        self._drop(interrupted=issubclass(exc_type, KeyboardInterrupt))
        return False

    def _drop(self, interrupted=False):
        """Close the failed file, whatever HDF5 says at closing, and remove it unless kept.

        After a failed write HDF5 still holds the file's metadata to flush, and every close
        (the file's, or an array's deallocation) tries to write it. So the partial file is first
        emptied, which gives a full disk its space back for that flush, and the file is closed
        with its arrays (taken from the writer, never deallocated on their own). If the close still
        fails (a file size limit: no write past it can succeed), the file's objects are kept
        alive instead of deallocated, since h5py cannot recover from a failing deallocation,
        and ``abandoned()`` says so: the process should then exit without its interpreter's
        teardown (rotsins_mj.cli.entry does)."""
        if self.failed:
            try:
                os.truncate(self.tmp, 0)
            except OSError:
                pass
        arrays = {k: vars(self).pop(k) for k in [k for k, v in vars(self).items() if _holds_arrays(v)]}
        try:
            self.f.close()                           # closes the arrays' ids too
        except Exception:                            # noqa: BLE001  the file is being given up
            _ABANDONED.append((self.f, arrays))
        if not (interrupted and self.keep_partial):
            self.tmp.unlink(missing_ok=True)


_ABANDONED = []                  # (file, its arrays) of outputs whose close failed: never deallocated


def abandoned():
    """Whether an output failed to close in this process (see StreamedH5._drop)."""
    return bool(_ABANDONED)


def _holds_arrays(v):
    """Whether ``v`` is an HDF5 array or a dict of them (how the writers keep theirs)."""
    if isinstance(v, dict):
        return any(_holds_arrays(x) for x in v.values())
    return isinstance(v, h5py.Dataset)
