"""The dataset format (schema_version 4) as data: every array's rows, shape and units, and the
root attributes. The writer (:mod:`rotsins_mj.io.dataset_writer`) stamps the units from here and the reader
(:mod:`rotsins_mj.io.dataset_reader`) checks a file against it; docs/dataset-format.md is its prose.

Rows: "interval" arrays have N rows (row k covers [time[k], time[k+1]]), "epoch" arrays N + 1
(row i at time[i]), "run" arrays a fixed shape (one value for the whole run). A trailing width
AXES is the number k of turntable axes (the root attribute ``turntable_axes`` names them): the
turntable's arrays have one column per axis. The aiding sensors' arrays (AIDING) have a row per
measurement, m of them (the length of the series' own ``time``).
"""

from ..nav.scheme import FIELDS, Scheme
from ..nav.schemes import SCHEMES
from ..sensors.aiding import SERIES as AIDING_SERIES, TERMS as AIDING_TERMS
from ..sensors.error_models import CONSTANTS, ENCODER_ERROR, SERIES, TRIADS
from ..sensors.unit import DRAWS

SCHEMA_VERSION = 4
#: Versions the reader reads: 1 is a single-axis file of before, its turntable arrays 1-D and no
#: turntable_axes attribute, read as one column of the axis z (k = 1); 2 a file of before the IMU
#: as built (no accelerometer lever arms, time skew, quadratic term or unit: ADDED_IN); 3 a file
#: of before the aiding sensors and the gravity disturbance (no aiding_series attribute, no
#: /aiding: read as without them; no /truth/gravity_disturbance: its truth had normal gravity).
READS = (1, 2, 3, 4)
AXES = "k"                   # a trailing width: one column per turntable axis

#: path -> (rows, trailing shape, units)
LAYOUT = {
    "time": ("epoch", (), "s"),
    "imu_ideal/dtheta": ("interval", (3,), "rad"),
    "imu_ideal/dvel": ("interval", (3,), "m/s"),
    "imu/dtheta": ("interval", (3,), "rad"),
    "imu/dvel": ("interval", (3,), "m/s"),
    "encoder/angle": ("epoch", (AXES,), "rad"),
    "truth/q_ns": ("epoch", (4,), "1 (w, x, y, z)"),
    "truth/q_nb": ("epoch", (4,), "1 (w, x, y, z)"),
    "truth/vel_enu": ("epoch", (3,), "m/s"),
    "truth/lla": ("epoch", (3,), "rad, rad, m"),
    "truth/turntable_angle": ("epoch", (AXES,), "rad"),
    "truth/mount": ("epoch", (6,), "m, m, m, rad, rad, rad"),
    "truth/drive": ("epoch", (AXES,), "rad"),
    "truth/gravity_disturbance": ("epoch", (3,), "m/s^2 (E, N, U)"),
    **{f"errors/{triad}/{k}": row for i, triad in enumerate(TRIADS) for k, row in
       [*((k, ("interval", (3,), u[i])) for k, u in SERIES.items()),
        *((k, ("run", s, u[i])) for k, (s, u) in CONSTANTS.items() if u[i] is not None)]},
    f"errors/{ENCODER_ERROR}": ("epoch", (AXES,), "rad"),
    **{f"unit/{k}": ("run", s, u) for k, (s, u) in DRAWS.items()},
}
#: The arrays and root attributes a file of an older version lacks: path -> the version that added it.
ADDED_IN = {**{f"errors/accel/{k}": 3 for k in ("quadratic", "lever_arms", "time_skew")},
            **{f"unit/{k}": 3 for k in DRAWS}, "turntable_axes": 2, "unit_seed": 3, "aiding_series": 4,
            "truth/gravity_disturbance": 4}
#: The realized errors' arrays of LAYOUT: per interval, and the encoders' per epoch.
ERROR_SERIES = [f"errors/{t}/{k}" for t in TRIADS for k in SERIES]
ENCODER_ERRORS = f"errors/{ENCODER_ERROR}"

