"""Scenarios: TOML files -> a validated, typed :class:`Scenario`.

Validation is strict: an unknown key, a wrong type or an out-of-range value raises
:class:`~rotsins_mj.userror.UserError` with one line naming the file, the key and what is allowed.
Engineering units in the file (deg, deg/s, h) are converted to SI here, with :mod:`units`.

Built-in scenarios are the TOML files in ``rotsins_mj/scenarios``; ``rotsins scenarios`` lists them.
"""

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from . import units
from .model import DEFAULT_MODEL, MODELS_DIR
from .motion import Sinusoid, SwingProfile, TurntableSchedule
from .userror import UserError

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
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


_SINUSOID = {
    "amplitude_deg": Key(float, lo=0.0, hi=45.0, doc="amplitude, deg"),
    "period_s": Key(float, lo=0.5, hi=3600.0, doc="period, s"),
    "phase_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="phase, deg"),
}

SCHEMA = {
    "name": Key(str, doc="scenario name"),
    "description": Key(str, "", doc="one line for `rotsins scenarios`"),
    "duration_h": Key(float, lo=0.0, hi=240.0, lo_open=True, doc="navigation time, h"),
    "site": {
        "latitude_deg": Key(float, lo=-80.0, hi=80.0, doc="geodetic latitude, deg"),
        "longitude_deg": Key(float, lo=-180.0, hi=180.0, doc="longitude, deg"),
        "height_m": Key(float, 0.0, lo=-500.0, hi=10000.0, doc="ellipsoidal height of the world origin, m"),
    },
    "rates": {
        "imu_hz": Key(int, 200, lo=1, hi=2000, doc="IMU increment rate, Hz"),
        "physics_hz": Key(int, 1000, lo=100, hi=20000, doc="MuJoCo step rate, Hz (a multiple of imu_hz)"),
    },
    "physics": {
        "model": Key(str, DEFAULT_MODEL.name, doc="MJCF file, relative to models/ or absolute"),
        "settle_s": Key(float, 5.0, lo=0.5, hi=600.0, doc="hold time before t = 0 for the mount to settle, s"),
    },
    "swing": {
        "ramp_s": Key(float, 30.0, lo=0.0, hi=3600.0, doc="smooth-start ramp of the swing profiles, s"),
        "azimuth": ListOf(table=_SINUSOID, default=[], max_len=8),
        "pitch": ListOf(table=_SINUSOID, default=[], max_len=8),
        "roll": ListOf(table=_SINUSOID, default=[], max_len=8),
    },
    "turntable": {
        "scheme": Key(str, "parked", choices=("parked", "reversal", "positions"), doc="rotation scheme"),
        "angle_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="parked angle, deg"),
        "span_deg": Key(float, 360.0, lo=1.0, hi=3600.0, doc="reversal: rotate 0 -> span -> 0, deg"),
        "angles_deg": ListOf(item=Key(float, lo=-3600.0, hi=3600.0), default=[0.0, 180.0, 270.0, 90.0],
                             min_len=2),
        "rate_dps": Key(float, 6.0, lo=0.0, hi=360.0, lo_open=True, doc="rotation rate, deg/s"),
        "accel_dps2": Key(float, 10.0, lo=0.0, hi=3600.0, lo_open=True, doc="peak angular acceleration, deg/s^2"),
        "dwell_s": Key(float, 0.0, lo=0.0, hi=86400.0, doc="dwell at each angle, s"),
    },
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario in SI units. ``resolved`` is the full key tree with defaults filled."""

    name: str
    description: str
    duration: float                 # s
    latitude: float                 # rad
    longitude: float                # rad
    height: float                   # m
    imu_rate: int                   # Hz
    physics_rate: int               # Hz
    model_path: Path
    settle: float                   # s
    swing: dict                     # axis name -> SwingProfile
    turntable: TurntableSchedule
    source: str = "<built-in>"
    resolved: dict = field(default_factory=dict, repr=False)

    @property
    def substeps(self):
        """Physics steps per IMU interval."""
        return self.physics_rate // self.imu_rate

    @property
    def n_epochs(self):
        """Number of IMU intervals N (the dataset has N + 1 epochs)."""
        return int(round(self.duration * self.imu_rate))

    def to_toml(self):
        return tomli_w.dumps(self.resolved)


def _fail(src, key, msg):
    raise UserError(f"{src}: key '{key}' {msg}")


def _check_scalar(src, key, spec, value):
    if spec.kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if spec.kind is int and isinstance(value, float) and value.is_integer():
        value = int(value)
    if not isinstance(value, spec.kind) or isinstance(value, bool) != (spec.kind is bool):
        _fail(src, key, f"must be {spec.kind.__name__}, got {value!r}")
    if spec.choices and value not in spec.choices:
        _fail(src, key, f"= {value!r} is not allowed: {spec.allowed()}")
    if spec.kind in (int, float):
        if isinstance(value, float) and not math.isfinite(value):
            _fail(src, key, f"= {value!r} is not finite: allowed {spec.allowed()}")
        below = spec.lo is not None and (value <= spec.lo if spec.lo_open else value < spec.lo)
        above = spec.hi is not None and value > spec.hi
        if below or above:
            _fail(src, key, f"= {value!r} is out of range: allowed {spec.allowed()}")
    return value


def _validate(src, schema, table, prefix=""):
    if not isinstance(table, dict):
        _fail(src, prefix.rstrip("."), f"must be a table, got {table!r}")
    out = {}
    for key in table:
        if key not in schema:
            allowed = ", ".join(prefix + k for k in schema)
            raise UserError(f"{src}: unknown key '{prefix}{key}' (allowed here: {allowed})")
    for key, spec in schema.items():
        name = prefix + key
        present = key in table
        if isinstance(spec, dict):
            out[key] = _validate(src, spec, table.get(key, {}), name + ".")
            continue
        if not present:
            if spec.default is REQUIRED:
                _fail(src, name, "is required")
            out[key] = list(spec.default) if isinstance(spec, ListOf) else spec.default
            continue
        value = table[key]
        if isinstance(spec, ListOf):
            if not isinstance(value, list) or not spec.min_len <= len(value) <= spec.max_len:
                _fail(src, name, f"must be a list of {spec.min_len} to {spec.max_len} items, got {value!r}")
            if spec.table is not None:
                out[key] = [_validate(src, spec.table, v, f"{name}[{i}].") for i, v in enumerate(value)]
            else:
                out[key] = [_check_scalar(src, f"{name}[{i}]", spec.item, v) for i, v in enumerate(value)]
        else:
            out[key] = _check_scalar(src, name, spec, value)
    return out


def _model_path(src, name):
    p = Path(name)
    if not p.is_absolute():
        p = MODELS_DIR / p
    if not p.is_file():
        _fail(src, "physics.model", f"= {name!r}: MJCF model file not found at {p}")
    return p


def from_dict(table, source="<dict>"):
    """Validate a parsed TOML table and build the :class:`Scenario`."""
    r = _validate(source, SCHEMA, table)
    rates = r["rates"]
    if rates["physics_hz"] % rates["imu_hz"]:
        _fail(source, "rates.physics_hz", f"= {rates['physics_hz']} must be a whole multiple of "
              f"rates.imu_hz = {rates['imu_hz']}")
    sw = r["swing"]
    swing = {
        axis: SwingProfile(tuple(Sinusoid(c["amplitude_deg"] * units.DEG, c["period_s"],
                                          c["phase_deg"] * units.DEG) for c in sw[axis]), sw["ramp_s"])
        for axis in ("azimuth", "pitch", "roll")
    }
    tt = r["turntable"]
    rate, accel = tt["rate_dps"] * units.DEG, tt["accel_dps2"] * units.DEG
    if tt["scheme"] == "parked":
        schedule = TurntableSchedule((tt["angle_deg"] * units.DEG,))
    elif tt["scheme"] == "reversal":
        schedule = TurntableSchedule((0.0, tt["span_deg"] * units.DEG), rate, accel, tt["dwell_s"])
    else:
        angles = tuple(a * units.DEG for a in tt["angles_deg"])
        schedule = TurntableSchedule(angles, rate, accel, tt["dwell_s"])
    return Scenario(
        name=r["name"], description=r["description"], duration=r["duration_h"] * units.HOUR,
        latitude=r["site"]["latitude_deg"] * units.DEG, longitude=r["site"]["longitude_deg"] * units.DEG,
        height=r["site"]["height_m"], imu_rate=rates["imu_hz"], physics_rate=rates["physics_hz"],
        model_path=_model_path(source, r["physics"]["model"]), settle=r["physics"]["settle_s"],
        swing=swing, turntable=schedule, source=source, resolved=r,
    )


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def load(name_or_path, hours=None):
    """Load a built-in scenario by name or a TOML file by path; ``hours`` overrides duration_h."""
    p = Path(name_or_path)
    if not p.suffix and (BUILTIN_DIR / f"{name_or_path}.toml").is_file():
        p = BUILTIN_DIR / f"{name_or_path}.toml"
    elif not p.is_file():
        raise UserError(f"{name_or_path}: no such scenario file, and not a built-in scenario "
                        f"(built-in: {', '.join(builtin_names())})")
    try:
        table = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{p}: not valid TOML: {exc}") from None
    if hours is not None:
        table["duration_h"] = hours
    return from_dict(table, source=str(p))
