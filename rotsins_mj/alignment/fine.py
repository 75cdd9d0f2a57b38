"""Fine alignment: a closed-loop Kalman filter on zero-velocity measurements of a still point.

The filter runs its own strapdown (nav.strapdown.integrate, height held) on the increments less
the estimated drift and bias, from the coarse attitude, and estimates the 11 error states

    x = (phi_E, phi_N, phi_U, dv_E, dv_N, eps_x, eps_y, eps_z, nabla_x, nabla_y, nabla_z)

phi the attitude error in n (C_est = (I - [phi x]) C_true), dv the horizontal velocity error
(ENU, m/s), eps and nabla the residual gyro drift (rad/s) and accelerometer bias (m/s^2) in s
(measured less compensated less true). No vertical velocity state: the strapdown sets the vertical
velocity from the held height every epoch, so its error is zero and it measures nothing.

Error model (evaluation/linear.py's, on a still base: the transport rate is that of dv alone):

    dphi/dt = -w_ie^n x phi + dw_in(dv) - C_ns eps + C_ns w_g
    ddv/dt  = (f^n x phi - 2 w_ie^n x dv + C_ns nabla + C_ns w_a)_EN
    dw_in   = (-dv_N / (R_M + h), dv_E / (R_N + h), dv_E tan L / (R_N + h))

with w_g, w_a white of densities ARW^2 and VRW^2 on every axis (so C_ns w is of the same density
in n, whatever the turntable's angle). Over each update interval dt (``update_s``, M samples) the
transition is taken from the interval's own increments: A = int F dt, with int C_ns dt = T sum
C_ns(t_k) over its epochs and int f^n dt = sum C_nx(t_(k-1)) dvel_k, and Phi = I + A + A^2 / 2;
what that leaves out, A^3 / 6 and the commutator of F at two times within dt (of the change of
C_ns in dt times A^2), shapes the gain only, never the strapdown's own integration;
Q_d = (Phi Q Phi^T + Q) dt / 2. The turntable and the swing enter only through these sums: per
IMU sample the strapdown and the sums, per update a few 11 x 11 products, all compiled in
alignment._numba_fine (one call per chunk: no Python per update).

The increments may be in a frame x other than the IMU's s (a conventional scheme's vehicle frame,
its increments resolved with the measured angle): then ``C_xs`` at every epoch (from the measured
angle) turns the drift and bias, which stay states in s (the sensors' axes, where they are
constant), into x, for the compensation (dtheta_x -= C_xs eps T) and the transition
(int C_ns dt = T sum C_nx C_xs). States of the drift and bias fixed in x instead would not hold
under an indexing turntable: there each turn flips the IMU's horizontal accelerometer biases in x,
20 micro-g in 20 s, which the gyrocompassing filter reads as a tilt rate of Omega cos L phi_U, a
heading error of thousands of arcsec.

Measurement at the end of each interval, the horizontal velocity of a point known to be still:

    (a) lever_arm None: the IMU site itself, z = v_EN; the swing's velocity of the site is then
        measurement noise (``vel_noise`` should cover it);
    (b) lever_arm r^s (m, s-frame, from the still point to the IMU site), and its rate of change
        in s, dr^s/dt (``lever_arm_rate``; zero for r fixed in s, as it is in the IMU frame for a
        still point on the turntable's axis, whose part fixed in b lies along the axis):
        z = (v - C_ns (w_ns^s x r^s + dr^s/dt))_EN,  w_ns^s = w_is^s - C_sn w_ie^n,
        w_is^s(t_k) = (3 dtheta_k - dtheta_(k-1)) / (2 T)   (the rate extrapolated to the epoch);
        H = [0 I2 0], R = vel_noise^2 I2. In a frame x other than s, read x for s (r^x = C_xs r^s,
        w_nx^x from x's increments, C_nx the strapdown's; given r^s, ``arm_s``, the filter turns it
        at each update's epoch and takes dr^x/dt from r^x's differences at the epochs beside it). The term [phi x] C_ns (w x r) (1e-6 m/s
        for 1e-4 rad and 1 cm/s) is left out of H.

Closed loop: after each update phi and dv are reset into the strapdown
(q_nx <- q(phi) q_nx, v <- v - dv, also in the velocity its midpoint extrapolation uses), eps and
nabla are added to the compensation, and the state returns to zero (P unchanged).
"""

from dataclasses import dataclass, fields

import numpy as np

from .. import earth, units
from ..nav.strapdown import NavState, Strapdown
from ..rotations import quat_to_dcm, skew
from . import _numba_fine
from .checks import require_latitude, require_nonnegative, require_positive

