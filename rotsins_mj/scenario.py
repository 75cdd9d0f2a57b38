"""Scenarios: TOML files -> a validated, typed :class:`Scenario`.

Validation is strict: an unknown key, a wrong type or an out-of-range value raises
:class:`~rotsins_mj.refusal.UserError` with one line naming the file, the key and what is allowed.
Engineering units in the file (deg, deg/s, h) are converted to SI here, with :mod:`units`.

Built-in scenarios are the TOML files in ``rotsins_mj/scenarios``; ``rotsins scenarios`` lists them.
"""

import copy
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import tomli_w

from .sensors import aiding, error_models as errors
from .sim import gravity_disturbance
from .sensors.unit import SCHEMA as UNIT_SCHEMA, Unit
from . import units
from .sim.model import DEFAULT_MODEL, MODELS_DIR, load_rig
from .sim.profiles import Sinusoid, Step, SwingProfile, TurntableSchedule
from .sim import route as routes
from .keys import Key, ListOf, OptionalTable, Renamed, fail, validate
from .nav import modes as nav_modes
from .nav.aided import KEYS as AIDED_KEYS, SEED_MAX as AIDED_SEED_MAX
from .nav.damping import KEYS as DAMPING_KEYS, DampingGains
from .nav.schemes import SCHEMES
from .refusal import UserError

BUILTIN_DIR = Path(__file__).resolve().parent / "scenarios"
_SINUSOID = {
    "amplitude_deg": Key(float, lo=0.0, hi=45.0, doc="amplitude, deg"),
    "period_s": Key(float, lo=0.5, hi=3600.0, doc="period, s"),
    "phase_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="phase, deg"),
}

