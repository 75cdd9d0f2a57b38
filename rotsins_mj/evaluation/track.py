"""Evaluation consumers of the stream: each scheme's errors against the truth, folded in chunk by
chunk (the pipeline's ``add(step)`` interface), with memory bounded by what they keep.

- :class:`SchemeTracks`: per scheme a :class:`Track` of the vehicle errors (maxima, final values,
  rows every ``every`` epochs) and the integrated frame's attitude maxima; the run's evaluation.
- :class:`SchemePeaks`: per scheme a :class:`RunningMax` of the errors of the vehicle or of the
  integrated frame, with a decimated history (Monte Carlo members, closure, linear check).
- :class:`MotionWindow`: the truth's vehicle attitude and turntable angles over the first window.
- :class:`TurntableLag`: the turntable's true angles against their command, for the linear model.
"""

from dataclasses import dataclass, field

import numba
import numpy as np

from ..nav.schemes import SCHEMES
from ..rotations import dcm_to_euler, euler_error_of, heading, qmul, quat_to_dcm, rotvec_of
from .nav_error import nav_errors, position_error

#: Columns of a Track's rows (after the time column t_s), SI: the vehicle's errors, then the
#: attitude error phi (E, N, U) of the frame the scheme integrates (the navigation's own, without
#: the mount's deflection that lies between that frame and the vehicle).
TRACK_COLUMNS = ("roll_rad", "pitch_rad", "heading_rad", "vel_east_mps", "vel_north_mps",
                 "pos_north_m", "pos_east_m", "pos_h_m", "frame_phi_e_rad", "frame_phi_n_rad", "frame_phi_u_rad")
VEHICLE_COLUMNS = 8                  # the first columns: the vehicle's errors


class KeptRows:
    """Where a consumer's decimated rows go: kept in memory (``append(rows)`` (m, width), ``read()``
    (M, width)). A run's go to its evaluation file instead (io.run_dir.EvaluationWriter.rows, the
    same two calls), so that its memory stays flat whatever its length."""

    def __init__(self, width):
        self.width, self._blocks = width, []

    def append(self, rows):
        self._blocks.append(rows)

    def read(self):
        return np.concatenate(self._blocks) if self._blocks else np.empty((0, self.width))


class Track:
    """A scheme's vehicle errors over a stream: maximum absolute values and final values at the
    full rate, and the rows of every ``every``-th epoch (t_s, then TRACK_COLUMNS) into ``store``
    (a KeptRows by default); and the maximum attitude error phi (E, N, U) of the frame the scheme
    integrates, which leaves out what lies between that frame and the vehicle (the mount's
    deflection)."""

    def __init__(self, rate, every, store=None):
        self.rate, self.every = rate, every
        self.store = KeptRows(1 + len(TRACK_COLUMNS)) if store is None else store
        self.max_abs = np.zeros(len(TRACK_COLUMNS))
        self.final = np.full(len(TRACK_COLUMNS), np.nan)

    @property
    def frame_max(self):
        """The maximum absolute attitude error (E, N, U) of the integrated frame, rad."""
        return self.max_abs[VEHICLE_COLUMNS:]

    def add(self, i0, q_nb, vel_enu, lla, truth, q_frame, q_frame_true):
        """Fold in results at epochs i0 .. against the Truth rows of the same epochs; q_frame is
        the integrated frame's attitude there and q_frame_true its truth at the Truth's epochs
        (see integrated_frame)."""
        sl = slice(i0 - truth.i0, i0 - truth.i0 + len(q_nb))
        rows = np.empty((len(q_nb), len(TRACK_COLUMNS)))
        _track_rows(q_nb, vel_enu, lla, truth.q_nb[sl], truth.vel_enu[sl], truth.lla[sl], q_frame,
                    q_frame_true[sl], rows, self.max_abs)
        self.final = rows[-1]
        first = -i0 % self.every                       # the rows of epochs that are multiples of every
        if first < len(rows):
            keep = slice(first, None, self.every)
            idx = np.arange(i0 + first, i0 + len(rows), self.every)
            self.store.append(np.column_stack([idx / self.rate, rows[keep]]))

    def series(self):
        """(M, 1 + len(TRACK_COLUMNS)) decimated rows: t_s, then TRACK_COLUMNS."""
        return self.store.read()


