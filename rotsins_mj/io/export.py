"""Exports of a dataset for other tools, streamed block by block (a 24 h file in constant memory).

Formats, registered in FORMATS (the ``rotsins export --format`` choices and their help; docs/export.md
says every column, unit and frame mapping):

- ``csv``: imu.csv, imu_ideal.csv, errors.csv (per interval), truth.csv (per epoch, with the
  encoder; the turntable's arrays a column per axis), nav_<scheme>.csv when navigation was written,
  aiding_<series>.csv per aiding series (per measurement), metadata.json (root attributes, the
  per-run errors, the aiding series' sigma). Headers carry the units, ``name [unit]``; our frames
  (ENU, x right / y forward / z up) unchanged.
- ``kf-gins``: imu.txt in KF-GINS's IMU text format (time, then angular and velocity increments,
  IMU axes forward-right-down), truth_imu.nav in its navigation-result format (NED, ZYX Euler
  angles of the IMU), gnss.txt in its GNSS format when the dataset has GNSS, and kf-gins.yaml,
  its configuration: the files, the window, the true initial state, the scenario's IMU and GNSS
  noise (runnable as written when there is GNSS).
- ``psins``: PSINS's [wm vm t] increment array and [att vn pos t] trajectory (ENU, right-front-up,
  as PSINS), and with GNSS its [vn pos t] fixes, as text (imu.txt, avp.txt, gps.txt) and as MATLAB
  arrays ``imu``, ``avp`` (and ``gps``) in psins.mat (MAT v5, written column by column in place,
  read by MATLAB's load and scipy.io.loadmat).

The files are written into a temporary sibling directory OUT.part, renamed to OUT when every one
is complete (an existing OUT must be empty); a failed write removes them all.
"""

import json
import math
import os
import struct
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .atomic import atomic_dir
from .dataset_reader import open_dataset
from .dataset_format import AIDING_SERIES, AIDING_TERMS, AXES, ENCODER_ERRORS, ERROR_SERIES, LAYOUT, NAV_FIELDS, in_version
from .. import units
from ..rotations import dcm_to_euler, quat_to_dcm
from ..refusal import UserError

BLOCK = 1 << 16                         # rows per block read and written

#: Our x right, y forward, z up (and ENU) -> forward, right, down (and NED): v' = P v, C' = P C P.
P_FRD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])

_COMPONENTS = {4: ("w", "x", "y", "z"), 3: ("x", "y", "z"), 6: ("x", "y", "z", "rx", "ry", "rz"), 1: ("",)}
_NAMED = {"vel_enu": ("e", "n", "u"), "lla": ("lat", "lon", "h"), "gravity_disturbance": ("e", "n", "u")}  # by name
_CSV = {
    "imu.csv": ("interval", ["imu/dtheta", "imu/dvel"]),
    "imu_ideal.csv": ("interval", ["imu_ideal/dtheta", "imu_ideal/dvel"]),
    "errors.csv": ("interval", ERROR_SERIES),
    "truth.csv": ("epoch", [p for p in LAYOUT if p.startswith("truth/")] + ["encoder/angle", ENCODER_ERRORS]),
}


