"""The calibration as a consumer of the measured stream: the coarse alignment over the schedule's
first COARSE_S of rest (alignment.coarse), then the system-level filter (calibration.filter) on
every later interval, with the still point's arm turned by the encoders' angles
(alignment.initialiser.still_arm); and the filter's prior from the scenario's data sheet.

The whole-turn closures (calibration._numba_filter's docstring) are found in the schedule: its
rests, the update epochs where every axis's reference rate is zero; a rest whose angles (mod 360
deg, every axis) recur at one of the next LOOK rests is cloned CLONE_LEAD before it ends, and
the closure is taken SETTLE_S into the rest where they recur (the mount's and the servos'
transients gone), with the encoders' difference between the two epochs. The encoders read the
same angles there, so their offset and harmonic errors cancel; what is left is the turntable's
wander within a rest, which they read. On a swinging table the case is not back at its attitude:
no closures there. Without them the vertical gyros' scale factors are seen
through the heading alone (docs/validation.md: several ppm against under one).
"""

import numpy as np

from .. import units
from ..alignment.coarse import CoarseAlignment
from ..alignment.initialiser import PIVOT_NOISE, still_arm
from ..rotations import dcm_bs
from ..sim.model import pivot_arm, pivot_turning
from . import _numba_filter as kernel
from .filter import STATES, Prior, SystemCalibration
from .schedule import COARSE_S

#: The prior's floors (SI): what a test engineer assumes of a unit with no data sheet.
FLOORS = {"level": 60.0 * units.ARCSEC, "heading": 600.0 * units.ARCSEC, "vel": 0.01,
          "gyro_bias": 0.01 * units.DEG_PER_H, "accel_bias": 100.0 * units.MICRO_G, "scale": 100.0 * units.PPM,
          "misalignment": 100.0 * units.ARCSEC, "quadratic": 100.0 * units.MICRO_G / units.G0 ** 2,
          "lever_arm": 0.01, "time_skew": 2e-3}
LOOK = 5                              # rests ahead a clone may close at
SETTLE_S = 5.0                        # into a rest before its closure, s
CLONE_LEAD = 1.0                      # before a rest's end its clone, s
PRIOR_SIGMAS = 3.0                    # the prior's 1-sigma: this many data-sheet sigmas at least
#: The still point's velocity noise, m/s: the mount's flexing while the turntable turns (the
#: IMU site's true velocity less the arm's rigid motion, docs/validation.md); on a swinging table
#: the alignment's PIVOT_NOISE, which covers the mount's flexing under the swing.
VEL_NOISE = 5e-5


def _sheet(spec, keys, unit):
    """The largest |value| of the [errors] entries ``keys`` of one triad (per axis or scalar), SI."""
    return max(float(np.max(np.abs(spec[k]))) * unit for k in keys)


def prior(scenario, unit_sheet=None, lever_arms=None):
    """The filter's Prior for ``scenario``'s sensors: mean zero but the accelerometers' points at
    the drawing's ``lever_arms`` (3, 3) m (None: at the IMU site); 1-sigma the floors (FLOORS) or
    PRIOR_SIGMAS times the typed value plus the unit's 1-sigma (``unit_sheet``, a
    sensors.unit.UnitSheet, None for none), whichever is larger."""
    e = scenario.errors
    g, a = e["gyro"], e["accel"]
    sheet = {name: getattr(unit_sheet, name, 0.0) for name in (
        "gyro_scale", "gyro_misalignment", "accel_scale", "accel_misalignment", "accel_quadratic", "lever_arm",
        "time_skew")}

    def wide(floor, typed, sigma=0.0):
        return max(floor, PRIOR_SIGMAS * (typed + sigma))

    Kg = np.full((3, 3), wide(FLOORS["misalignment"], _sheet(g, ["misalignment_arcsec"], units.ARCSEC),
                              sheet["gyro_misalignment"]))
    np.fill_diagonal(Kg, wide(FLOORS["scale"], _sheet(g, ["scale_ppm"], units.PPM), sheet["gyro_scale"]))
    Ka = np.full((3, 3), wide(FLOORS["misalignment"], 2.0 * _sheet(a, ["misalignment_arcsec"], units.ARCSEC),
                              2.0 * sheet["accel_misalignment"]))        # Ka'_yx = Ka_yx + Ka_xy ...
    np.fill_diagonal(Ka, wide(FLOORS["scale"], _sheet(a, ["scale_ppm"], units.PPM), sheet["accel_scale"]))
    sigma = np.concatenate([
        [FLOORS["level"]] * 2 + [FLOORS["heading"]], [FLOORS["vel"]] * 3,
        [wide(FLOORS["gyro_bias"], _sheet(g, ["bias_dph", "turnon_dph", "instability_dph"], units.DEG_PER_H))] * 3,
        [wide(FLOORS["accel_bias"], _sheet(a, ["bias_ug", "turnon_ug", "instability_ug"], units.MICRO_G))] * 3,
        Kg.ravel(), [Ka[i, j] for i, j in kernel.KA_IJ],
        [wide(FLOORS["quadratic"], 0.0, sheet["accel_quadratic"])] * 3,
        [wide(FLOORS["lever_arm"], 0.0, sheet["lever_arm"])] * 9, [wide(FLOORS["time_skew"], 0.0, sheet["time_skew"])]])
    mean = np.zeros(len(STATES))
    if lever_arms is not None:
        mean[kernel.LEV:kernel.LEV + 9] = np.asarray(lever_arms, float).ravel()
    return Prior(mean, sigma)