@numba.njit(cache=True, nogil=True)
def _track_rows(q_nb, vel, lla, q_nb_true, vel_true, lla_true, q_frame, q_frame_true, rows, max_abs):
    """Track.add's work in one pass: rows (n, 11) of TRACK_COLUMNS, and the running maxima of
    their absolute values (max_abs), updated in place; NaN results give NaN rows, which the maxima
    skip."""
    for i in range(rows.shape[0]):
        rows[i, 0], rows[i, 1], rows[i, 2] = euler_error_of(q_nb[i, 0], q_nb[i, 1], q_nb[i, 2], q_nb[i, 3],
                                                          q_nb_true[i, 0], q_nb_true[i, 1], q_nb_true[i, 2], q_nb_true[i, 3])
        rows[i, 3], rows[i, 4] = vel[i, 0] - vel_true[i, 0], vel[i, 1] - vel_true[i, 1]
        rows[i, 5], rows[i, 6] = position_error(lla[i, 0] - lla_true[i, 0], lla[i, 1] - lla_true[i, 1],
                                                lla_true[i, 0], lla_true[i, 2])
        rows[i, 7] = np.hypot(rows[i, 5], rows[i, 6])
        e, t = q_frame[i], q_frame_true[i]
        w, x, y, z = qmul(t[0], t[1], t[2], t[3], e[0], -e[1], -e[2], -e[3])     # as attitude_error
        rows[i, 8], rows[i, 9], rows[i, 10] = rotvec_of(w, x, y, z)
        for c in range(rows.shape[1]):
            if abs(rows[i, c]) > max_abs[c]:
                max_abs[c] = abs(rows[i, c])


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
        """Fold in a chunk of NavErrors; NaN rows (unavailable results) are skipped."""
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


class SchemeTracks(dict):
    """{scheme: Track} of the schemes a stream navigates, every ``every``-th epoch kept (in
    ``stores[scheme]``, see Track); a consumer."""

    def __init__(self, schemes, rate, every, stores=None):
        super().__init__({name: Track(rate, every, None if stores is None else stores[name]) for name in schemes})

    def add(self, navigated):
        tr = navigated.truth
        for name, o in navigated.nav.items():
            if name in self:
                q, q_true = SCHEMES[name].integrated_frame(o, tr, navigated.chunk.encoder)
                self[name].add(o.i0, o.q_nb, o.vel_enu, o.lla, tr, q, q_true)


class SchemePeaks(dict):
    """{scheme: RunningMax} of the schemes a stream navigates; a consumer. ``frame`` "vehicle"
    compares the vehicle attitude q_nb with the truth's, "integrated" the attitude of the frame
    each scheme integrates (Scheme.integrated_frame); the history keeps every ``every``-th epoch."""

    def __init__(self, schemes, frame="vehicle", every=1 << 62):
        if frame not in ("vehicle", "integrated"):
            raise ValueError(f"frame = {frame!r}: allowed 'vehicle', 'integrated'")
        super().__init__({name: RunningMax(every=every) for name in schemes})
        self.frame = frame

    def add(self, navigated):
        tr = navigated.truth
        for name, o in navigated.nav.items():
            if name in self:
                q, q_true = ((o.q_nb, tr.q_nb) if self.frame == "vehicle" else
                             SCHEMES[name].integrated_frame(o, tr, navigated.chunk.encoder))
                self[name].add(nav_errors(o.i0, q, o.vel_enu, o.lla, tr, q_true))


class MotionWindow:
    """The truth's vehicle attitude and turntable angles over the first ``window_s`` seconds,
    decimated to ``rate_hz``; a consumer. ``array()``: (K, 4 + k) rows t_s, roll, pitch, heading,
    then the k turntable axes' angles (rad)."""

    def __init__(self, scenario, window_s, rate_hz):
        self.every = max(1, round(scenario.imu_rate / rate_hz))
        self.end = round(min(window_s, scenario.duration) * scenario.imu_rate)
        self.rate = scenario.imu_rate
        self.width = 4 + len(scenario.turntable.axes)
        self.rows = []

    def add(self, navigated):
        truth = navigated.truth
        idx = np.arange(truth.i0, truth.i0 + len(truth.q_nb))
        keep = (idx % self.every == 0) & (idx <= self.end)
        if keep.any():
            roll, pitch, yaw = dcm_to_euler(quat_to_dcm(truth.q_nb[keep]))
            self.rows.append(np.column_stack([idx[keep] / self.rate, roll, pitch, heading(yaw),
                                              truth.turntable_angle[keep]]))

    def array(self):
        return np.concatenate(self.rows) if self.rows else np.empty((0, self.width))


class TurntableLag:
    """The turntable's true angles minus the commanded ones (rad, each axis) every ``every``
    epochs: the servo's tracking lag and the rate instability's angle, which the paper's
    conventional scheme takes for rotation of the vehicle and which only the truth holds; a
    consumer, its rows (t_s, then each axis's lag) into ``store`` (a KeptRows by default).
    ``function()`` interpolates it for evaluation.linear.predict's ``lag``."""

    def __init__(self, scenario, every, store=None):
        self.sc, self.every = scenario, every
        self.store = KeptRows(1 + len(scenario.turntable.axes)) if store is None else store

    def add(self, navigated):
        truth = navigated.truth
        first = -truth.i0 % self.every
        idx = np.arange(truth.i0 + first, truth.i0 + len(truth), self.every)
        if len(idx):
            t = idx / self.sc.imu_rate
            self.store.append(np.column_stack([t, truth.turntable_angle[idx - truth.i0] - self.sc.turntable(t)[0]]))

    def function(self):
        """lag(t) (t.shape + (k,)) by linear interpolation between the samples of each axis, or
        None before any."""
        rows = self.store.read()
        if not len(rows):
            return None
        t, lag = rows[:, 0], rows[:, 1:]
        return lambda tq: np.stack([np.interp(tq, t, lag[:, j]) for j in range(lag.shape[1])], -1)
