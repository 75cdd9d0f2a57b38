"""Navigation modes, switchable mid-run as ships do: the ``[nav] modes`` schedule and its references.

``[nav] modes = [{ from_h = 0.0, mode = "free" }, { from_h = 10.0, mode = "horizontal-damping",
reference = "truth" }, ...]``: each entry holds from ``from_h`` (hours from the navigation's start,
scenario.nav_start) to the next; before the first, free inertial. Modes:

- ``free``: free inertial (the reference unused);
- ``horizontal-damping``: the Schuler loop damped with the reference velocity (nav.damping);
- ``azimuth-damping``: horizontal damping plus the north difference into the azimuth loop;
- ``aided``: a closed-loop Kalman filter on velocity and position measurements (nav.aided), with
  reference ``truth`` (the truth plus seeded noise) or ``gnss``.

References: ``truth`` (Truth.vel_enu, exact), ``gnss`` (MeasuredChunk.aiding["gnss_vel"], ENU) and
``log`` (MeasuredChunk.aiding["log"]: forward and lateral water speed in the vehicle frame, read as
v^b = (lateral, forward, 0), lateral positive to the right, b's x; turned into the frame the scheme
integrates by the measured turntable angles and into n by the scheme's own attitude, as a ship's
INS must). A sampled reference is held from its latest valid measurement for at most HOLD_S;
beyond (an outage, or before the first), the interval runs free inertial, and the network starts
from zero again when the reference returns (bumpless).
"""

from dataclasses import dataclass

import numpy as np

from .. import units
from ..refusal import UserError
from ..rotations import quat_conj, quat_mul, quat_sb, quat_to_dcm
from .aided import Aided, truth_measurements
from .damping import AZIMUTH, FREE, HORIZONTAL, Damper

AIDED = 3                          #: the aided mode's code in a plan (the damping kernel never sees it)
MODES = {"free": FREE, "horizontal-damping": HORIZONTAL, "azimuth-damping": AZIMUTH, "aided": AIDED}
REFERENCES = ("truth", "log", "gnss")
HOLD_S = 10.0                     #: s a sampled reference is held from its latest valid measurement
_SERIES = {"gnss": "gnss_vel", "log": "log"}                      # reference -> MeasuredChunk.aiding name


@dataclass(frozen=True)
class NavMode:
    """One entry of the schedule: from ``start`` (s, the run's time) on, ``mode`` with ``reference``."""

    start: float
    mode: str
    reference: str

    @property
    def code(self):
        return MODES[self.mode]


def from_table(source, entries, duration_h, nav_start, aiding):
    """The schedule (tuple of NavMode) of the resolved ``[nav] modes`` list; a one-line UserError
    for an entry out of the navigation's time [0, duration_h), not after the one before, an aided
    mode on the log (it measures in the vehicle's axes, which this filter does not model), or a
    sampled reference without its aiding sensor (``aiding``: the names of the scenario's aiding
    tables)."""
    out, last = [], -1.0
    for i, e in enumerate(entries):
        key = f"nav.modes[{i}]"
        if not 0.0 <= e["from_h"] < duration_h:
            raise UserError(f"{source}: key '{key}.from_h' = {e['from_h']:g} is out of range: allowed "
                            f"[0, {duration_h:g}) (hours from the navigation's start, within duration_h)")
        if e["from_h"] <= last:
            raise UserError(f"{source}: key '{key}.from_h' = {e['from_h']:g} is not after the entry before "
                            f"({last:g}): the entries go in increasing from_h")
        if e["mode"] == "aided" and e["reference"] == "log":
            raise UserError(f"{source}: key '{key}.reference' = 'log' is not allowed with mode 'aided': "
                            "one of 'truth', 'gnss'")
        if e["mode"] != "free" and e["reference"] != "truth" and e["reference"] not in aiding:
            raise UserError(f"{source}: key '{key}.reference' = {e['reference']!r} needs the scenario's "
                            f"[aiding.{e['reference']}] table (the aiding sensors); allowed here: 'truth'")
        last = e["from_h"]
        out.append(NavMode(nav_start + e["from_h"] * 3600.0, e["mode"], e["reference"]))
    return tuple(out)


def damped(modes):
    """Whether the schedule damps at all (the linear model then carries the network)."""
    return any(m.code in (HORIZONTAL, AZIMUTH) for m in modes)


def active(modes):
    """Whether the schedule leaves free inertial at all (each scheme then carries a Feedback)."""
    return any(m.code != FREE for m in modes)


