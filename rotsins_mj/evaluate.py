"""Navigation against truth: errors in SI (rad, m/s, m), and running maxima over a stream.

Attitude error phi (rad) is the small-angle vector of C_est = (I - [phi x]) C_true in the ENU
frame: phi_E, phi_N are the level (tilt) errors, phi_U the heading error. Position error is north
and east metres on the local meridian and parallel.
"""

from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numba
import numpy as np
from numba.extending import register_jitable

from .earth import radii
from .rotations import attitude_error, euler_of, qmul, quat_about_z, quat_mul, rotvec_of
from .userror import UserError


@dataclass
class Errors:
    """Errors at epochs i0 ..: att (n, 3) rad, vel (n, 3) m/s, pos_ne (n, 2) north/east m."""

    i0: int
    att: np.ndarray
    vel: np.ndarray
    pos_ne: np.ndarray


def errors(i0, q, vel_enu, lla, truth, q_true):
    """Errors of navigation results at epochs i0 .. (attitude q, ENU velocity, lla) against the
    Truth rows of the same epochs; ``q_true`` is the truth attitude the navigated one is compared
    with (truth.q_ns or truth.q_nb). NaN results give NaN errors."""
    j = i0 - truth.i0
    vel, pos = motion_errors(i0, vel_enu, lla, truth)
    return Errors(i0, attitude_error(q, q_true[j:j + len(q)]), vel, pos)


def motion_errors(i0, vel_enu, lla, truth):
    """Velocity (n, 3) m/s and north/east position (n, 2) m errors at epochs i0 .. against the
    Truth rows of the same epochs."""
    sl = slice(i0 - truth.i0, i0 - truth.i0 + len(vel_enu))
    d = lla - truth.lla[sl]
    lat, h = truth.lla[sl, 0], truth.lla[sl, 2]
    return vel_enu - truth.vel_enu[sl], np.stack(position_error(d[:, 0], d[:, 1], lat, h), -1)


@register_jitable
def position_error(d_lat, d_lon, lat, h):
    """North and east error (m) of a geodetic error (d_lat, d_lon) at the true latitude and height;
    scalars or arrays (compiled into kernels too)."""
    r_m, r_n = radii(lat)
    return d_lat * (r_m + h), d_lon * (r_n + h) * np.cos(lat)


def integrated_frame(scheme, out, truth):
    """The attitude of the frame a scheme integrates (from its SchemeOutput ``out``) and that
    frame's truth at the Truth's own epochs: improved, the IMU (q_ns); conventional, the IMU
    turned back by the measured angle, s Rz(-alpha_m), against s Rz(-alpha)."""
    if scheme == "improved":
        return out.q_ns, truth.q_ns
    return out.q_nb, quat_mul(truth.q_ns, quat_about_z(-truth.turntable_angle))


def euler_errors(q_est, q_true):
    """Roll, pitch and heading errors (rad), estimated minus true, (n, 3); heading is clockwise
    from north (minus yaw), roll and heading wrapped to (-pi, pi]. NaN attitudes give NaN."""
    return np.stack(_euler_error(*np.moveaxis(np.asarray(q_est, float), -1, 0),
                                 *np.moveaxis(np.asarray(q_true, float), -1, 0)), -1)


@register_jitable
def _euler_error(ew, ex, ey, ez, tw, tx, ty, tz):
    """euler_errors of one estimated and one true quaternion by components (or arrays of them)."""
    (r_e, p_e, y_e), (r_t, p_t, y_t) = euler_of(ew, ex, ey, ez), euler_of(tw, tx, ty, tz)
    return _wrap(r_e - r_t), p_e - p_t, _wrap(y_t - y_e)


@register_jitable
def _wrap(a):
    """An angle difference (rad) wrapped to (-pi, pi]."""
    return np.pi - np.remainder(np.pi - a, 2.0 * np.pi)


#: Columns of a vehicle error Track's rows (after the time column t_s), SI.
TRACK_COLUMNS = ("roll_rad", "pitch_rad", "heading_rad", "vel_east_mps", "vel_north_mps",
                 "pos_north_m", "pos_east_m", "pos_h_m")


