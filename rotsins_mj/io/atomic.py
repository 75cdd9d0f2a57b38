"""Outputs that appear under their name only when complete: written as a temporary ``.part``
file beside the final one, then renamed (an atomic replace on one filesystem).

A reader that finds the final name finds a whole file; a ``.part`` name is work in progress or
the remains of a run that stopped. A write the machine refuses (a full disk, a file size limit, a
read-only directory) is one UserError naming the file and the cause, and leaves nothing.
"""

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

from ..refusal import UserError, reason


def part_path(path, keep_suffix=False):
    """The temporary name of ``path``: NAME.part, or with ``keep_suffix`` NAME.part.EXT (for
    writers that choose the format by the suffix: matplotlib, imageio)."""
    path = Path(path)
    return path.with_name(path.name + ".part" + (path.suffix if keep_suffix else ""))


def refused(path, exc):
    """The one-line refusal of an output ``path`` the machine would not write (OSError ``exc``)."""
    return UserError(f"{path}: cannot write ({reason(exc)}); nothing is left under that name")


@contextmanager
def atomic(path, keep_suffix=False):
    """Yield the temporary path to write; on success rename it to ``path``; on an exception
    remove it and re-raise (an OSError as :func:`refused`'s UserError naming ``path``)."""
    path = Path(path)
    tmp = part_path(path, keep_suffix)
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise refused(path, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_atomic(path, write, keep_suffix=False):
    """``write(tmp)``, then rename ``tmp`` to ``path`` (see :func:`atomic`)."""
    with atomic(path, keep_suffix) as tmp:
        write(tmp)


def write_text_atomic(path, text):
    """A text file written whole or not at all."""
    write_atomic(path, lambda tmp: Path(tmp).write_text(text))


@contextmanager
def atomic_dir(path):
    """Yield a temporary sibling directory NAME.part to fill; on success rename it to ``path``
    (absent, or an empty directory); on an exception remove it with what it holds (an OSError as
    :func:`refused`'s UserError naming the file, by its final name, or ``path``). A reader never
    sees some of the files without the rest."""
    path = Path(path)
    tmp = part_path(path)
    shutil.rmtree(tmp, ignore_errors=True)           # the remains of a stopped export
    try:
        tmp.mkdir(parents=True)
        yield tmp
        os.replace(tmp, path)
    except OSError as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        name = Path(exc.filename) if getattr(exc, "filename", None) else path
        raise refused(path / name.name if name.parent == tmp else name, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
