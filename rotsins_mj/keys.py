"""Declarative schemas for TOML tables: strict validation with one-line errors.

An unknown key, a wrong type or an out-of-range value raises
:class:`~rotsins_mj.refusal.UserError` naming the file, the key and what is allowed.
"""

import math
import sys
from dataclasses import dataclass

from .refusal import UserError

REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One scalar key: its type, default, allowed range (lo, hi; open or closed) or choices."""

    kind: type
    default: object = REQUIRED
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple = ()
    doc: str = ""

    def allowed(self):
        if self.choices:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}]"


@dataclass(frozen=True)
class ListOf:
    """A key holding a list of scalars (``item``) or of tables (``table``), length in [min_len, max_len]."""

    item: Key | None = None
    table: dict | None = None
    default: object = REQUIRED
    min_len: int = 0
    max_len: int = 64
    doc: str = ""


@dataclass(frozen=True)
class Axes:
    """A per-axis value: one number for all three axes, or a list of three, each in [lo, hi]."""

    default: object = 0.0
    lo: float | None = None
    hi: float | None = None
    doc: str = ""


@dataclass(frozen=True)
class OptionalTable:
    """A table that is absent from the resolved tree unless the file gives it; when given, its
    keys are validated (and defaulted) by ``schema``."""

    schema: dict
    doc: str = ""


@dataclass(frozen=True)
class Renamed:
    """A key renamed ``new`` (a key of the same table): a file giving the old name is read as if
    it gave the new one, for one version, with one line on stderr saying so (once per file and
    key); giving both is a refusal."""

    new: str


_NOTED = set()              # (file, old key) whose renaming has been said


def _renamed(src, schema, table, prefix):
    """``table`` with each old name of ``schema``'s Renamed keys given as its new name."""
    old = [k for k in table if isinstance(schema.get(k), Renamed)]
    if not old:
        return table
    table = dict(table)
    for key in old:
        new = schema[key].new
        if new in table:
            fail(src, prefix + key, f"is the old name of '{prefix}{new}': give one of them")
        if (src, prefix + key) not in _NOTED:
            _NOTED.add((src, prefix + key))
            print(f"rotsins: note: {src}: key '{prefix}{key}' is renamed '{prefix}{new}' (the old name is read "
                  "until the next version)", file=sys.stderr)
        table[new] = table.pop(key)
    return table


def fail(src, key, msg):
    raise UserError(f"{src}: key '{key}' {msg}")


def _check_scalar(src, key, spec, value):
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if spec.kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, spec.kind) or isinstance(value, bool) != (spec.kind is bool):
        fail(src, key, f"must be {spec.kind.__name__}, got {value!r}")
    if spec.choices and value not in spec.choices:
        fail(src, key, f"= {value!r} is not allowed: {spec.allowed()}")
    if spec.kind in (int, float):
        if isinstance(value, float) and not math.isfinite(value) and not value == spec.default == math.inf:
            fail(src, key, f"= {value!r} is not finite: allowed {spec.allowed()}")   # but a key whose default is inf
        below = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
        above = spec.hi is not None and value > spec.hi
        if below or above:
            fail(src, key, f"= {value!r} is out of range: allowed {spec.allowed()}")
    return value


def validate(src, schema, table, prefix=""):
    """The resolved table of ``table`` under ``schema`` (defaults filled, numbers typed); a
    UserError for the first wrong key, or for every required key absent, all in one message."""
    missing = []
    out = _validate(src, schema, table, prefix, missing)
    if missing:
        if len(missing) == 1:
            fail(src, missing[0], "is required")
        raise UserError(f"{src}: required keys missing: {', '.join(repr(k) for k in missing)}")
    return out


def _validate(src, schema, table, prefix, missing):
    if not isinstance(table, dict):
        fail(src, prefix.rstrip("."), f"must be a table, got {table!r}")
    out = {}
    for key in table:
        if key not in schema:
            allowed = ", ".join(prefix + k for k, v in schema.items() if not isinstance(v, Renamed))
            raise UserError(f"{src}: unknown key '{prefix}{key}' (allowed here: {allowed})")
    table = _renamed(src, schema, table, prefix)
    for key, spec in schema.items():
        if isinstance(spec, Renamed):
            continue
        name = prefix + key
        present = key in table
        if isinstance(spec, dict):
            out[key] = _validate(src, spec, table.get(key, {}), name + ".", missing)
            continue
        if isinstance(spec, OptionalTable):
            if present:
                out[key] = _validate(src, spec.schema, table[key], name + ".", missing)
            continue
        if not present:
            if spec.default is REQUIRED:
                missing.append(name)
                continue
            if isinstance(spec, Axes):
                out[key] = [float(spec.default)] * 3
            else:
                out[key] = list(spec.default) if isinstance(spec, ListOf) else spec.default
            continue
        value = table[key]
        if isinstance(spec, Axes):
            item = Key(float, lo=spec.lo, hi=spec.hi)
            vals = value if isinstance(value, list) else [value] * 3
            if len(vals) != 3:
                fail(src, name, f"must be a number or a list of 3 numbers (x, y, z), got {value!r}")
            out[key] = [_check_scalar(src, f"{name}[{i}]", item, v) for i, v in enumerate(vals)]
        elif isinstance(spec, ListOf):
            if not isinstance(value, list) or not spec.min_len <= len(value) <= spec.max_len:
                fail(src, name, f"must be a list of {spec.min_len} to {spec.max_len} items, got {value!r}")
            if spec.table is not None:
                out[key] = [_validate(src, spec.table, v, f"{name}[{i}].", missing) for i, v in enumerate(value)]
            else:
                out[key] = [_check_scalar(src, f"{name}[{i}]", spec.item, v) for i, v in enumerate(value)]
        else:
            out[key] = _check_scalar(src, name, spec, value)
    return out


