"""The aided navigation: a closed-loop Kalman filter on velocity and position measurements.

The mode ``aided`` of ``[nav] modes`` (nav.modes). An error-state filter after KF-GINS's, with the
states of the fine alignment's filter (alignment.fine) and the position added: attitude phi (3),
horizontal velocity (E, N), horizontal position (E, N; m), gyro drift (3) and accelerometer bias
(3) in the IMU's axes s, 13 states. KF-GINS has 15: its vertical velocity and height, which here
are not navigated errors (the navigation holds the vertical channel, or sets it from the truth:
nav.navigation), are left out. The equations are nav._numba_aided's module docstring (the
alignment's transition with the transport rate, the position rows and the Coriolis terms of a
moving base), compiled with the alignment's pieces (nav._numba_kalman); the strapdown between the
updates is nav.strapdown.integrate on the increments less the estimated drift and bias, turned
into the scheme's frame x by the measured angles (C_xs), as the alignment does.

Measurements, at their epochs: with reference ``truth``, Truth.vel_enu and Truth.lla at every
update epoch (epochs that are multiples of update_s), plus white noise of velocity_sigma_mps and
position_sigma_m drawn from numpy's default_rng((seed, epoch)) (the same draws whatever the
chunking); with ``gnss``, MeasuredChunk.aiding's "gnss_vel" and "gnss_pos" at their valid epochs
with their sigma. Between measurements the covariance is propagated every update_s.

The filter starts at the first aided interval from the [nav.aided] priors (1-sigma: level,
heading, velocity, position, drift, bias) with zero estimates, or where that interval is the
first after a self-alignment, from the alignment's own 1-sigma of what it shares (attitude,
velocity, drift and bias: the estimates it compensates leave that much; alignment.fine), the
position's from the priors; without that, a heading prior of the configured 10 arcmin against
an alignment's tens of arcsec let the heading wander within it, which position and velocity
fixes observe only through the ship's turns and accelerations. Its process noise is the
scenario's gyro angle random walk and accelerometer velocity random walk, the drift and bias
random constants. It keeps its estimates across a switch out of the mode: the estimated drift and
bias stay compensated (nav.modes.Feedback), as a ship's INS keeps its last calibration; switching
back in restarts the covariance from the priors (a new aided stretch).
"""

import numpy as np

from .. import units
from ..earth import radii
from . import _numba_aided as kernel

N = kernel.N
STATES = ("phi_E", "phi_N", "phi_U", "dv_E", "dv_N", "dp_E", "dp_N", "eps_x", "eps_y", "eps_z",
          "nabla_x", "nabla_y", "nabla_z")
#: The states the self-alignment's filter has too (alignment.fine.STATES, in its order): all but the position.
ALIGNED = tuple(i for i, name in enumerate(STATES) if not name.startswith("dp_"))

#: the [nav.aided] keys: name -> (default, lo, hi, doc)
KEYS = {
    "update_s": (1.0, 0.005, 60.0, "the filter's propagation interval, and the truth's measurement interval, s"),
    "velocity_sigma_mps": (0.05, 1e-4, 10.0, "reference truth: the velocity measurement's 1-sigma noise, m/s"),
    "position_sigma_m": (3.0, 0.01, 1000.0, "reference truth: the position measurement's 1-sigma noise, m"),
    "level_prior_arcsec": (60.0, 0.1, 36000.0, "the prior 1-sigma of the level attitude error, arcsec"),
    "heading_prior_arcmin": (10.0, 0.01, 600.0, "the prior 1-sigma of the heading error, arcmin"),
    "velocity_prior_mps": (1.0, 1e-3, 100.0, "the prior 1-sigma of the velocity error, m/s"),
    "position_prior_m": (1000.0, 0.1, 1e6, "the prior 1-sigma of the position error, m"),
    "gyro_prior_dph": (0.01, 1e-5, 10.0, "the prior 1-sigma of the gyro drift, deg/h"),
    "accel_prior_ug": (100.0, 0.01, 1e5, "the prior 1-sigma of the accelerometer bias, micro-g"),
}
SEED_MAX = 2 ** 63 - 1


def prior(table):
    """The prior 1-sigma (13,) of the states (SI) of a resolved [nav.aided] table."""
    lv, hd = table["level_prior_arcsec"] * units.ARCSEC, table["heading_prior_arcmin"] * units.ARCMIN
    return np.r_[lv, lv, hd, [table["velocity_prior_mps"]] * 2, [table["position_prior_m"]] * 2,
                 [table["gyro_prior_dph"] * units.DEG_PER_H] * 3, [table["accel_prior_ug"] * units.MICRO_G] * 3]