def export(path, fmt, out_dir):
    """Export dataset ``path`` in format ``fmt`` (a name of FORMATS) into ``out_dir``; returns
    the paths written."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: --out is a file, not a directory")
    if out.is_dir() and any(out.iterdir()):
        raise UserError(f"{out}: already exists and is not an empty directory; choose another --out")
    with open_dataset(path) as ds, atomic_dir(out) as tmp:
        written = FORMATS[fmt].write(ds, tmp)
    return [out / p.name for p in written]


def _blocks(n):
    for i in range(0, n, BLOCK):
        yield i, min(i + BLOCK, n)


class _Out:
    """A text or binary output file of the export's temporary directory (atomic_dir); a failed
    write, or its close, is an OSError that names the file (atomic_dir makes it the refusal)."""

    def __init__(self, path, mode="w"):
        self.path, self.mode = Path(path), mode

    def __enter__(self):
        self.fh = open(self.path, self.mode)
        return self.fh

    def __exit__(self, exc_type, exc, tb):
        try:
            self.fh.close()
        except OSError as closing:
            if exc is None:
                closing.filename = closing.filename or str(self.path)
                raise
        if isinstance(exc, OSError) and not exc.filename:
            exc.filename = str(self.path)
        return False


# -- csv ------------------------------------------------------------------------------------------

def _columns(path, width, units, axes):
    """Unit-bearing column headers of one array: ``truth/vel_enu`` -> 'vel_e [m/s]', ...;
    errors/<sensor>/<term> -> '<sensor>_<term>_x [unit]', encoder/angle -> 'encoder_angle [rad]';
    a turntable array of several ``axes`` a column per axis, 'encoder_angle_z [rad]', ..."""
    parts = path.split("/")
    leaf = parts[-1]
    name = {"errors": "_".join(parts[1:]), "encoder": "encoder_angle"}.get(parts[0], leaf)
    name = {"vel_enu": "vel"}.get(leaf, name)
    per_axis = path in LAYOUT and LAYOUT[path][1] == (AXES,) and width > 1
    comps = axes if per_axis else _NAMED.get(leaf, _COMPONENTS[width])
    us = units.split(" (")[0].split(", ")
    us = us if len(us) == width else us * width
    if leaf == "lla":
        return [f"{c} [{u}]" for c, u in zip(comps, us)]
    return [f"{name}_{c} [{u}]" if c else f"{name} [{u}]" for c, u in zip(comps, us)]


def _write_csv(ds, file, kind, paths, units):
    paths = [p for p in paths if in_version(p, ds.version)]      # an older file's: those it has
    arrays = [ds.file[p] for p in paths]
    widths = [1 if a.ndim == 1 else a.shape[1] for a in arrays]
    header = ["t_end [s]" if kind == "interval" else "t [s]"]
    for p, w in zip(paths, widths):
        header += _columns(p, w, units[p], ds.axes)
    n = arrays[0].shape[0]
    with _Out(file) as fh:
        fh.write(",".join(header) + "\n")
        for i, j in _blocks(n):
            t = ds.time[i + 1:j + 1] if kind == "interval" else ds.time[i:j]
            block = np.column_stack([t] + [a[i:j].reshape(j - i, -1) for a in arrays])
            np.savetxt(fh, block, fmt="%.17g", delimiter=",")
    return file


def _csv(ds, out):
    units = {p: u for p, (_, _, u) in LAYOUT.items()}
    written = [_write_csv(ds, out / name, kind, paths, units) for name, (kind, paths) in _CSV.items()]
    for scheme, view in ds.nav.items():
        paths = [f"nav/{scheme}/{k}" for k in NAV_FIELDS if getattr(view, k) is not None]
        units.update({p: NAV_FIELDS[p.rsplit("/", 1)[1]][1] for p in paths})
        written.append(_write_csv(ds, out / f"nav_{scheme}.csv", "epoch", paths, units))
    written += [_aiding_csv(out / f"aiding_{name}.csv", name, view) for name, view in ds.aiding.items()]
    meta = dict(ds.attrs)
    meta["per_run_errors"] = {k: ds.file[k][()].tolist() for k, (kind, _, _) in LAYOUT.items()
                              if kind == "run" and k in ds.file}
    meta["per_run_errors_units"] = {k: LAYOUT[k][2] for k in meta["per_run_errors"]}
    meta["aiding_sigma"] = {name: {"sigma": v.sigma.tolist(), "units": v.sigma_units} for name, v in ds.aiding.items()}
    with _Out(out / "metadata.json") as fh:
        json.dump(meta, fh, indent=1)
    return written + [out / "metadata.json"]


def _unit_columns(prefix, names, units_text):
    """'prefix_name [unit]' headers of an aiding array's columns; units_text as the dataset's
    attribute ('rad, rad, m', or one unit for all, a parenthesis after it naming the columns)."""
    us = units_text.split(" (")[0].split(", ")
    us = us if len(us) == len(names) else us * len(names)
    return [f"{prefix}_{c} [{u}]" for c, u in zip(names, us)]


def _aiding_csv(file, name, view):
    """aiding_<series>.csv: t [s], the value's columns, the error's (error_...), the log's current."""
    _, value_units, _, cols = AIDING_SERIES[name]
    header = ["t [s]"] + _unit_columns(name, cols, value_units)
    terms = [t.split("/")[1] for t in AIDING_TERMS if t.startswith(name + "/")]
    for t in terms:
        u, tcols = AIDING_TERMS[f"{name}/{t}"]
        header += _unit_columns(f"{name}_{t}", tcols, u)
    arrays = [view.time, view.value] + [getattr(view, t) for t in terms]
    with _Out(file) as fh:
        fh.write(",".join(header) + "\n")
        for i, j in _blocks(len(view.time)):
            np.savetxt(fh, np.column_stack([a[i:j] for a in arrays]), fmt="%.17g", delimiter=",")
    return file