@dataclass
class Plan:
    """What a chunk's n intervals from epoch ``first`` run: mode (n,) int8 (FREE, HORIZONTAL,
    AZIMUTH, AIDED); for damping the reference velocity at their ends v_ref (n, 3) m/s (ENU, or
    in the scheme's frame x where in_x (n,) bool: a log's); for the aided filter the measurements
    z_vel, z_pos (n, 3) (NaN where none) and their variances r_diag (n, 4); the scheme's frame
    against s, q_sx (n, 4), or None for s. Every array is per interval, so that the entries of a
    schedule that meet inside one chunk keep their own reference frames and variances."""

    first: int
    mode: np.ndarray
    v_ref: np.ndarray
    in_x: np.ndarray
    z_vel: np.ndarray
    z_pos: np.ndarray
    r_diag: np.ndarray
    q_sx: np.ndarray | None

    def since(self, k):
        """The plan from its interval k on."""
        cut = lambda a: None if a is None else a[k:]
        return Plan(self.first + k, self.mode[k:], self.v_ref[k:], self.in_x[k:], self.z_vel[k:], self.z_pos[k:],
                    self.r_diag[k:], cut(self.q_sx))


class Feedback:
    """One scheme's navigation modes across chunks: its damping network (nav.damping.Damper) and,
    with an aided mode in the schedule, its filter (nav.aided.Aided). ``plan(p)`` takes a chunk's
    Plan; Strapdown.step then calls ``integrate`` in place of nav.strapdown.integrate, which runs
    the plan's stretches in turn: the aided ones by the filter, the others by the damping kernel
    (the plain strapdown where free) on the increments less the filter's drift and bias."""

    def __init__(self, scenario, period):
        self.damper = Damper(scenario.damping, period)
        e = scenario.errors
        self.aided = (Aided(scenario.aided, e["gyro"]["arw_dpsh"] * units.DEG / 60.0,
                            e["accel"]["vrw_ug_per_sqrthz"] * units.MICRO_G, scenario.imu_rate)
                      if any(m.code == AIDED for m in scenario.modes) else None)
        self.was_aided = False
        self.p = None
        self.handed = None                         # (epoch, 1-sigma (N,)) the initialiser left

    def hand_over(self, epoch, sigma):
        """The initialiser's 1-sigma at the navigation's start epoch (alignment.fine.STATES): an
        aided stretch that starts there starts from it (nav.aided.Aided.restart)."""
        self.handed = (epoch, sigma)

    def plan(self, p):
        self.p = p
        return self

    def integrate(self, dtheta, dvel, h_ref, vu_ref, T, q, vel, lla, dth_p, dv_p, vel_p, lla_p, out_q, out_v, out_lla):
        n = len(dtheta)
        p, self.p = self.p, self.p.since(n)
        aided = p.mode[:n] == AIDED
        cuts = np.r_[0, np.flatnonzero(np.diff(aided)) + 1, n]
        state = (q, vel, lla, dth_p, dv_p, vel_p, lla_p)
        for a, b in zip(cuts[:-1], cuts[1:]):
            s = slice(a, b)
            outs = (out_q[s], out_v[s], out_lla[s])
            q_sx = None if p.q_sx is None else p.q_sx[s]
            if aided[a]:
                if not self.was_aided:
                    e = p.first + a
                    self.aided.restart(e, self.handed[1] if self.handed and self.handed[0] == e else None)
                self.damper.net[:] = 0.0               # damping after the filter starts from zero
                self.aided.integrate(dtheta[s], dvel[s], h_ref[s], vu_ref[s], T, q_sx, p.z_vel[s], p.z_pos[s],
                                     p.r_diag[s], *state, *outs)
            else:
                th, dv = self._compensated(dtheta[s], dvel[s], q_sx, T)
                self.damper.plan(p.mode[s], p.v_ref[s], p.in_x[s]).integrate(th, dv, h_ref[s], vu_ref[s], T, *state, *outs)
            self.was_aided = bool(aided[a])

    def _compensated(self, dtheta, dvel, q_sx, T):
        """The increments less the filter's drift and bias (none without a filter), in x."""
        if self.aided is None or not (np.any(self.aided.gyro_bias) or np.any(self.aided.accel_bias)):
            return dtheta, dvel
        g, a = self.aided.gyro_bias, self.aided.accel_bias
        if q_sx is not None:                           # C_xs b, C_xs = C_sx^T
            C_sx = quat_to_dcm(q_sx)
            g, a = np.einsum("nji,j->ni", C_sx, g), np.einsum("nji,j->ni", C_sx, a)
        return np.ascontiguousarray(dtheta - g * T), np.ascontiguousarray(dvel - a * T)


