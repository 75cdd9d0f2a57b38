"""The calibration as a consumer of the measured stream: the coarse alignment over the schedule's
first COARSE_S of rest (alignment.coarse), then the system-level filter (calibration.filter) on
every later interval, with the still point's arm turned by the encoders' angles
(alignment.initialiser.still_arm); and the filter's prior from the scenario's data sheet.
"""

import numpy as np

from .. import units
from ..alignment.coarse import CoarseAlignment
from ..alignment.initialiser import still_arm
from ..sim.model import pivot_arm, pivot_turning
from . import _numba_filter as kernel
from .filter import Prior, SystemCalibration
from .schedule import COARSE_S

#: The prior's floors (SI): what a test engineer assumes of a unit with no data sheet.
FLOORS = {"level": 60.0 * units.ARCSEC, "heading": 600.0 * units.ARCSEC, "vel": 0.01,
          "gyro_bias": 0.01 * units.DEG_PER_H, "accel_bias": 100.0 * units.MICRO_G, "scale": 100.0 * units.PPM,
          "misalignment": 100.0 * units.ARCSEC, "quadratic": 100.0 * units.MICRO_G / units.G0 ** 2,
          "lever_arm": 0.01, "time_skew": 2e-3}
PRIOR_SIGMAS = 3.0                    # the prior's 1-sigma: this many data-sheet sigmas at least
#: The still point's velocity noise, m/s: the mount's flexing while the turntable turns (the
#: IMU site's true velocity less the arm's rigid motion, docs/validation.md), not the alignment's
#: PIVOT_NOISE, which also covers a swinging table.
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
    mean = np.zeros(kernel.N)
    if lever_arms is not None:
        mean[kernel.LEV:kernel.LEV + 9] = np.asarray(lever_arms, float).ravel()
    return Prior(mean, sigma)


class Calibrator:
    """Coarse alignment, then the filter, over a calibration scenario's measured chunks; ``add``
    takes the pipeline's NavigatedChunks (or anything with ``.chunk``, a MeasuredChunk); ``filter``
    is the SystemCalibration once the coarse alignment has ended (None before)."""

    def __init__(self, scenario, rig, prior, vel_noise=VEL_NOISE, update_s=1.0):
        self.sc, self.prior, self.period = scenario, prior, 1.0 / scenario.imu_rate
        self.coarse_end = round(COARSE_S * scenario.imu_rate)
        self.coarse = CoarseAlignment(scenario.latitude, scenario.height, self.period)
        self.arm, self.turning = pivot_arm(rig), pivot_turning(rig)
        e = scenario.errors
        self.settings = dict(arw=e["gyro"]["arw_dpsh"] * units.DEG_PER_SQRT_H,
                             vrw=e["accel"]["vrw_ug_per_sqrthz"] * units.MICRO_G_PER_SQRT_HZ,
                             vel_noise=vel_noise, update_s=update_s)
        self.filter = None
        self._lla = None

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
            self.filter.add(inc.dtheta[c:], inc.dvel[c:], arm, rate)