def closures(schedule, first, last, m, period):
    """The closure events of a turntable ``schedule`` (sim.profiles.TurntableSchedule) among the
    update epochs first + m, first + 2 m, .. up to ``last`` (module docstring): (epochs (e,),
    kinds (e,): 0 clone, 1 closure), in order."""
    epochs = np.arange(first + m, last + 1, m)
    angle, rate = schedule(epochs * period)
    still = np.all(rate == 0.0, axis=1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], still.astype(int), [0]])))
    rests = [(a, b - 1) for a, b in zip(edges[::2], edges[1::2])]         # index ranges, inclusive
    key = [tuple(np.round(np.mod(angle[a], 2.0 * np.pi) * 1e6).astype(np.int64) % round(2e6 * np.pi))
           for a, _ in rests]
    settle, lead = round(SETTLE_S / (m * period)), round(CLONE_LEAD / (m * period))
    events, active = [], None
    for i, (a, b) in enumerate(rests):
        if b - a < settle + lead + 1:
            continue
        if active is not None and key[i] == key[active]:
            events.append((epochs[a + settle], 1))
            active = None
        if active is None and any(key[j] == key[i] for j in range(i + 1, min(len(rests), i + 1 + LOOK))):
            events.append((epochs[b - lead], 0))
            active = i
    if active is not None:                  # a clone never closed: drop it
        events.pop()
    ev = np.array(events, np.int64).reshape(-1, 2)
    return ev[:, 0], ev[:, 1]


def angle_change(enc1, enc2, axes):
    """d_s (3,) rad: the small rotation C_bs2^T C_bs1 as a vector, from the encoders' readings
    (k,) at the clone and at the closure (the same angles mod 360 deg: their errors cancel)."""
    C1, C2 = dcm_bs(enc1[None], axes)[0], dcm_bs(enc2[None], axes)[0]
    D = C2.T @ C1
    return 0.5 * np.array([D[2, 1] - D[1, 2], D[0, 2] - D[2, 0], D[1, 0] - D[0, 1]])


class Calibrator:
    """Coarse alignment, then the filter, over a calibration scenario's measured chunks; ``add``
    takes the pipeline's NavigatedChunks (or anything with ``.chunk``, a MeasuredChunk); ``filter``
    is the SystemCalibration once the coarse alignment has ended (None before). ``vel_noise``
    (m/s) None: VEL_NOISE on a still table, PIVOT_NOISE on a swinging one; ``events`` the
    closures (none on a swinging table)."""

    def __init__(self, scenario, rig, prior, vel_noise=None, update_s=1.0):
        self.sc, self.prior, self.period = scenario, prior, 1.0 / scenario.imu_rate
        self.coarse_end = round(COARSE_S * scenario.imu_rate)
        self.coarse = CoarseAlignment(scenario.latitude, scenario.height, self.period)
        self.arm, self.turning = pivot_arm(rig), pivot_turning(rig)
        e = scenario.errors
        swinging = any(p.components for p in scenario.swing.values())
        if vel_noise is None:
            vel_noise = PIVOT_NOISE if swinging else VEL_NOISE
        self.settings = dict(arw=e["gyro"]["arw_dpsh"] * units.DEG_PER_SQRT_H,
                             vrw=e["accel"]["vrw_ug_per_sqrthz"] * units.MICRO_G_PER_SQRT_HZ,
                             vel_noise=vel_noise, update_s=update_s)
        self.filter = None
        self._lla = None
        self._m = max(1, round(update_s * scenario.imu_rate))
        # the closures hold on a still base only: a swinging case is not back at its attitude
        self.events = (np.zeros(0, np.int64),) * 2 if swinging else closures(
            scenario.turntable, self.coarse_end, scenario.n_epochs, self._m, self.period)
        self._enc1 = None

    def add(self, navigated):
        m = navigated.chunk
        truth, inc = m.ideal.truth, m.imu
        if self._lla is None:
            self._lla = truth.lla[0].copy()          # the site is surveyed: the filter knows it
        k, n = inc.i0, len(inc)
        c = max(0, min(n, self.coarse_end - k))
        if c:
            self.coarse.add(inc.dtheta[:c], inc.dvel[:c])
        if self.filter is None and k + c == self.coarse_end:
            self.filter = SystemCalibration(self.coarse.q_nx(), self._lla, self.period, self.prior,
                                            dth_p=inc.dtheta[c - 1] if c else self._last[0],
                                            dv_p=inc.dvel[c - 1] if c else self._last[1], i0=self.coarse_end,
                                            **self.settings)
        self._last = inc.dtheta[-1].copy(), inc.dvel[-1].copy()
        if n > c:
            ends = np.arange(k + c + 1, k + n + 1) - truth.i0
            arm, rate = still_arm(self.arm, self.turning, m.encoder[ends], self.sc.turntable.axes, self.period)
            self.filter.add(inc.dtheta[c:], inc.dvel[c:], arm, rate, self._events(k + c, k + n, m.encoder, truth.i0))

    def _events(self, lo, hi, encoder, row0):
        """The closure events at update epochs in (lo, hi], the encoders' d_s of each closure from
        ``encoder`` (rows from epoch row0) and the reading kept at its clone."""
        epochs, kinds = self.events
        sel = (epochs > lo) & (epochs <= hi)
        d_s = np.zeros((int(sel.sum()), 3))
        for j, (epoch, kind) in enumerate(zip(epochs[sel], kinds[sel])):
            reading = encoder[epoch - row0]
            if kind == 0:
                self._enc1 = reading
            else:
                d_s[j] = angle_change(self._enc1, reading, self.sc.turntable.axes)
        return epochs[sel], kinds[sel], d_s