class References:
    """Per scheme, the Plan of a chunk's intervals: modes, reference velocities, measurements;
    holds each sampled reference's latest measurement across chunks."""

    def __init__(self, scenario):
        self.modes = scenario.modes
        self.rate = scenario.imu_rate
        self.aided = scenario.aided
        self.starts = np.array([round(m.start * self.rate) for m in self.modes], np.int64)
        self.held = {}                          # reference -> (epoch, value) of its latest valid measurement

    def plan(self, chunk, first, n, q_sx, axes):
        """The Plan of the n intervals from epoch ``first`` of MeasuredChunk ``chunk``, the
        references at their ends; ``q_sx`` (n, 4) the scheme's frame against the IMU at those
        ends (None: the IMU frame), ``axes`` the turntable's."""
        ends = first + 1 + np.arange(n)
        which = np.searchsorted(self.starts, first + np.arange(n), side="right") - 1
        nan = np.full((n, 3), np.nan)
        p = Plan(first, np.zeros(n, np.int8), np.zeros((n, 3)), np.zeros(n, bool), nan, nan.copy(), np.ones((n, 4)), q_sx)
        for k in np.unique(which[which >= 0]):
            entry, sel = self.modes[k], which == k
            if entry.code == FREE:
                continue
            p.mode[sel] = entry.code
            if entry.code == AIDED:
                self._measurements(p, chunk, entry.reference, sel, ends[sel])
            elif entry.reference == "truth":
                tr = chunk.ideal.truth
                p.v_ref[sel] = tr.vel_enu[ends[sel] - tr.i0]
            else:
                vals, ok = self._held(chunk, entry.reference, ends[sel])
                if entry.reference == "log":
                    p.in_x[sel] = True
                    vals = _log_in_x(vals, chunk.encoder[ends[sel] - chunk.ideal.truth.i0], None if q_sx is None
                                     else q_sx[sel], axes)
                p.v_ref[sel] = vals
                p.mode[np.flatnonzero(sel)[~ok]] = FREE
        return p

    def _measurements(self, p, chunk, reference, sel, ends):
        """The aided filter's measurements at the interval ends ``ends`` of the plan's rows ``sel``."""
        a = self.aided
        if reference == "truth":
            every = max(1, round(a["update_s"] * self.rate))
            sv, sp = a["velocity_sigma_mps"], a["position_sigma_m"]
            p.z_vel[sel], p.z_pos[sel] = truth_measurements(chunk.ideal.truth, ends, every, sv, sp, a["seed"])
            p.r_diag[sel] = [sv * sv, sv * sv, sp * sp, sp * sp]
            return
        vel, pos = _series(chunk, "gnss_vel"), _series(chunk, "gnss_pos")
        rows = np.flatnonzero(sel)
        for s, z in ((vel, p.z_vel), (pos, p.z_pos)):
            at = np.searchsorted(ends, s.epoch)
            hit = (at < len(ends)) & (ends[np.minimum(at, len(ends) - 1)] == s.epoch) & s.valid
            z[rows[at[hit]]] = np.asarray(s.value, float)[hit]
        sig_n, sig_e = pos.sigma[0], pos.sigma[1]         # m north, east (sensors.aiding.GnssSpec.sigma)
        p.r_diag[sel] = [vel.sigma[0] ** 2, vel.sigma[1] ** 2, sig_e ** 2, sig_n ** 2]

    def _held(self, chunk, reference, ends):
        """The reference's latest valid measurement at each epoch of ``ends`` (m, 3), and whether
        it is at most HOLD_S old (m,) bool."""
        s = _series(chunk, _SERIES[reference])
        epochs, values = s.epoch[s.valid], np.asarray(s.value, float)[s.valid]
        if reference == "log":
            values = np.column_stack([values[:, 1], values[:, 0], np.zeros(len(values))])   # (lateral, forward, 0)
        if reference in self.held:
            e0, v0 = self.held[reference]
            epochs, values = np.r_[e0, epochs], np.vstack([v0, values])
        if not len(epochs):
            return np.zeros((len(ends), 3)), np.zeros(len(ends), bool)
        self.held[reference] = (epochs[-1], values[-1])
        k = np.searchsorted(epochs, ends, side="right") - 1
        ok = (k >= 0) & ((ends - epochs[np.maximum(k, 0)]) <= HOLD_S * self.rate)
        return values[np.maximum(k, 0)], ok


def _series(chunk, name):
    """MeasuredChunk.aiding[name], or a one-line UserError where the build records no aiding."""
    aiding = getattr(chunk, "aiding", None)
    if aiding is None:
        raise UserError(f"nav.modes: the reference needs the aiding sensors' measurements (MeasuredChunk.aiding "
                        f"{name!r}), which this build does not record")
    return aiding[name]


def _log_in_x(v_b, encoder, q_sx, axes):
    """The log's v^b (m, 3) turned into the scheme's frame x: v^x = C_xb v^b, q_xb = q_sx^-1 q_sb
    with q_sb by the measured angles ``encoder`` (m, k) (the IMU frame: q_sx None)."""
    q_xb = quat_sb(encoder, axes)
    if q_sx is not None:
        q_xb = quat_mul(quat_conj(q_sx), q_xb)
    return np.einsum("mij,mj->mi", quat_to_dcm(q_xb), v_b)