#: The filter's states, in order.
STATES = ("phi_E", "phi_N", "phi_U", "dv_E", "dv_N", "eps_x", "eps_y", "eps_z", "nabla_x", "nabla_y", "nabla_z")
_PHI, _DV, _EPS, _NAB = slice(0, 3), slice(3, 5), slice(5, 8), slice(8, 11)
#: The default 1-sigma of the coarse attitude (level, level, heading; rad).
ATTITUDE_SIGMA = (10.0 * units.ARCMIN, 10.0 * units.ARCMIN, 1.0 * units.DEG)


@dataclass
class FineResult:
    """The alignment at epoch ``i``: q_nx (4,), vel_enu (3,) m/s, lla (3,) rad, rad, m; the estimated
    gyro drift (3,) rad/s and accelerometer bias (3,) m/s^2 in s; ``sigma`` (11,) the 1-sigma of
    each state of STATES (SI), at the last update (epoch ``i_update``)."""

    i: int
    q_nx: np.ndarray
    vel_enu: np.ndarray
    lla: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    sigma: np.ndarray
    i_update: int


@dataclass
class FineTrack:
    """The updates within one chunk, m of them: their epochs i (m,), q_nx (m, 4) after the
    feedback, the estimated gyro_bias (m, 3) rad/s and accel_bias (m, 3) m/s^2 in s, sigma (m, 11)
    (STATES, SI) and the innovation (m, 2) m/s (the measured velocity, E and N)."""

    i: np.ndarray
    q_nx: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray
    sigma: np.ndarray
    innovation: np.ndarray

    def __len__(self):
        return len(self.i)

    @staticmethod
    def concatenate(tracks):
        """One FineTrack of the updates of ``tracks`` (a non-empty sequence), in order."""
        return FineTrack(*(np.concatenate([getattr(t, f.name) for t in tracks]) for f in fields(FineTrack)))