# -- KF-GINS --------------------------------------------------------------------------------------

def _ned_euler_deg(q_ns):
    """Roll, pitch, yaw (deg) of the IMU in KF-GINS's convention: C_ned_frd = P C_ns P, ZYX."""
    C = P_FRD @ quat_to_dcm(q_ns) @ P_FRD
    roll = np.arctan2(C[:, 2, 1], C[:, 2, 2])
    pitch = np.arcsin(np.clip(-C[:, 2, 0], -1.0, 1.0))
    yaw = np.arctan2(C[:, 1, 0], C[:, 0, 0])
    return np.rad2deg(np.column_stack([roll, pitch, yaw]))


def _kf_gins(ds, out):
    with _Out(out / "imu.txt") as fh:
        for i, j in _blocks(ds.n):
            block = np.column_stack([ds.time[i + 1:j + 1], ds.imu.dtheta[i:j] @ P_FRD.T, ds.imu.dvel[i:j] @ P_FRD.T])
            np.savetxt(fh, block, fmt=["%.9f"] + ["%.16e"] * 6, delimiter=" ")
    with _Out(out / "truth_imu.nav") as fh:
        for i, j in _blocks(ds.n + 1):
            lla = ds.truth.lla[i:j]
            block = np.column_stack([np.zeros(j - i), ds.time[i:j], np.rad2deg(lla[:, :2]), lla[:, 2],
                                     ds.truth.vel_enu[i:j] @ P_FRD.T, _ned_euler_deg(ds.truth.q_ns[i:j])])
            np.savetxt(fh, block, fmt=["%d", "%.9f"] + ["%.12f"] * 2 + ["%.6f"] + ["%.12e"] * 3 + ["%.12f"] * 3)
    written = [out / "imu.txt", out / "truth_imu.nav"]
    if "gnss_pos" in ds.aiding:
        written.append(_kf_gins_gnss(ds.aiding["gnss_pos"], out / "gnss.txt"))
    _kf_gins_config(ds, out / "kf-gins.yaml")
    return written + [out / "kf-gins.yaml"]


def _kf_gins_gnss(view, path):
    """gnss.txt, KF-GINS's 7-column GNSS file: time (s), latitude, longitude (deg), height (m), the
    position's 1-sigma north, east, down (m); the fixes of an outage left out."""
    pos = view.value[()]
    ok = np.isfinite(pos).all(axis=1)
    sigma = np.broadcast_to(view.sigma, (int(ok.sum()), 3))
    block = np.column_stack([view.time[()][ok], np.rad2deg(pos[ok, :2]), pos[ok, 2], sigma])
    with _Out(path) as fh:
        np.savetxt(fh, block, fmt=["%.9f", "%.12f", "%.12f", "%.6f", "%.6f", "%.6f", "%.6f"])
    return path


def _kf_gins_noise(ds):
    """KF-GINS's IMU noise and the 1-sigma of its IMU error states, in its units, per
    forward-right-down axis (our y, x, z), from the dataset's errors as used (errors_toml) and its
    unit's data sheet (scenario_toml's [unit]): the white noise (arw deg/sqrt(h), vrw m/s/sqrt(h)),
    the Gauss-Markov bias instability (gbstd deg/h, abstd mGal, its correlation time corrtime h,
    the gyros'), the scale factors as constants (gsstd = asstd = 0); a bias's initial 1-sigma the
    root sum square of its constant, turn-on and instability, a scale factor's of the typed value
    and the unit's 1-sigma (ppm)."""
    e = tomllib.loads(ds.attrs["errors_toml"])
    sheet = tomllib.loads(ds.attrs["scenario_toml"]).get("unit", {})
    g, a = e["gyro"], e["accel"]
    frd = (1, 0, 2)
    mgal = units.MICRO_G / units.MGAL
    rss = lambda *xs: math.sqrt(sum(x * x for x in xs))
    return {
        "arw": [g["arw_dpsh"]] * 3,
        "vrw": [a["vrw_ug_per_sqrthz"] * units.MICRO_G_PER_SQRT_HZ * math.sqrt(units.HOUR)] * 3,
        "gbstd": [g["instability_dph"]] * 3,
        "abstd": [a["instability_ug"] * mgal] * 3,
        "gsstd": [0.0] * 3,
        "asstd": [0.0] * 3,
        "corrtime": g["instability_tau_s"] / units.HOUR,
        "initbgstd": [rss(g["bias_dph"][i], g["turnon_dph"], g["instability_dph"]) for i in frd],
        "initbastd": [rss(a["bias_ug"][i], a["turnon_ug"], a["instability_ug"]) * mgal for i in frd],
        "initsgstd": [rss(g["scale_ppm"][i], sheet.get("gyro_scale_ppm", 0.0)) for i in frd],
        "initsastd": [rss(a["scale_ppm"][i], sheet.get("accel_scale_ppm", 0.0)) for i in frd],
    }


