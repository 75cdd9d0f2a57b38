"""The calibration file: what a calibration on the turntable found about one IMU unit, for the
navigation of later runs (docs/calibration-format.md, its every field and unit).

One JSON document, format ``rotsins-calibration``, version :data:`VERSION`: the model it was made
on (its name, the sha256 of its MJCF bytes, its turntable axes), the unit (its seed and data
sheet), the estimates of every :class:`~rotsins_mj.sensors.compensation.Compensation` field with
their 1-sigma and which elements the schedule observed, in SI, and a sha256 over the canonical
serialisation of everything else. :func:`write` writes it atomically (io.atomic) and never over
a file unless asked; :func:`read` refuses, in one line naming the file, anything that is not such
a document whole and unedited; :func:`check` refuses a file of another model or axis set and
says, in one line, a file of another unit.
"""

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..refusal import UserError, reason
from ..sensors.compensation import Compensation
from .atomic import write_text_atomic

FORMAT = "rotsins-calibration"
VERSION = 1
#: The versions this reader reads.
READS = (1,)

#: The Compensation fields in the file: (shape, SI unit); () is a scalar.
FIELDS = {
    "gyro_matrix": ((3, 3), "1"),
    "gyro_bias": ((3,), "rad/s"),
    "accel_matrix": ((3, 3), "1"),
    "accel_bias": ((3,), "m/s^2"),
    "accel_quadratic": ((3,), "s^2/m"),
    "lever_arms": ((3, 3), "m"),
    "time_skew": ((), "s"),
}
UNITS = {name: unit for name, (_, unit) in FIELDS.items()}
#: The document's members, in the file's order (sha256 last).
MEMBERS = ("format", "version", "model", "unit", "scenario", "schedule", "duration_s", "rotsins",
           "estimates", "sigma", "observable", "units", "sha256")


@dataclass(frozen=True)
class ModelId:
    """The identity of a model: the MJCF file's name (its stem, as the scenario key physics.model
    names a built-in one), the sha256 of its bytes, and its turntable axes, outer to inner."""

    name: str
    sha256: str
    turntable_axes: tuple

    @classmethod
    def of(cls, rig):
        """The identity of a loaded sim.model.Rig's model."""
        path = Path(rig.path)
        return cls(path.stem, file_sha256(path), tuple(rig.turntable_axes))

    def describe(self):
        return f"{self.name} (turntable axes {', '.join(self.turntable_axes)})"


@dataclass(frozen=True)
class UnitId:
    """The identity of an IMU unit: its manufacturing seed and its data sheet, {key: 1-sigma, SI}."""

    seed: int
    sheet: dict

    @classmethod
    def of(cls, unit):
        """The identity of a sensors.unit.Unit."""
        return cls(int(unit.seed), _sheet(unit.sheet))


@dataclass(frozen=True)
class Made:
    """How the calibration was made: the scenario's name, the schedule's name, the schedule's
    simulated time (s) and the rotsins version."""

    scenario: str
    schedule: str
    duration_s: float
    rotsins: str = __version__


@dataclass(frozen=True)
class Calibration:
    """A calibration: the Compensation it estimates, per field its 1-sigma (same shape, SI) and
    whether each element was observed (bool, same shape: False where the schedule left it at its
    prior), the model and unit it was made on, and how it was made. ``source`` names it in
    messages (the file it was read from)."""

    compensation: Compensation
    sigma: dict
    observable: dict
    model: ModelId
    unit: UnitId
    meta: Made
    source: str = field(default="<calibration>", compare=False)

    def __post_init__(self):
        src = self.source
        for name, value in _fields(self.compensation).items():
            _array(src, f"estimates.{name}", value, float)
        for group, kind in (("sigma", float), ("observable", bool)):
            table = getattr(self, group)
            _members(src, group, table, FIELDS)
            for name in FIELDS:
                a = _array(src, f"{group}.{name}", table[name], kind)
                if kind is float and (a < 0).any():
                    raise UserError(f"{src}: key '{group}.{name}' holds a negative 1-sigma")
        object.__setattr__(self, "sigma", {n: _frozen(self.sigma[n], float) for n in FIELDS})
        object.__setattr__(self, "observable", {n: _frozen(self.observable[n], bool) for n in FIELDS})

    def document(self):
        """The JSON document without its checksum, members in the file's order."""
        comp = _fields(self.compensation)
        return {"format": FORMAT, "version": VERSION,
                "model": {"name": self.model.name, "sha256": self.model.sha256,
                          "turntable_axes": list(self.model.turntable_axes)},
                "unit": {"seed": self.unit.seed, "sheet": dict(self.unit.sheet)},
                "scenario": self.meta.scenario, "schedule": self.meta.schedule,
                "duration_s": float(self.meta.duration_s), "rotsins": self.meta.rotsins,
                "estimates": {n: _plain(comp[n], float) for n in FIELDS},
                "sigma": {n: _plain(self.sigma[n], float) for n in FIELDS},
                "observable": {n: _plain(self.observable[n], bool) for n in FIELDS},
                "units": dict(UNITS)}

    @property
    def sha256(self):
        """The checksum the file records: sha256 of :func:`canonical` (document())."""
        return hashlib.sha256(canonical(self.document())).hexdigest()


