"""The alignment as a scheme's initialiser: coarse, then fine alignment over the scenario's
``[alignment]`` time on the scheme's own increments (the raw ones for a scheme integrating the
IMU frame, the resolved ones for a conventional scheme's vehicle frame), while the swing table
swings and the turntable follows its schedule; the scheme then starts at the alignment's last
epoch from what it found, in the frame it integrates. Each scheme aligns alone, as a system
built on it would.

The filter is set up the way a test engineer would from the data sheet, not from the draw:

- process noise: the scenario's gyro angle random walk and accelerometer velocity random walk;
- prior 1-sigma of the drift and bias: the largest of the data sheet's constant, turn-on and
  instability figures per triad (at least 1e-4 deg/h and 0.1 micro-g, so that an ideal data sheet
  still leaves the filter something to estimate);
- the measurement: zero velocity of the swing table's centre through the lever arm to the IMU
  site (``velocity = "pivot"``, sim.model.pivot_arm: fixed in the s-frame with one turntable axis
  through the table's centre; with inner axes its part sim.model.pivot_turning turns in s with
  them, r^s = r_0 + C_sb(alpha_m) c_b - c_b at the measured angles), or of the IMU site
  itself (``"imu"``, the swing's velocity of the site then being noise); in a frame x other than
  the IMU's, the arm r^x = C_xs r^s turns with the measured angles, and where the arm turns its
  rate dr^x/dt (from the angles' differences) enters the measurement; the drift and bias, states
  in s, are turned into x by the measured angles (alignment.fine); its 1-sigma
  ``velocity_noise_mps``, or when 0: 1 mm/s for the pivot (the mount's flexing) and, for the IMU
  site, the RMS of the swing's velocity there (the sum of each axis's amplitude times frequency,
  times the arm, over sqrt 2), at least 1 mm/s.
"""

import numpy as np

from .. import units
from ..rotations import attitude_error, quat_mul, quat_sb, quat_to_dcm
from ..sim.model import load_rig, pivot_arm, pivot_turning
from .coarse import CoarseAlignment
from .fine import STATES, FineAlignment, FineTrack

PIVOT_NOISE = 1e-3                   # m/s, the mount's flexing against the swing table's centre
FLOOR_GYRO, FLOOR_ACCEL = 1e-4 * units.DEG_PER_H, 0.1 * units.MICRO_G


def _prior(spec, keys, unit, floor):
    """The largest data-sheet figure of ``keys`` (per axis or scalar) in SI, at least ``floor``."""
    return max(floor, *(float(np.max(np.abs(spec[k]))) * unit for k in keys))


def velocity_noise(scenario, arm):
    """The measurement's 1-sigma (m/s) of the module docstring."""
    al = scenario.alignment
    if al["velocity_noise_mps"] > 0:
        return al["velocity_noise_mps"]
    if al["velocity"] == "pivot":
        return PIVOT_NOISE
    rate = sum(c.amplitude * 2 * np.pi / c.period for prof in scenario.swing.values() for c in prof.components)
    return max(PIVOT_NOISE, rate * np.linalg.norm(arm) / np.sqrt(2.0))