class FineAlignment:
    """Streaming closed-loop fine alignment (see the module docstring).

    Parameters
    ----------
    q_nx : the starting attitude (4,), w-first (the coarse alignment's).
    lla : the IMU site's latitude, longitude (rad) and height (m); the height is held.
    period : the IMU interval T (s).
    arw : gyro angle random walk (rad/sqrt(s)); vrw : accelerometer velocity random walk
        (m/s/sqrt(s)); vel_noise : the measurement's 1-sigma per axis (m/s).
    gyro_sigma, accel_sigma : the prior 1-sigma of the drift (rad/s) and bias (m/s^2), a number or
        one per s axis.
    attitude_sigma : the prior 1-sigma of phi (3,) (rad); vel_sigma : of dv (m/s).
    update_s : the interval of propagation and update (s), rounded to whole samples.
    i0 : the start epoch.
    """

    def __init__(self, q_nx, lla, period, *, arw, vrw, vel_noise, gyro_sigma, accel_sigma,
                 attitude_sigma=ATTITUDE_SIGMA, vel_sigma=0.1, update_s=1.0, i0=0):
        for key, value in (("period", period), ("update_s", update_s), ("vel_noise", vel_noise)):
            require_positive(key, value)
        for key, value in (("arw", arw), ("vrw", vrw), ("gyro_sigma", gyro_sigma), ("accel_sigma", accel_sigma),
                           ("attitude_sigma", attitude_sigma), ("vel_sigma", vel_sigma)):
            require_nonnegative(key, value)
        lla = np.asarray(lla, float)
        require_latitude("lat", lla[0])
        self.period = float(period)
        self.m = max(1, round(update_s / self.period))
        self.nav = Strapdown(NavState.start(q_nx, np.zeros(3), lla), self.period, i0)
        self.h = lla[2]
        self.gyro_bias, self.accel_bias = np.zeros(3), np.zeros(3)
        self.P = np.diag(np.concatenate([np.broadcast_to(attitude_sigma, 3), np.full(2, vel_sigma),
                                         np.broadcast_to(gyro_sigma, 3), np.broadcast_to(accel_sigma, 3)]) ** 2)
        self.q_c = np.diag(np.concatenate([np.full(3, arw), np.full(2, vrw), np.zeros(6)]) ** 2)
        self.R = float(vel_noise) ** 2 * np.eye(2)
        self._F0 = self._constant_dynamics(lla[0], lla[2])
        self._w_ie = np.ascontiguousarray(earth.omega_ie_n(lla[0]), float)
        self._int_C = np.zeros((3, 3))             # int C_ns dt over the update interval so far
        self._dv_n = np.zeros(3)                    # int f^n dt
        self._dth_last = np.zeros((2, 3))          # the last two compensated dtheta (rate at the epoch)
        self._C_end = quat_to_dcm(self.nav.state.q)       # C_nx at the last epoch fed
        self._count = np.array([self.nav.i, 0, self.nav.i], np.int64)   # epoch, samples since the update, its epoch

    @property
    def i_update(self):
        """The epoch of the last update."""
        return int(self._count[2])

    def _constant_dynamics(self, lat, h):
        """The constant part of F (11, 11): Earth rate, transport rate of dv, Coriolis."""
        r_m, r_n = earth.radii(lat)
        w_n, w_u = earth.OMEGA_IE * np.cos(lat), earth.OMEGA_IE * np.sin(lat)
        F = np.zeros((11, 11))
        F[_PHI, _PHI] = -skew(np.array([0.0, w_n, w_u]))
        F[_PHI, _DV] = [[0.0, -1.0 / (r_m + h)], [1.0 / (r_n + h), 0.0], [np.tan(lat) / (r_n + h), 0.0]]
        F[_DV, _DV] = [[0.0, 2.0 * w_u], [-2.0 * w_u, 0.0]]
        return F

    def add(self, dtheta, dvel, lever_arm=None, lever_arm_rate=None, C_xs=None, *, q_sx=None, arm_s=None):
        """Feed the increments dtheta (rad), dvel (m/s), each (n, 3) in x (default s), of the next
        n intervals; lever_arm: None (measure the IMU site's velocity), or (3,), or (n, 3) one per
        epoch at the intervals' ends (m, in x, from the still point to the IMU site);
        lever_arm_rate its rate of change in x likewise (m/s; None: fixed in x); C_xs (n, 3, 3) at
        the intervals' ends (None: x is s), or instead q_sx (n, 4) x's attitude against s there
        (C_xs = C(q_sx)^T); instead of lever_arm and its rate, arm_s the arm r^s in s, (3,) or
        (n, 3), turned into x (r^x = C_xs r^s) with its rate from r^x's differences over the n
        epochs (central, one-sided at the first and the last), at the update epochs only.
        Returns the FineTrack of the updates among those epochs (the chunk runs compiled:
        alignment._numba_fine)."""
        dtheta, dvel = np.ascontiguousarray(dtheta, float), np.ascontiguousarray(dvel, float)
        n = len(dtheta)
        k = n // self.m + 1                         # at most this many updates among n epochs
        track = FineTrack(np.empty(k, np.int64), np.empty((k, 4)), np.empty((k, 3)), np.empty((k, 3)),
                          np.empty((k, len(STATES))), np.empty((k, 2)))
        if n == 0:
            return _first(track, 0)
        s = self.nav.state
        rows = _numba_fine.run(
            dtheta, dvel, _per_epoch(C_xs, (3, 3), _IDENTITY), _per_epoch(q_sx, (4,), _NO_QUAT),
            _per_epoch(lever_arm if arm_s is None else arm_s, (3,), _NONE),
            _per_epoch(lever_arm_rate, (3,), _NONE), arm_s is not None, self.period, self.m, float(self.h),
            (s.q, s.vel, s.lla, s.dtheta_prev, s.dvel_prev, s.vel_prev, s.lla_prev),
            (self.P, self.gyro_bias, self.accel_bias, self._int_C, self._dv_n, self._C_end, self._dth_last,
             self._F0, self.q_c, self.R, self._w_ie), self._count,
            track.i, track.q_nx, track.gyro_bias, track.accel_bias, track.sigma, track.innovation)
        self.nav.i = int(self._count[0])
        return _first(track, rows)

    def result(self):
        """The FineResult at the last epoch fed."""
        s = self.nav.state
        return FineResult(self.nav.i, s.q.copy(), s.vel.copy(), s.lla.copy(), self.gyro_bias.copy(),
                          self.accel_bias.copy(), np.sqrt(np.diag(self.P)), self.i_update)


def _per_epoch(value, shape, none):
    """``value`` as a C-contiguous (n,) + shape or (1,) + shape array (one for every epoch), or
    ``none`` for None."""
    if value is None:
        return none
    value = np.asarray(value, float)
    return np.ascontiguousarray(value[None] if value.shape == shape else value)


def _first(track, k):
    """The FineTrack of the first k rows of ``track``."""
    return FineTrack(*(getattr(track, f.name)[:k] for f in fields(FineTrack)))


_IDENTITY = np.eye(3)[None]
_NONE = np.zeros((0, 3))
_NO_QUAT = np.zeros((0, 4))