def _kf_gins_config(ds, path):
    """kf-gins.yaml, KF-GINS's whole configuration: the files (paths relative to the export
    directory, KF-GINS's working directory), the window and the true state at its start, the
    IMU's noise (_kf_gins_noise) and the GNSS's (the initial position and velocity 1-sigma that of
    a fix; the antenna at the IMU site: lever arm 0). KF-GINS starts at the first IMU row at or
    after ``starttime`` and refuses a ``starttime`` before the file's first row; that row, at the
    end of the first interval (time[1]), only fills its increment history, and the state it is
    given is the one at that instant: the truth of epoch 1. The initial attitude's 1-sigma is the
    scenario's initial errors ([nav]: level, level, heading). Without GNSS the file says that
    KF-GINS needs a gnsspath (it reads a GNSS file always)."""
    lla0, v0 = ds.truth.lla[1], ds.truth.vel_enu[1] @ P_FRD.T
    att0 = _ned_euler_deg(ds.truth.q_ns[1:2])[0]
    f = lambda xs: "[ " + ", ".join(f"{x:.12g}" for x in xs) + " ]"
    nav = tomllib.loads(ds.attrs["scenario_toml"]).get("nav", {})
    level, heading = nav.get("initial_level_arcsec", 0.0) / 3600.0, nav.get("initial_heading_arcmin", 0.0) / 60.0
    pos = ds.aiding.get("gnss_pos")
    vel = ds.aiding.get("gnss_vel")
    pos_std = [0.0] * 3 if pos is None else pos.sigma                   # north, east, up = down
    vel_std = [0.0] * 3 if vel is None else vel.sigma[[1, 0, 2]]        # E, N, U -> N, E, D
    n = _kf_gins_noise(ds)
    gnss = ('gnsspath: "gnss.txt"\n' if pos is not None else
            "# gnsspath: the dataset has no GNSS ([aiding.gnss]); KF-GINS needs a GNSS file to run\n")
    with _Out(path) as fh:
        fh.write(f"# From {ds.path.name} (rotsins-mj export --format kf-gins): run it in this directory, "
                 f"KF-GINS kf-gins.yaml\n"
                 f"imupath: \"imu.txt\"\n{gnss}outputpath: \".\"\n"
                 f"imudatalen: 7\nimudatarate: {ds.rate:g}\n"
                 f"starttime: {ds.time[1]:.9f}\nendtime: {ds.time[ds.n]:.9f}\n"
                 f"# the true state of the IMU at starttime, its first row\n"
                 f"initpos: {f([*np.rad2deg(lla0[:2]), lla0[2]])}    # lat, lon [deg], h [m]\n"
                 f"initvel: {f(v0)}    # north, east, down [m/s]\n"
                 f"initatt: {f(att0)}    # roll, pitch, yaw [deg], IMU forward-right-down to NED\n"
                 f"initgyrbias: [ 0, 0, 0 ]\ninitaccbias: [ 0, 0, 0 ]\ninitgyrscale: [ 0, 0, 0 ]\n"
                 f"initaccscale: [ 0, 0, 0 ]\n"
                 f"initposstd: {f(pos_std)}    # north, east, down [m]: a GNSS fix's\n"
                 f"initvelstd: {f(vel_std)}    # north, east, down [m/s]: a GNSS velocity's\n"
                 f"initattstd: {f([level, level, heading])}    # roll, pitch, yaw [deg]: the scenario's [nav] initial errors\n"
                 f"# the scenario's IMU errors (errors_toml), forward-right-down\n"
                 + "".join(f"{k}: {f(n[k])}\n" for k in ("initbgstd", "initbastd", "initsgstd", "initsastd"))
                 + "imunoise:\n"
                 + "".join(f"  {k}: {f(n[k])}\n" for k in ("arw", "vrw", "gbstd", "abstd", "gsstd", "asstd"))
                 + f"  corrtime: {n['corrtime']:.12g}\n"
                 f"antlever: [ 0, 0, 0 ]    # the GNSS antenna at the IMU site, as the dataset's fixes\n")