class Aided:
    """One scheme's aided filter across chunks; ``integrate`` runs a stretch of aided intervals
    in place of nav.strapdown.integrate, with the measurements at their ends (z_vel, z_pos
    (n, 3), NaN where none, r_diag (n, 4) their variances) and the scheme's frame against s (q_sx
    (n, 4), or None for s). ``track()`` is its record: (K, 1 + 6 + 13) epoch, the drift and bias
    estimates (s, SI), the states' 1-sigma."""

    def __init__(self, table, arw, vrw, rate):
        self.sigma0 = prior(table)
        self.m = max(1, round(table["update_s"] * rate))
        self.q_c = np.diag(np.r_[[max(arw, 1e-12) ** 2] * 3, [max(vrw, 1e-12) ** 2] * 2, np.zeros(8)])
        self.gyro_bias, self.accel_bias = np.zeros(3), np.zeros(3)
        self.P = None
        self.sums = (np.zeros((3, 3)), np.zeros(3), np.eye(3))
        self.count = np.zeros(2, np.int64)
        self._track = []

    def restart(self, epoch, aligned=None):
        """A new aided stretch from ``epoch``: the covariance from the priors, or where it starts
        from a self-alignment's end, ``aligned`` (its 1-sigma of alignment.fine.STATES), from that
        for the attitude, velocity, drift and bias (the position's from the priors); the sums empty."""
        sigma = self.sigma0.copy()
        if aligned is not None:
            sigma[list(ALIGNED)] = aligned
        self.P = np.diag(sigma ** 2)
        self.sums[0][:], self.sums[1][:] = 0.0, 0.0
        self.count[:] = (0, epoch)

    def integrate(self, dtheta, dvel, h_ref, vu_ref, T, q_sx, z_vel, z_pos, r_diag, q, vel, lla, dth_p, dv_p,
                  vel_p, lla_p, out_q, out_v, out_lla):
        n = len(dtheta)
        k = n // self.m + int(np.sum(~(np.isnan(z_vel[:, 0]) & np.isnan(z_pos[:, 0])))) + 2
        out_i, out_bias, out_sigma = np.empty(k, np.int64), np.empty((k, 6)), np.empty((k, N))
        C_xs, qs = (np.eye(3)[None], np.zeros((0, 4))) if q_sx is None else (np.zeros((1, 3, 3)), q_sx)
        rows = kernel.run(dtheta, dvel, h_ref, vu_ref, T, self.m, C_xs, np.ascontiguousarray(qs, float),
                          np.ascontiguousarray(z_vel, float), np.ascontiguousarray(z_pos, float),
                          np.ascontiguousarray(r_diag, float), (q, vel, lla, dth_p, dv_p, vel_p, lla_p),
                          (self.P, self.gyro_bias, self.accel_bias, *self.sums, self.q_c), self.count,
                          out_q, out_v, out_lla, out_i, out_bias, out_sigma)
        if rows:
            self._track.append(np.column_stack([out_i[:rows], out_bias[:rows], out_sigma[:rows]]))

    def track(self):
        return np.concatenate(self._track) if self._track else np.zeros((0, 1 + 6 + N))


def truth_measurements(truth, ends, every, sigma_v, sigma_p, seed):
    """(z_vel, z_pos) (m, 3) at the interval end epochs ``ends`` (m,) from the Truth chunk, NaN
    except at multiples of ``every`` epochs: the truth plus white noise of sigma_v (m/s, E and N)
    and sigma_p (m, E and N; the height exact), drawn from default_rng((seed, epoch)) as
    (v_E, v_N, p_E, p_N) standard normals."""
    z_vel, z_pos = np.full((len(ends), 3), np.nan), np.full((len(ends), 3), np.nan)
    for i in np.flatnonzero(ends % every == 0):
        e = ends[i]
        w = np.random.default_rng((seed, int(e))).standard_normal(4)
        vel, lla = truth.vel_enu[e - truth.i0], truth.lla[e - truth.i0]
        r_m, r_n = radii(lla[0])
        z_vel[i] = vel + sigma_v * np.r_[w[:2], 0.0]
        z_pos[i] = lla + np.r_[sigma_p * w[3] / (r_m + lla[2]), sigma_p * w[2] / ((r_n + lla[2]) * np.cos(lla[0])), 0.0]
    return z_vel, z_pos