SCHEMA = {
    "name": Key(str, doc="scenario name"),
    "description": Key(str, "", doc="one line for `rotsins scenarios`"),
    "duration_h": Key(float, lo=0.0, hi=720.0, lo_open=True, doc="navigation time, h"),
    "site": {
        "latitude_deg": Key(float, lo=-80.0, hi=80.0, doc="geodetic latitude, deg"),
        "longitude_deg": Key(float, lo=-180.0, hi=180.0, doc="longitude, deg"),
        "height_m": Key(float, 0.0, lo=-500.0, hi=10000.0, doc="ellipsoidal height of the world origin, m"),
    },
    "route": routes.SCHEMA,
    "rates": {
        "imu_hz": Key(int, 200, lo=1, hi=2000, doc="IMU increment rate, Hz"),
        "physics_hz": Key(int, 1000, lo=100, hi=20000, doc="MuJoCo step rate, Hz (a multiple of imu_hz)"),
    },
    "physics": {
        "model": Key(str, DEFAULT_MODEL.name, doc="MJCF file, relative to the package's models/ or absolute, or a built-in "
                                                  "model's name (swing_table: the single-axis turntable; dual_axis: two axes)"),
        "settle_s": Key(float, 5.0, lo=0.5, hi=600.0, doc="hold time before t = 0 for the mount to settle, s"),
    },
    "swing": {
        "ramp_s": Key(float, 30.0, lo=0.0, hi=3600.0, doc="smooth-start ramp of the swing profiles, s"),
        "azimuth": ListOf(table=_SINUSOID, default=[], max_len=8),
        "pitch": ListOf(table=_SINUSOID, default=[], max_len=8),
        "roll": ListOf(table=_SINUSOID, default=[], max_len=8),
    },
    "turntable": {
        "schedule": Key(str, "parked", choices=("parked", "reversal", "positions", "steps"),
                        doc="the turntable's schedule: the shorthands parked, reversal, positions, or the steps below"),
        "scheme": Renamed("schedule"),
        "angle_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="parked angle, and the steps' start, of the outer axis "
                                                                 "(z on the built-in models), deg; any other axis starts at 0"),
        "span_deg": Key(float, 360.0, lo=1.0, hi=3600.0, doc="reversal: rotate 0 -> span -> 0, deg"),
        "angles_deg": ListOf(item=Key(float, lo=-3600.0, hi=3600.0), default=[0.0, 180.0, 270.0, 90.0],
                             min_len=2),
        "rate_dps": Key(float, 6.0, lo=0.0, hi=360.0, lo_open=True, doc="rotation rate, deg/s"),
        "accel_dps2": Key(float, 10.0, lo=0.0, hi=3600.0, lo_open=True, doc="peak angular acceleration, deg/s^2"),
        "dwell_s": Key(float, 0.0, lo=0.0, hi=86400.0, doc="dwell at each angle, s"),
        "steps": ListOf(table={
            "axis": Key(str, "z", doc="the axis the step turns, one of the model's turntable axes (swing_table: z; "
                                      "dual_axis: z, the vehicle's yaw axis, and x, the inner axis on the outer rotor)"),
            "angle_deg": Key(float, lo=-3600.0, hi=3600.0, doc="the turn, signed, deg (not 0)"),
            "rate_dps": Key(float, lo=0.0, hi=360.0, lo_open=True, doc="its rate at most, deg/s"),
            "accel_dps2": Key(float, 10.0, lo=0.0, hi=3600.0, lo_open=True, doc="its peak acceleration, deg/s^2"),
            "dwell_before_s": Key(float, 0.0, lo=0.0, hi=86400.0, doc="rest before it, s"),
            "dwell_after_s": Key(float, 0.0, lo=0.0, hi=86400.0, doc="rest after it, s"),
        }, default=[], max_len=256, doc="schedule = 'steps': the steps of one cycle, from angle_deg, repeated for the run"),
    },
    "errors": errors.SCHEMA,
    "gravity": gravity_disturbance.SCHEMA,
    "unit": UNIT_SCHEMA,
    "aiding": aiding.SCHEMA,
    "alignment": OptionalTable({
        "duration_h": Key(float, 4.0, lo=0.0, hi=48.0, lo_open=True, doc="self-alignment before the navigation, h"),
        "coarse_s": Key(float, 300.0, lo=10.0, hi=172800.0, doc="of it, the coarse alignment, s"),
        "coarse": Key(str, "inertial-frame", choices=("inertial-frame",), doc="coarse alignment method"),
        "fine": Key(str, "kalman", choices=("kalman",), doc="fine alignment method"),
        "velocity": Key(str, "pivot", choices=("pivot", "imu"),
                        doc="the still point whose zero velocity the filter measures: the swing table's centre "
                            "(through the lever arm to the IMU) or the IMU itself (the swing as noise)"),
        "velocity_noise_mps": Key(float, 0.0, lo=0.0, hi=10.0,
                                  doc="1-sigma of that measurement, m/s; 0: from the motion (alignment.initialiser)"),
        "update_s": Key(float, 1.0, lo=0.0, hi=60.0, lo_open=True, doc="the filter's update interval, s"),
        "compensate_increments": Key(bool, True, doc="the estimated gyro drifts and accelerometer biases taken out "
                                                     "of the navigation's increments (the filter's own loop closes "
                                                     "either way)"),
        "feedback": Renamed("compensate_increments"),
    }, doc="self-alignment on the still or swinging base (absent: the navigation starts from the truth with the "
           "[nav] initial errors)"),
    "nav": {
        "initial_level_arcsec": Key(float, 0.0, lo=-3600.0, hi=3600.0, doc="initial tilt error about east and north, arcsec"),
        "initial_heading_arcmin": Key(float, 0.0, lo=-600.0, hi=600.0, doc="initial heading error, arcmin"),
        "schemes": ListOf(item=Key(str), default=[], doc="the navigation schemes to run, by registered name "
                                                          "(rotsins_mj.nav.schemes); empty: every one"),
        "size_effect": Key(bool, True, doc="the schemes remove the size effect of the accelerometers' lever arms "
                                           "(the drawing's, or a calibration's); false: no compensation"),
        "modes": ListOf(table={
            "from_h": Key(float, lo=0.0, hi=720.0, doc="from this time on, h from the navigation's start"),
            "mode": Key(str, choices=tuple(nav_modes.MODES), doc="the navigation mode (rotsins_mj.nav.modes)"),
            "reference": Key(str, "truth", choices=nav_modes.REFERENCES, doc="the reference velocity of a damped mode"),
        }, default=[], max_len=64, doc="the navigation modes, switched mid-run (empty: free inertial throughout)"),
        "damping": {k: Key(float, d, lo=lo, hi=hi, doc=doc) for k, (d, lo, hi, doc) in DAMPING_KEYS.items()},
        "aided": {**{k: Key(float, d, lo=lo, hi=hi, doc=doc) for k, (d, lo, hi, doc) in AIDED_KEYS.items()},
                  "seed": Key(int, 0, lo=0, hi=AIDED_SEED_MAX, doc="reference truth: the seed of the measurements' noise")},
    },
}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario in SI units. ``resolved`` is the full key tree with defaults filled."""

    name: str
    description: str
    duration: float                 # s, simulated: the alignment (if any), then the navigation
    latitude: float                 # rad
    longitude: float                # rad
    height: float                   # m
    imu_rate: int                   # Hz
    physics_rate: int               # Hz
    model_path: Path
    settle: float                   # s
    swing: dict                     # axis name -> SwingProfile
    turntable: TurntableSchedule
    turntable_rate: float           # rad/s, the schedule's rotation rate (0 when parked)
    errors: dict                    # the validated [errors] table (engineering units)
    unit: Unit                      # the unit as built: the [unit] table's draw (sensors.unit)
    size_effect: bool               # [nav] size_effect: the schemes compensate the lever arms
    initial_error: tuple            # initial attitude error phi (E, N, U), rad, in the n-frame
    schemes: tuple                  # the navigation schemes to run, registered names in column order
    alignment: dict | None          # the resolved [alignment] table, None without one
    nav_start: float                # s, when the navigation starts (the alignment's end; 0 without one)
    aiding: dict = field(default_factory=dict)   # the resolved [aiding.<sensor>] tables by sensor (sensors.aiding)
    gravity: gravity_disturbance.GravitySpec = gravity_disturbance.GravitySpec()   # [gravity]: the truth's
    source: str = "<built-in>"
    resolved: dict = field(default_factory=dict, repr=False)
    modes: tuple = ()               # the navigation modes' schedule, nav.modes.NavMode (empty: free inertial)
    damping: DampingGains | None = None   # the damping network's gains ([nav.damping]) at the site
    aided: dict = field(default_factory=dict)   # the resolved [nav.aided] table (nav.aided)
    route: routes.Route | None = None   # the ship's route from the site (None: the still base there)

    @property
    def substeps(self):
        """Physics steps per IMU interval."""
        return self.physics_rate // self.imu_rate

    @property
    def n_epochs(self):
        """Number of IMU intervals N (the dataset has N + 1 epochs)."""
        return int(round(self.duration * self.imu_rate))

    def updated(self, changes, source=None):
        """The scenario with the nested table ``changes`` merged into its resolved one, validated
        again (an error names ``source``, default the scenario's), e.g.
        ``updated({"turntable": {"schedule": "parked"}})``."""
        t = copy.deepcopy(self.resolved)
        _merge(t, changes)
        return from_dict(t, source=source or self.source)

    def with_steps(self, **keys):
        """The scenario with ``keys`` set in every [[turntable.steps]] entry (e.g. dwell_before_s=1.0,
        rate_dps=90.0), validated again."""
        return self.updated({"turntable": {"steps": [dict(s, **keys) for s in self.resolved["turntable"]["steps"]]}})

    def aligned(self):
        """The same scenario perfectly aligned: the navigation starts from the truth (the initial
        errors zero, no self-alignment)."""
        t = copy.deepcopy(self.resolved)
        t.pop("alignment", None)
        t["nav"].update(initial_level_arcsec=0.0, initial_heading_arcmin=0.0)
        return from_dict(t, source=self.source)

    def to_toml(self):
        return tomli_w.dumps(self.resolved)


def _merge(table, new):
    """Merge the nested table ``new`` into ``table`` (in place): its tables key by key, any other
    value replacing the one there."""
    for k, v in new.items():
        if isinstance(v, dict) and isinstance(table.get(k), dict):
            _merge(table[k], v)
        else:
            table[k] = v


def _model_path(src, name):
    """The MJCF file of [physics] model: a path (relative to the package's models/, or absolute)
    or a built-in model's name (the stem of a file there)."""
    p = Path(name)
    if not p.is_absolute():
        p = MODELS_DIR / p
    if not p.is_file() and not p.suffix and p.with_suffix(".xml").is_file():
        p = p.with_suffix(".xml")
    if not p.is_file():
        builtin = ", ".join(sorted(m.stem for m in MODELS_DIR.glob("*.xml")))
        fail(src, "physics.model", f"= {name!r}: MJCF model file not found at {p} (built-in: {builtin})")
    return p


def from_dict(table, source="<dict>"):
    """Validate a parsed TOML table and build the :class:`Scenario`."""
    r = validate(source, SCHEMA, table)
    rates = r["rates"]
    enc = r["errors"]["encoder"]["rate_hz"]
    if enc > rates["imu_hz"] and enc != float("inf"):
        fail(source, "errors.encoder.rate_hz", f"= {enc:g}: allowed (0, {rates['imu_hz']:g}] (rates.imu_hz), "
                                               "or inf for a reading at every IMU epoch")
    offset = r["errors"]["encoder"]["sample_offset_ms"]
    if enc != float("inf") and offset >= 1e3 / enc:
        fail(source, "errors.encoder.sample_offset_ms", f"= {offset:g}: allowed [0, {1e3 / enc:g}) (one sample period "
                                                        "of errors.encoder.rate_hz)")
    if rates["physics_hz"] % rates["imu_hz"]:
        fail(source, "rates.physics_hz", f"= {rates['physics_hz']} must be a whole multiple of "
              f"rates.imu_hz = {rates['imu_hz']}")
    unit = Unit.from_table(r["unit"])
    if unit.time_skew >= 1.0 / rates["imu_hz"]:
        fail(source, "unit.time_skew_ms", f"= {r['unit']['time_skew_ms']:g} draws a skew of {unit.time_skew * 1e3:.3g} ms "
                                          f"with unit.seed = {r['unit']['seed']}: allowed below one IMU period "
                                          f"({1e3 / rates['imu_hz']:g} ms)")
    al = r.get("alignment")
    nav_start = 0.0 if al is None else al["duration_h"] * units.HOUR
    if al is not None and al["coarse_s"] + al["update_s"] > nav_start:
        fail(source, "alignment.coarse_s", f"= {al['coarse_s']:g}: allowed [10, {nav_start - al['update_s']:g}] (the "
                                           "rest of alignment.duration_h, at least one alignment.update_s, is the "
                                           "fine alignment's)")
    aiding.check(source, r.get("aiding", {}), nav_start + r["duration_h"] * units.HOUR, rates["imu_hz"])
    sw = r["swing"]
    swing = {
        axis: SwingProfile(tuple(Sinusoid(c["amplitude_deg"] * units.DEG, c["period_s"],
                                          c["phase_deg"] * units.DEG) for c in sw[axis]), sw["ramp_s"])
        for axis in ("azimuth", "pitch", "roll")
    }
    model = _model_path(source, r["physics"]["model"])
    schedule = _schedule(source, r["turntable"], load_rig(model).turntable_axes)
    site = (r["site"]["latitude_deg"] * units.DEG, r["site"]["longitude_deg"] * units.DEG, r["site"]["height_m"])
    duration = nav_start + r["duration_h"] * units.HOUR
    route = None if "route" not in r else routes.Route.from_table(source, r["route"], site, nav_start, duration)
    return Scenario(
        name=r["name"], description=r["description"], duration=duration,
        latitude=r["site"]["latitude_deg"] * units.DEG, longitude=r["site"]["longitude_deg"] * units.DEG,
        height=r["site"]["height_m"], imu_rate=rates["imu_hz"], physics_rate=rates["physics_hz"],
        model_path=model, settle=r["physics"]["settle_s"],
        swing=swing, turntable=schedule, turntable_rate=schedule.rate, errors=r["errors"], unit=unit,
        size_effect=r["nav"]["size_effect"],
        initial_error=(r["nav"]["initial_level_arcsec"] * units.ARCSEC, r["nav"]["initial_level_arcsec"] * units.ARCSEC,
                       r["nav"]["initial_heading_arcmin"] * units.ARCMIN),
        schemes=_schemes(source, r["nav"]["schemes"]), alignment=al, nav_start=nav_start, aiding=r.get("aiding", {}),
        gravity=gravity_disturbance.GravitySpec.from_table(r["gravity"]), source=source, resolved=r,
        modes=nav_modes.from_table(source, r["nav"]["modes"], r["duration_h"], nav_start, tuple(r.get("aiding", {}))),
        damping=DampingGains.from_table(r["nav"]["damping"], r["site"]["latitude_deg"] * units.DEG, r["site"]["height_m"]),
        aided=r["nav"]["aided"], route=route,
    )


def _schedule(source, tt, axes):
    """The turntable's schedule of a resolved [turntable] table for a model of turntable ``axes``
    (sim.model.Rig.turntable_axes): a shorthand (about z) or its steps, each about one of ``axes``."""
    rate, accel = tt["rate_dps"] * units.DEG, tt["accel_dps2"] * units.DEG
    if tt["schedule"] != "steps" and axes[0] != "z":
        fail(source, "turntable.schedule", f"= {tt['schedule']!r}: the shorthands turn the z axis, first of the model's; "
                                         f"its axes are {', '.join(axes)} (allowed: 'steps')")
    if tt["schedule"] == "parked":
        return TurntableSchedule.visiting((tt["angle_deg"] * units.DEG,), axes=axes)
    if tt["schedule"] == "reversal":
        return TurntableSchedule.visiting((0.0, tt["span_deg"] * units.DEG), rate, accel, tt["dwell_s"], axes)
    if tt["schedule"] == "positions":
        return TurntableSchedule.visiting(tuple(a * units.DEG for a in tt["angles_deg"]), rate, accel, tt["dwell_s"], axes)
    if not tt["steps"]:
        fail(source, "turntable.steps", "is empty: schedule = 'steps' needs at least one [[turntable.steps]]")
    for i, st in enumerate(tt["steps"]):
        if st["angle_deg"] == 0.0:
            fail(source, f"turntable.steps[{i}].angle_deg", "= 0: a step turns (allowed [-3600, 0) or (0, 3600])")
        if st["axis"] not in axes:
            fail(source, f"turntable.steps[{i}].axis", f"= {st['axis']!r} is not allowed: one of "
                                                       f"{', '.join(repr(a) for a in axes)} (the model's turntable axes)")
    return TurntableSchedule(tt["angle_deg"] * units.DEG, tuple(
        Step(st["angle_deg"] * units.DEG, st["rate_dps"] * units.DEG, st["accel_dps2"] * units.DEG,
             st["dwell_before_s"], st["dwell_after_s"], st["axis"]) for st in tt["steps"]), axes)


def _schemes(source, names):
    """The schemes a scenario runs, in the registry's column order: every one for an empty list."""
    for n in names:
        if n not in SCHEMES:
            fail(source, "nav.schemes", f"= {n!r} is not a navigation scheme: allowed {', '.join(SCHEMES)}")
    if len(set(names)) < len(names):
        fail(source, "nav.schemes", f"= {names!r} names a scheme twice")
    return tuple(n for n in SCHEMES if n in names or not names)


def builtin_names():
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def _read(p):
    """The table of TOML file ``p``, or a one-line refusal."""
    try:
        return tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{p}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise UserError(f"{p}: cannot read ({exc.strerror})") from None


def load(name_or_path, hours=None, alignment_hours=None, changes=()):
    """Load a built-in scenario by name or a TOML file by path; ``changes`` are TOML files of
    partial scenarios merged into it in order (e.g. studies.DUAL_AXIS; an error then names them
    all); ``hours`` overrides duration_h (the navigation's time), ``alignment_hours`` the
    self-alignment's alignment.duration_h: 0 drops the [alignment] table (the navigation starts
    from the truth with the [nav] initial errors), a positive value adds one with its defaults if
    the scenario has none."""
    p = Path(name_or_path)
    if not p.suffix and (BUILTIN_DIR / f"{name_or_path}.toml").is_file():
        p = BUILTIN_DIR / f"{name_or_path}.toml"
    elif not p.is_file():
        raise UserError(f"{name_or_path}: no such scenario file, and not a built-in scenario "
                        f"(built-in: {', '.join(builtin_names())})")
    table = _read(p)
    for c in changes:
        _merge(table, _read(Path(c)))
    if hours is not None or alignment_hours is not None:
        # the file's own values, those overridden included (a duration_h absent is --hours')
        validate(str(p), SCHEMA, {"duration_h": hours, **table} if hours is not None else table)
    if hours is not None:
        table["duration_h"] = hours
    if alignment_hours == 0:
        table.pop("alignment", None)
    elif alignment_hours is not None:
        table.setdefault("alignment", {})["duration_h"] = alignment_hours
    return from_dict(table, source=" with ".join(map(str, (p, *changes))))