# -- PSINS ----------------------------------------------------------------------------------------

def _psins_rows(ds, i, j, what):
    """Rows i..j of PSINS's imu = [wm vm t] (per interval) or avp = [att vn pos t] (per epoch)."""
    if what == "imu":
        return np.column_stack([ds.imu.dtheta[i:j], ds.imu.dvel[i:j], ds.time[i + 1:j + 1]])
    roll, pitch, yaw = dcm_to_euler(quat_to_dcm(ds.truth.q_ns[i:j]))
    return np.column_stack([pitch, roll, yaw, ds.truth.vel_enu[i:j], ds.truth.lla[i:j], ds.time[i:j]])


def _psins_gps(ds):
    """PSINS's gps = [vn pos t] (velocity E, N, U m/s, latitude, longitude rad, height m, t s) of
    the fixes outside the outages, or None without GNSS."""
    if "gnss_pos" not in ds.aiding:
        return None
    pos, vel = ds.aiding["gnss_pos"].value[()], ds.aiding["gnss_vel"].value[()]
    ok = np.isfinite(pos).all(axis=1)
    return np.column_stack([vel[ok], pos[ok], ds.aiding["gnss_pos"].time[()][ok]])


def _psins(ds, out):
    gps = _psins_gps(ds)
    sizes = {"imu": (ds.n, 7), "avp": (ds.n + 1, 10), **({} if gps is None else {"gps": gps.shape})}
    with _Out(out / "psins.mat", "wb") as mat:
        mat.write(_mat_header())
        for what, (rows, cols) in sizes.items():
            with _Out(out / f"{what}.txt") as txt:
                base = _mat_begin(mat, what, rows, cols)
                for i, j in _blocks(rows):
                    block = gps[i:j] if what == "gps" else _psins_rows(ds, i, j, what)
                    np.savetxt(txt, block, fmt="%.17g")
                    for c in range(cols):                     # column-major, in place
                        mat.seek(base + (c * rows + i) * 8)
                        mat.write(np.ascontiguousarray(block[:, c], "<f8").tobytes())
                mat.seek(base + rows * cols * 8)
    return [out / f"{what}.txt" for what in sizes] + [out / "psins.mat"]


def _mat_header():
    """The 128-byte MAT v5 header: text, no subsystem data, version 0x0100, little-endian."""
    text = b"MATLAB 5.0 MAT-file, Platform: rotsins-mj export, written column by column"
    return text.ljust(116, b" ") + b"\0" * 8 + struct.pack("<H", 0x0100) + b"IM"


def _mat_begin(fh, name, rows, cols):
    """Write a double matrix element's tags at the end of ``fh``; returns the offset of its data."""
    nbytes = rows * cols * 8
    pname = name.encode().ljust(-(-len(name) // 8) * 8, b"\0")
    body = (struct.pack("<IIII", 6, 8, 6, 0) + struct.pack("<IIii", 5, 8, rows, cols)
            + struct.pack("<II", 1, len(name)) + pname + struct.pack("<II", 9, nbytes))
    if len(body) + nbytes >= 2**32:
        raise UserError(f"{name}: {rows} x {cols} is too large for a MAT v5 variable (4 GiB); use {name}.txt")
    fh.seek(0, os.SEEK_END)
    fh.write(struct.pack("<II", 14, len(body) + nbytes) + body)
    return fh.tell()


@dataclass(frozen=True)
class Format:
    """An export format: ``write(dataset, out_dir)`` returns the paths written; ``help`` is its
    line in ``rotsins export --help``."""

    write: Callable
    help: str


#: The export formats by name, the one list of them.
FORMATS = {
    "csv": Format(_csv, "unit-bearing CSV tables"),
    "kf-gins": Format(_kf_gins, "its IMU text file (forward-right-down), GNSS file, truth and configuration"),
    "psins": Format(_psins, "[wm vm t], [att vn pos t] (and GNSS [vn pos t]) arrays, text and .mat"),
}