#: /nav/<scheme>/<field> -> (trailing shape, units), all "epoch" rows: the fields a scheme can
#: output (nav.scheme.FIELDS); each scheme's group holds those its registration declares.
NAV_FIELDS = FIELDS

#: Root attributes every complete file carries, and their Python types (turntable_axes: the axes'
#: names outer to inner, space-separated, e.g. "z" or "z x"; not in a schema_version 1 file).
ROOT_ATTRS = {"complete": bool, "schema_version": int, "scenario_name": str, "scenario_toml": str,
              "errors_toml": str, "seed": int, "imu_rate_hz": float, "physics_rate_hz": float,
              "latitude_rad": float, "longitude_rad": float, "height_m": float,
              "rotsins_version": str, "mujoco_version": str, "turntable_axes": str, "unit_seed": int,
              "aiding_series": str}

def aiding_layout(series):
    """The arrays of one aiding series of AIDING_SERIES (sensors.aiding.SERIES), each of m rows,
    one per measurement: /aiding/<series>/<array> -> (trailing shape, units). ``value`` also
    carries the attributes ``sigma`` (k,) and ``sigma_units``; ``error`` is value less the true
    quantity; the log's ``current`` is the sea current its water speed is relative to."""
    k, units = AIDING_SERIES[series][:2]
    arrays = {"time": ((), "s"), "value": ((k,), units), "error": ((k,), AIDING_TERMS[f"{series}/error"][0])}
    arrays.update({t.split("/")[1]: ((len(cols),), u) for t, (u, cols) in AIDING_TERMS.items()
                   if t.startswith(series + "/") and not t.endswith("/error")})
    return {f"aiding/{series}/{a}": v for a, v in arrays.items()}


#: The playback file of a run directory (playback.h5): the truth that poses the model and each
#: scheme's vehicle attitude, every ``playback_every``-th epoch (PLAYBACK_HZ at the IMU rates the
#: scenarios use); path -> (trailing shape, units), rows M = N // every + 1; /nav/<scheme>/q_nb too.
PLAYBACK_HZ = 20
PLAYBACK_LAYOUT = {"time": ((), "s"), "truth/q_nb": ((4,), "1 (w, x, y, z)"), "truth/turntable_angle": ((AXES,), "rad"),
                   "truth/mount": ((6,), "m, m, m, rad, rad, rad")}
PLAYBACK_VERSION = 2
#: Playback versions the reader reads: 1, single-axis, its turntable_angle 1-D (read as k = 1).
PLAYBACK_READS = (1, 2)


def in_version(path, version):
    """Whether a file of schema_version ``version`` holds the array or root attribute ``path``."""
    return ADDED_IN.get(path, 0) <= version


def shape(trailing, k):
    """A trailing shape with AXES made the number k of turntable axes; k None: the layout of
    schema_version 1, where those arrays have no such width (1-D)."""
    return tuple(k if w == AXES else w for w in trailing if w != AXES or k is not None)


def axes_of(attrs):
    """The turntable axes' names (outer to inner) of a file's root attributes: turntable_axes, or
    ("z",) for a file of before it (schema_version 1)."""
    return tuple(str(attrs["turntable_axes"]).split()) if "turntable_axes" in attrs else ("z",)


def playback_every(imu_rate):
    """Epochs between two playback rows: the IMU rate over PLAYBACK_HZ, at least 1."""
    return max(1, round(imu_rate / PLAYBACK_HZ))


def nav_fields(scheme):
    """The fields a scheme's /nav group holds: those the registered scheme outputs, or for a name
    this version does not register, the fields every scheme outputs."""
    outputs = SCHEMES[scheme].outputs if scheme in SCHEMES else Scheme.outputs
    return [k for k in NAV_FIELDS if k in outputs]


def rows(kind, n):
    """Number of rows of an array of row kind ``kind`` in a file of n intervals."""
    return {"interval": n, "epoch": n + 1}[kind]