class Aligned:
    """An initialiser that aligns (see the module docstring and nav.initial). ``state(chunk, inc,
    q_sx)`` returns None until the alignment's end epoch is in the chunk, then (epoch, q_nx,
    vel_enu, lla) there; ``gyro_bias``, ``accel_bias`` (the IMU's axes s, SI) are what the
    navigation compensates (zero unless compensate_increments); ``end_error`` the attitude error of frame x
    there against its truth (for the evaluation, like ``rows()``, its history)."""

    def __init__(self, scenario):
        al, e = scenario.alignment, scenario.errors
        self.sc, self.period = scenario, 1.0 / scenario.imu_rate
        self.end = round(scenario.nav_start * scenario.imu_rate)          # the navigation's first epoch
        self.coarse_end = round(al["coarse_s"] * scenario.imu_rate)
        self.coarse = CoarseAlignment(scenario.latitude, scenario.height, self.period)
        self.fine = None
        rig = load_rig(scenario.model_path)
        arm, self.turning = pivot_arm(rig), pivot_turning(rig)
        self.arm = arm if al["velocity"] == "pivot" else None          # r^s at rest
        self.settings = dict(
            arw=e["gyro"]["arw_dpsh"] * units.DEG / 60.0, vrw=e["accel"]["vrw_ug_per_sqrthz"] * units.MICRO_G,
            vel_noise=velocity_noise(scenario, arm), update_s=al["update_s"],
            gyro_sigma=_prior(e["gyro"], ("bias_dph", "turnon_dph", "instability_dph"), units.DEG_PER_H, FLOOR_GYRO),
            accel_sigma=_prior(e["accel"], ("bias_ug", "turnon_ug", "instability_ug"), units.MICRO_G, FLOOR_ACCEL))
        self.compensate = al["compensate_increments"]
        self.gyro_bias, self.accel_bias = np.zeros(3), np.zeros(3)
        self.result = None
        self.end_error = None                 # phi (E, N, U; rad) against the frame's truth at the end epoch
        self.sigma = None                     # the filter's 1-sigma of STATES at the end (nav.initial)
        self._rows, self._pending = [], []         # the record: rows, and updates not yet in rows

    def state(self, chunk, inc, q_sx):
        truth = chunk.ideal.truth
        if self.result is not None:
            raise RuntimeError("the alignment has ended; the navigation started from it")
        k = inc.i0                                  # the first interval of the chunk
        n = min(len(inc), self.end - k)             # the intervals before the navigation's start
        c = max(0, min(n, self.coarse_end - k))
        if c:
            self.coarse.add(inc.dtheta[:c], inc.dvel[:c])
        if self.fine is None and k + c == self.coarse_end:
            lla = truth.lla[0]                      # the IMU site is surveyed: the alignment knows it
            self.fine = FineAlignment(self.coarse.q_nx(), lla, self.period, i0=self.coarse_end, **self.settings)
        if n > c:
            ends = slice(k + c + 1 - truth.i0, k + n + 1 - truth.i0)   # the intervals' end epochs, rows of truth
            q = None if q_sx is None else q_sx[ends]
            track = self.fine.add(inc.dtheta[c:n], inc.dvel[c:n], q_sx=q, **self._lever_arm(q, chunk.encoder[ends]))
            self._record(track, truth, q_sx)
        if k + n < self.end:
            return None
        r = self.result = self.fine.result()
        st = self.settings                    # uncompensated, the drift and bias stay their priors' size
        self.sigma = r.sigma if self.compensate else np.r_[r.sigma[:5], np.broadcast_to(st["gyro_sigma"], 3),
                                                           np.broadcast_to(st["accel_sigma"], 3)]
        self.end_error = attitude_error(r.q_nx, _frame(truth.q_ns, q_sx, self.end - truth.i0))
        if self.compensate:
            self.gyro_bias, self.accel_bias = r.gyro_bias, r.accel_bias
        return self.end, r.q_nx, r.vel_enu, r.lla

    def _lever_arm(self, q_sx, encoder):
        """The arm as FineAlignment.add takes it for the frame x = s q_sx (q_sx (n, 4) at the
        intervals' ends, None: x is s) at the measured angles ``encoder`` (n, k) there: none
        ({}), fixed in x (``lever_arm``), or r^s (``arm_s``, :func:`arm_in_s`) for the filter to
        turn into x and difference."""
        if self.arm is None:
            return {}
        if not self.turning.any():
            return {"lever_arm": self.arm} if q_sx is None else {"arm_s": self.arm}
        return {"arm_s": arm_in_s(self.arm, self.turning, encoder, self.sc.turntable.axes)}

    def _record(self, track, truth, q_sx):
        """Keep each update's estimate beside the truth of its epoch (the attitude errors taken
        in rows())."""
        if len(track):
            at = track.i - truth.i0
            self._pending.append((track, truth.q_ns[at], None if q_sx is None else q_sx[at]))

    def rows(self):
        """(K, 1 + 3 + 3 + 3 + 11): t_s, the attitude error phi (E, N, U; rad) of the frame against
        its truth, the estimated gyro drift and accelerometer bias (s, SI), the 1-sigma of
        STATES."""
        if self._pending:
            tracks, q_ns, q_sx = zip(*self._pending)
            t = FineTrack.concatenate(tracks)
            q_true = np.concatenate(q_ns) if q_sx[0] is None else quat_mul(np.concatenate(q_ns), np.concatenate(q_sx))
            self._rows.append(np.column_stack([t.i * self.period, attitude_error(t.q_nx, q_true),
                                               t.gyro_bias, t.accel_bias, t.sigma]))
            self._pending = []
        return np.concatenate(self._rows) if self._rows else np.empty((0, 10 + len(STATES)))


def arm_in_s(arm, turning, encoder, axes):
    """The arm r^s (n, 3) from the still point to the IMU site at the measured angles ``encoder``
    (n, k) of the turntable ``axes``: ``arm`` is sim.model.pivot_arm's r_0, ``turning``
    pivot_turning's c_b, the part that turns with inner turntable axes, r^s = r_0 + C_sb c_b - c_b."""
    return arm + quat_to_dcm(quat_sb(encoder, axes)) @ turning - turning


def still_arm(arm, turning, encoder, axes, period):
    """The arm r^s (n, 3) of :func:`arm_in_s` and its rate dr^s/dt (n, 3, by differences), or (the
    arm (3,), None) where it is fixed in s (no inner axis turns it)."""
    if not turning.any():
        return arm, None
    r_s = arm_in_s(arm, turning, encoder, axes)
    return r_s, np.gradient(r_s, period, axis=0) if len(r_s) > 1 else np.zeros_like(r_s)


def _frame(q_ns, q_sx, rows):
    """The frame x's true attitude at the truth rows: q_ns q_sx (the measured angle's turn)."""
    return q_ns[rows] if q_sx is None else quat_mul(q_ns[rows], q_sx[rows])
