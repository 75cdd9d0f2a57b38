"""Refusals: the one exception type for a user's mistake or the machine's state (the CLI prints it
as one line and exits with status 2), and the cause of an operating-system error in a few words."""

import errno
import os


class UserError(Exception):
    """Bad input from the user (scenario file, MJCF model, output path, dataset), or an output the
    machine refuses (a full disk, a file size limit, a read-only directory).

    The message is a complete one-line sentence naming the file, the key and the allowed range.
    """


def reason(exc):
    """The cause of an OSError in a few words: its strerror, or what HDF5 says of it."""
    if getattr(exc, "errno", None) in errno.errorcode:
        return os.strerror(exc.errno)
    text = str(exc)
    for code in (errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EIO, errno.EROFS):
        if f"errno = {code}," in text or os.strerror(code) in text:
            return os.strerror(code)
    return text.strip().splitlines()[0] if text.strip() else type(exc).__name__