def read_evaluation(path, max_rows=None):
    """A run's evaluation.h5: ({scheme: (series, linear)}, motion), the series and predictions
    (M, 9) with columns t_s + TRACK_COLUMNS, the motion (K, 5); with ``max_rows`` every array is
    read strided to at most that many rows. A file that is not one is a one-line UserError."""
    path = Path(path)
    width = 1 + len(TRACK_COLUMNS)
    take = lambda ds: ds[::max(1, -(-len(ds) // max_rows))] if max_rows else ds[()]
    try:
        with h5py.File(path, "r") as f:
            out = {}
            for scheme, g in f.items():
                if not isinstance(g, h5py.Group):
                    continue
                for k in ("series", "linear"):
                    if g[k].ndim != 2 or g[k].shape[1] != width:
                        raise UserError(f"{path}: /{scheme}/{k} has shape {g[k].shape}, expected (M, {width}) "
                                        f"with columns t_s {' '.join(TRACK_COLUMNS)}")
                out[scheme] = (take(g["series"]), take(g["linear"]))
            return out, take(f["motion"])
    except (OSError, KeyError) as exc:
        raise UserError(f"{path}: not a readable run evaluation ({str(exc).splitlines()[0]})") from None


class Track:
    """A scheme's vehicle errors over a stream: maximum absolute values and final values at the
    full rate, and the rows of every ``every``-th epoch (t_s, then TRACK_COLUMNS); and the
    maximum attitude error phi (E, N, U) of the frame the scheme integrates, which leaves out what
    lies between that frame and the vehicle (the mount's deflection)."""

    def __init__(self, rate, every):
        self.rate, self.every = rate, every
        self.max_abs = np.zeros(len(TRACK_COLUMNS))
        self.final = np.full(len(TRACK_COLUMNS), np.nan)
        self.frame_max = np.zeros(3)
        self._rows = []

    def add(self, i0, q_nb, vel_enu, lla, truth, q_frame, q_frame_true):
        """Fold in results at epochs i0 .. against the Truth rows of the same epochs; q_frame is
        the integrated frame's attitude there and q_frame_true its truth at the Truth's epochs
        (see integrated_frame)."""
        sl = slice(i0 - truth.i0, i0 - truth.i0 + len(q_nb))
        rows = np.empty((len(q_nb), len(TRACK_COLUMNS)))
        _track_rows(q_nb, vel_enu, lla, truth.q_nb[sl], truth.vel_enu[sl], truth.lla[sl], q_frame,
                    q_frame_true[sl], rows, self.max_abs, self.frame_max)
        self.final = rows[-1]
        first = -i0 % self.every                       # the rows of epochs that are multiples of every
        if first < len(rows):
            keep = slice(first, None, self.every)
            idx = np.arange(i0 + first, i0 + len(rows), self.every)
            self._rows.append(np.column_stack([idx / self.rate, rows[keep]]))

    def series(self):
        """(M, 9) decimated rows: t_s, then TRACK_COLUMNS."""
        return np.concatenate(self._rows) if self._rows else np.empty((0, 1 + len(TRACK_COLUMNS)))


@numba.njit(cache=True, nogil=True)
def _track_rows(q_nb, vel, lla, q_nb_true, vel_true, lla_true, q_frame, q_frame_true, rows, max_abs, frame_max):
    """Track.add's work in one pass: rows (n, 8) of TRACK_COLUMNS, and the running maxima of
    their absolute values (max_abs) and of the integrated frame's attitude error (frame_max),
    updated in place; NaN results give NaN rows, which the maxima skip."""
    for i in range(rows.shape[0]):
        rows[i, 0], rows[i, 1], rows[i, 2] = _euler_error(q_nb[i, 0], q_nb[i, 1], q_nb[i, 2], q_nb[i, 3],
                                                          q_nb_true[i, 0], q_nb_true[i, 1], q_nb_true[i, 2], q_nb_true[i, 3])
        rows[i, 3], rows[i, 4] = vel[i, 0] - vel_true[i, 0], vel[i, 1] - vel_true[i, 1]
        rows[i, 5], rows[i, 6] = position_error(lla[i, 0] - lla_true[i, 0], lla[i, 1] - lla_true[i, 1],
                                                lla_true[i, 0], lla_true[i, 2])
        rows[i, 7] = np.hypot(rows[i, 5], rows[i, 6])
        for c in range(rows.shape[1]):
            if abs(rows[i, c]) > max_abs[c]:
                max_abs[c] = abs(rows[i, c])
        e, t = q_frame[i], q_frame_true[i]
        w, x, y, z = qmul(t[0], t[1], t[2], t[3], e[0], -e[1], -e[2], -e[3])     # as attitude_error
        phi = rotvec_of(w, x, y, z)
        for c in range(3):
            if abs(phi[c]) > frame_max[c]:
                frame_max[c] = abs(phi[c])


@dataclass
class RunningMax:
    """Maximum absolute errors over a stream, and their history decimated to ``every`` epochs."""

    every: int = 200
    att: np.ndarray = field(default_factory=lambda: np.zeros(3))
    vel: np.ndarray = field(default_factory=lambda: np.zeros(3))
    pos_ne: np.ndarray = field(default_factory=lambda: np.zeros(2))
    pos_h: float = 0.0
    history: list = field(default_factory=list)

    def add(self, e):
        """Fold in a chunk of Errors; NaN rows (unavailable results) are skipped."""
        def peak(x):
            x = np.abs(x)
            return np.where(np.isnan(x), 0.0, x).max(0) if len(x) else 0.0
        self.att = np.maximum(self.att, peak(e.att))
        self.vel = np.maximum(self.vel, peak(e.vel))
        self.pos_ne = np.maximum(self.pos_ne, peak(e.pos_ne))
        self.pos_h = max(self.pos_h, float(peak(np.hypot(*e.pos_ne.T))))
        idx = np.arange(e.i0, e.i0 + len(e.att))
        keep = idx % self.every == 0
        if keep.any():
            self.history.append(np.column_stack([idx[keep], e.att[keep], e.vel[keep], e.pos_ne[keep]]))

    def series(self):
        """(epoch, phi_E, phi_N, phi_U, vE, vN, vU, dN, dE) rows of the decimated history."""
        return np.concatenate(self.history) if self.history else np.empty((0, 9))
