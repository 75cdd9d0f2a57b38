"""Outputs that appear under their name only when complete: written as a temporary ``.part``
file beside the final one, then renamed (an atomic replace on one filesystem).

A reader that finds the final name finds a whole file; a ``.part`` name is work in progress or
the remains of a run that stopped.
"""

import os
from contextlib import contextmanager
from pathlib import Path


def part_path(path, keep_suffix=False):
    """The temporary name of ``path``: NAME.part, or with ``keep_suffix`` NAME.part.EXT (for
    writers that choose the format by the suffix: matplotlib, imageio)."""
    path = Path(path)
    return path.with_name(path.name + ".part" + (path.suffix if keep_suffix else ""))


@contextmanager
def atomic(path, keep_suffix=False):
    """Yield the temporary path to write; on success rename it to ``path``; on an exception
    remove it and re-raise."""
    path = Path(path)
    tmp = part_path(path, keep_suffix)
    try:
        yield tmp
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)


def write_atomic(path, write, keep_suffix=False):
    """``write(tmp)``, then rename ``tmp`` to ``path`` (see :func:`atomic`)."""
    with atomic(path, keep_suffix) as tmp:
        write(tmp)


def write_text_atomic(path, text):
    """A text file written whole or not at all."""
    write_atomic(path, lambda tmp: Path(tmp).write_text(text))
