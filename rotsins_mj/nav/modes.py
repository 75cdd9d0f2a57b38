"""Navigation modes, switchable mid-run as ships do: the ``[nav] modes`` schedule and its references.

``[nav] modes = [{ from_h = 0.0, mode = "free" }, { from_h = 10.0, mode = "horizontal-damping",
reference = "truth" }, ...]``: each entry holds from ``from_h`` (hours from the navigation's start,
scenario.nav_start) to the next; before the first, free inertial. Modes:

- ``free``: free inertial (the reference unused);
- ``horizontal-damping``: the Schuler loop damped with the reference velocity (nav.damping);
- ``azimuth-damping``: horizontal damping plus the north difference into the azimuth loop;
- ``aided``: a Kalman filter on velocity (and position) measurements; not built yet (refused).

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

from ..refusal import UserError
from ..rotations import quat_conj, quat_mul, quat_sb, quat_to_dcm
from .damping import AZIMUTH, FREE, HORIZONTAL

MODES = {"free": FREE, "horizontal-damping": HORIZONTAL, "azimuth-damping": AZIMUTH, "aided": None}
REFERENCES = ("truth", "log", "gnss")
BUILT = ("free", "horizontal-damping", "azimuth-damping")       # the modes this version navigates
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
    for an entry out of the navigation's time [0, duration_h), not after the one before, a mode
    not built, or a sampled reference without its aiding sensor (``aiding``: the names of the
    scenario's aiding tables)."""
    out, last = [], -1.0
    for i, e in enumerate(entries):
        key = f"nav.modes[{i}]"
        if not 0.0 <= e["from_h"] < duration_h:
            raise UserError(f"{source}: key '{key}.from_h' = {e['from_h']:g} is out of range: allowed "
                            f"[0, {duration_h:g}) (hours from the navigation's start, within duration_h)")
        if e["from_h"] <= last:
            raise UserError(f"{source}: key '{key}.from_h' = {e['from_h']:g} is not after the entry before "
                            f"({last:g}): the entries go in increasing from_h")
        if e["mode"] not in BUILT:
            raise UserError(f"{source}: key '{key}.mode' = {e['mode']!r}: not built in this version (allowed: "
                            f"{', '.join(repr(m) for m in BUILT)})")
        if e["mode"] != "free" and e["reference"] != "truth" and e["reference"] not in aiding:
            raise UserError(f"{source}: key '{key}.reference' = {e['reference']!r} needs the scenario's "
                            f"[aiding.{e['reference']}] table (the aiding sensors); allowed here: 'truth'")
        last = e["from_h"]
        out.append(NavMode(nav_start + e["from_h"] * 3600.0, e["mode"], e["reference"]))
    return tuple(out)


def damped(modes):
    """Whether the schedule damps at all (a scheme then carries a damping network)."""
    return any(m.code not in (None, FREE) for m in modes)


class References:
    """Per scheme, the modes and reference velocities of a chunk's intervals (the plan of its
    nav.damping.Damper); holds each sampled reference's latest measurement across chunks."""

    def __init__(self, modes, rate):
        self.modes = modes
        self.rate = rate
        self.starts = np.array([round(m.start * rate) for m in modes], np.int64)
        self.held = {}                          # reference -> (epoch, value) of its latest valid measurement
        self.needs_frame = any(m.reference == "log" and m.code != FREE for m in modes)    # a log's v^b turns into x

    def plan(self, chunk, first, n, q_sx, axes):
        """(mode (n,) int8, v_ref (n, 3), in_x) for the n intervals from epoch ``first`` of
        MeasuredChunk ``chunk``, the reference at their ends; ``q_sx`` (n, 4) the scheme's frame
        against the IMU at those ends (None: the IMU frame), ``axes`` the turntable's."""
        ends = first + 1 + np.arange(n)
        which = np.searchsorted(self.starts, first + np.arange(n), side="right") - 1
        mode = np.zeros(n, np.int8)
        v_ref = np.zeros((n, 3))
        in_x = False
        for k in np.unique(which[which >= 0]):
            entry, sel = self.modes[k], which == k
            if entry.code == FREE:
                continue
            mode[sel] = entry.code
            if entry.reference == "truth":
                tr = chunk.ideal.truth
                v_ref[sel] = tr.vel_enu[ends[sel] - tr.i0]
                continue
            vals, ok = self._held(chunk, entry.reference, ends[sel])
            if entry.reference == "log":
                in_x = True
                vals = _log_in_x(vals, chunk.encoder[ends[sel] - chunk.ideal.truth.i0], None if q_sx is None
                                 else q_sx[sel], axes)
            v_ref[sel] = vals
            mode[np.flatnonzero(sel)[~ok]] = FREE
        return mode, v_ref, in_x

    def _held(self, chunk, reference, ends):
        """The reference's latest valid measurement at each epoch of ``ends`` (m, 3), and whether
        it is at most HOLD_S old (m,) bool."""
        aiding = getattr(chunk, "aiding", None)
        if aiding is None:
            raise UserError(f"nav.modes: reference {reference!r} needs the aiding sensors' measurements "
                            "(MeasuredChunk.aiding), which this build does not record")
        s = aiding[_SERIES[reference]]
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


def _log_in_x(v_b, encoder, q_sx, axes):
    """The log's v^b (m, 3) turned into the scheme's frame x: v^x = C_xb v^b, q_xb = q_sx^-1 q_sb
    with q_sb by the measured angles ``encoder`` (m, k) (the IMU frame: q_sx None)."""
    q_xb = quat_sb(encoder, axes)
    if q_sx is not None:
        q_xb = quat_mul(quat_conj(q_sx), q_xb)
    return np.einsum("mij,mj->mi", quat_to_dcm(q_xb), v_b)
