"""The alignment's checks of its settings: a bad value is a UserError, one line naming the key."""

import math

from ..refusal import UserError


def _fail(key, value, allowed):
    raise UserError(f"alignment: key '{key}' is {value!r}, allowed {allowed}")


def require_positive(key, value):
    """``value`` (a number) finite and > 0, else a UserError naming ``key``."""
    if not (math.isfinite(value) and value > 0.0):
        _fail(key, value, "(0, inf)")


def require_nonnegative(key, value):
    """Every element of ``value`` (a number or a sequence) finite and >= 0, else a UserError."""
    for v in (value if hasattr(value, "__len__") else (value,)):
        if not (math.isfinite(v) and v >= 0.0):
            _fail(key, value, "[0, inf) on each axis")


def require_latitude(key, value):
    """|value| < pi/2 (rad): gyrocompassing needs the Earth rate's horizontal part."""
    if not (math.isfinite(value) and abs(value) < 0.5 * math.pi):
        _fail(key, value, "(-pi/2, pi/2) rad")