def canonical(document):
    """The bytes the checksum is taken over: JSON with keys sorted, no whitespace, ASCII only,
    numbers as Python writes a float (the shortest repr that reads back to the same double)."""
    return json.dumps(document, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def file_sha256(path):
    """The sha256 (hex) of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def write(path, calibration, overwrite=False):
    """Write ``calibration`` to ``path`` whole or not at all (io.atomic); an existing file is a
    UserError unless ``overwrite``. Returns the checksum written."""
    path = Path(path)
    if path.exists() and not overwrite:
        raise UserError(f"{path}: exists; a calibration file is not replaced unless asked (overwrite)")
    doc = calibration.document()
    digest = hashlib.sha256(canonical(doc)).hexdigest()
    write_text_atomic(path, json.dumps(doc | {"sha256": digest}, indent=1, allow_nan=False) + "\n")
    return digest


def read(path):
    """The Calibration in the file ``path``, or a one-line UserError naming it: a file that cannot
    be read, is not JSON (a truncated file among them), is not of this format, is of a version
    this reader does not read, whose checksum does not match its content (edited or damaged), or
    whose members are not those of docs/calibration-format.md."""
    src = str(path)
    doc = _parse(src, path)
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
        raise UserError(f"{src}: not a calibration file (format {found!r}, expected {FORMAT!r})")
    version = doc.get("version")
    if type(version) is not int or version not in READS:
        raise UserError(f"{src}: calibration file version {version!r} is not one this rotsins reads "
                        f"(allowed: {', '.join(map(str, READS))})")
    written = doc.pop("sha256", None)
    try:
        digest = hashlib.sha256(canonical(doc)).hexdigest()
    except ValueError:                              # NaN or Infinity: never written
        digest = None
    if written != digest:
        raise UserError(f"{src}: checksum mismatch: the file was edited or damaged after it was written "
                        f"(recorded sha256 {str(written)[:16]}, content {str(digest)[:16]})")
    return _calibration(src, doc)


def check(calibration, rig, unit):
    """Whether ``calibration`` applies to a run on ``rig`` (sim.model.Rig) with ``unit``
    (sensors.unit.Unit): a UserError for a file of another model or axis set (name, MJCF bytes or
    turntable axes); for another unit a one-line note to say (the compensation is then another
    unit's estimate, and the run goes on with it); None when it is this unit's."""
    src, made, here = calibration.source, calibration.model, ModelId.of(rig)
    if (made.name, made.turntable_axes) != (here.name, here.turntable_axes):
        raise UserError(f"{src}: made on the model {made.describe()}, this run's is {here.describe()}: a calibration "
                        "holds only for the model and axes it was made on")
    if made.sha256 != here.sha256:
        raise UserError(f"{src}: made on {made.name} of MJCF sha256 {made.sha256[:16]}, this run's {rig.path} is "
                        f"{here.sha256[:16]} (the model was edited since): calibrate again on it")
    this = UnitId.of(unit)
    if this == calibration.unit:
        return None
    what = (f"unit seed {calibration.unit.seed}, this run's is {this.seed}" if this.seed != calibration.unit.seed
            else f"unit seed {this.seed} with another data sheet")
    return f"{src}: made on {what}: navigating with another unit's calibration"


def recorded(calibration, unit_seed):
    """What a run's summary says of its unit and compensation: {"unit_seed": N, "calibration":
    {"file": its path, "sha256": its checksum}, or None without one (the nominal compensation)}."""
    return {"unit_seed": int(unit_seed),
            "calibration": None if calibration is None else {"file": calibration.source, "sha256": calibration.sha256}}


def recorded_attrs(calibration):
    """The root attributes of a dataset that records a navigation: calibration_sha256 and
    calibration_file of the calibration its schemes were compensated with ("" both without one)."""
    return {"calibration_sha256": "" if calibration is None else calibration.sha256,
            "calibration_file": "" if calibration is None else calibration.source}


# -- reading ---------------------------------------------------------------------------------------

def _parse(src, path):
    """The JSON value of the file, every object's keys unique."""
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise UserError(f"{src}: no such calibration file") from None
    except OSError as exc:
        raise UserError(f"{src}: cannot read ({reason(exc)})") from None
    except UnicodeDecodeError:
        raise UserError(f"{src}: not a calibration file (not UTF-8 text)") from None
    try:
        return json.loads(text, object_pairs_hook=lambda pairs: _unique(src, pairs))
    except json.JSONDecodeError as exc:
        raise UserError(f"{src}: not a calibration file: not valid JSON ({exc.msg} at line {exc.lineno} column "
                        f"{exc.colno}; a truncated file reads so)") from None


def _unique(src, pairs):
    keys = [k for k, _ in pairs]
    for k in keys:
        if keys.count(k) > 1:
            raise UserError(f"{src}: key {k!r} is given twice in one object")
    return dict(pairs)


def _calibration(src, doc):
    """The Calibration of a checked document (its members validated)."""
    _members(src, "", doc, MEMBERS[:-1])
    model, unit = doc["model"], doc["unit"]
    _members(src, "model", model, ("name", "sha256", "turntable_axes"))
    _members(src, "unit", unit, ("seed", "sheet"))
    _typed(src, "model.name", model["name"], str)
    _typed(src, "model.sha256", model["sha256"], str)
    axes = _typed(src, "model.turntable_axes", model["turntable_axes"], list)
    if not axes or not all(a in ("x", "y", "z") for a in axes):
        raise UserError(f"{src}: key 'model.turntable_axes' = {axes!r}: allowed a list of 'x', 'y', 'z'")
    _typed(src, "unit.seed", unit["seed"], int)
    sheet = _typed(src, "unit.sheet", unit["sheet"], dict)
    for k, v in sheet.items():
        _number(src, f"unit.sheet.{k}", v)
    for key in ("scenario", "schedule", "rotsins"):
        _typed(src, key, doc[key], str)
    _number(src, "duration_s", doc["duration_s"])
    for group in ("estimates", "sigma", "observable", "units"):
        _members(src, group, doc[group], FIELDS)
    if doc["units"] != UNITS:
        wrong = next(n for n in FIELDS if doc["units"][n] != UNITS[n])
        raise UserError(f"{src}: key 'units.{wrong}' = {doc['units'][wrong]!r}: this version's unit is {UNITS[wrong]!r}")
    est = {n: _array(src, f"estimates.{n}", doc["estimates"][n], float) for n in FIELDS}
    comp = Compensation(**{n: float(a) if a.ndim == 0 else a for n, a in est.items()})
    return Calibration(comp, doc["sigma"], doc["observable"],
                       ModelId(model["name"], model["sha256"], tuple(axes)), UnitId(unit["seed"], sheet),
                       Made(doc["scenario"], doc["schedule"], float(doc["duration_s"]), doc["rotsins"]), source=src)


def _members(src, where, table, names):
    """``table`` is an object of exactly the members ``names``."""
    label = f"key '{where}'" if where else "the document"
    if not isinstance(table, dict):
        raise UserError(f"{src}: {label} must be an object, got {type(table).__name__}")
    missing = [n for n in names if n not in table]
    unknown = [k for k in table if k not in names]
    if missing or unknown:
        say = [f"missing {', '.join(missing)}"] * bool(missing) + [f"unknown {', '.join(unknown)}"] * bool(unknown)
        raise UserError(f"{src}: {label} has {'; '.join(say)} (allowed: {', '.join(names)})")


def _typed(src, key, value, kind):
    if not isinstance(value, kind) or (isinstance(value, bool) and kind is not bool):
        raise UserError(f"{src}: key '{key}' must be {kind.__name__}, got {value!r}")
    return value


def _number(src, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise UserError(f"{src}: key '{key}' must be a finite number, got {value!r}")
    return value


def _array(src, key, value, kind):
    """``value`` as an array of FIELDS' shape for its field (the key's last part): finite floats,
    or bools; a UserError naming ``key`` otherwise."""
    shape = FIELDS[key.rsplit(".", 1)[-1]][0]
    try:
        a = np.array(value)
    except ValueError:                               # ragged lists
        a = None
    if a is None or a.shape != shape:
        raise UserError(f"{src}: key '{key}' must have the shape {shape or 'of a number'}, got "
                        f"{'a ragged list' if a is None else a.shape or 'a number'}")
    if kind is bool:
        if a.dtype != bool:
            raise UserError(f"{src}: key '{key}' must hold true or false only")
        return a
    if a.dtype == bool or not np.issubdtype(a.dtype, np.number) or not np.isfinite(a.astype(float)).all():
        raise UserError(f"{src}: key '{key}' must hold finite numbers only")
    return a.astype(np.float64)


# -- writing -----------------------------------------------------------------------------------------

def _fields(compensation):
    """{field: value} of a Compensation, in FIELDS' order; its fields must be FIELDS'."""
    values = {f.name: getattr(compensation, f.name) for f in dataclasses.fields(compensation)}
    if set(values) != set(FIELDS):
        raise TypeError(f"Compensation fields {sorted(values)} are not the file's {sorted(FIELDS)}: "
                        "a new field is a new version of the format")
    return {n: values[n] for n in FIELDS}


def _frozen(value, kind):
    a = np.array(value, dtype=np.float64 if kind is float else bool)
    a.setflags(write=False)
    return a


def _plain(value, kind):
    """An array or scalar as JSON: nested lists of Python floats (or bools); a scalar as one."""
    a = np.asarray(value, dtype=np.float64 if kind is float else bool)
    return a.item() if a.ndim == 0 else a.tolist()


def _sheet(sheet):
    """A unit's data sheet as {key: float}: a dataclass's fields or a mapping's items."""
    items = dataclasses.asdict(sheet) if dataclasses.is_dataclass(sheet) else dict(sheet)
    return {str(k): float(v) for k, v in items.items()}
