"""Fine alignment: a closed-loop Kalman filter on zero-velocity measurements of a still point.

The filter runs its own strapdown (nav.strapdown.Strapdown, height held) on the increments less
the estimated drift and bias, from the coarse attitude, and estimates the 11 error states

    x = (phi_E, phi_N, phi_U, dv_E, dv_N, eps_x, eps_y, eps_z, nabla_x, nabla_y, nabla_z)

phi the attitude error in n (C_est = (I - [phi x]) C_true), dv the horizontal velocity error
(ENU, m/s), eps and nabla the residual gyro drift (rad/s) and accelerometer bias (m/s^2) in s
(measured less compensated less true). No vertical velocity state: the strapdown sets the vertical
velocity from the held height every epoch, so its error is zero and it measures nothing.

Error model (nav/linear.py's, on a still base: the transport rate is that of dv alone):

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
IMU sample the strapdown and the sums, per update a few 11 x 11 products.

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
        w_nx^x from x's increments, C_nx the strapdown's). The term [phi x] C_ns (w x r) (1e-6 m/s for 1e-4 rad
        and 1 cm/s) is left out of H.

Closed loop: after each update phi and dv are reset into the strapdown
(q_nx <- q(phi) q_nx, v <- v - dv, also in the velocity its midpoint extrapolation uses), eps and
nabla are added to the compensation, and the state returns to zero (P unchanged).
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import earth, units
from ..nav.strapdown import NavState, Strapdown
from ..rotations import dcm_of, qmul, quat_to_dcm, rotate_of, rotvec_to_quat, skew
from .checks import require_latitude, require_nonnegative, require_positive

#: The filter's states, in order.
STATES = ("phi_E", "phi_N", "phi_U", "dv_E", "dv_N", "eps_x", "eps_y", "eps_z", "nabla_x", "nabla_y", "nabla_z")
_PHI, _DV, _EPS, _NAB = slice(0, 3), slice(3, 5), slice(5, 8), slice(8, 11)
_YZX, _ZXY = [1, 2, 0], [2, 0, 1]          # a x b = a[_YZX] b[_ZXY] - a[_ZXY] b[_YZX]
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
        self.i_update = int(i0)
        self._F0 = self._constant_dynamics(lla[0], lla[2])
        self._w_ie = earth.omega_ie_n(lla[0])
        self._reset_sums()
        self._dth_last = np.zeros((2, 3))          # the last two compensated dtheta (rate at the epoch)
        self._C_end = quat_to_dcm(self.nav.state.q)       # C_nx at the last epoch fed

    def _constant_dynamics(self, lat, h):
        """The constant part of F (11, 11): Earth rate, transport rate of dv, Coriolis."""
        r_m, r_n = earth.radii(lat)
        w_n, w_u = earth.OMEGA_IE * np.cos(lat), earth.OMEGA_IE * np.sin(lat)
        F = np.zeros((11, 11))
        F[_PHI, _PHI] = -skew(np.array([0.0, w_n, w_u]))
        F[_PHI, _DV] = [[0.0, -1.0 / (r_m + h)], [1.0 / (r_n + h), 0.0], [np.tan(lat) / (r_n + h), 0.0]]
        F[_DV, _DV] = [[0.0, 2.0 * w_u], [-2.0 * w_u, 0.0]]
        return F

    def _reset_sums(self):
        """Start the sums of a new update interval."""
        self._int_C = np.zeros((3, 3))             # int C_ns dt over the interval so far
        self._dv_n = np.zeros(3)                    # int f^n dt
        self._since = 0                             # samples since the last update

    def add(self, dtheta, dvel, lever_arm=None, lever_arm_rate=None, C_xs=None):
        """Feed the increments dtheta (rad), dvel (m/s), each (n, 3) in x (default s), of the next
        n intervals; lever_arm: None (measure the IMU site's velocity), or (3,), or (n, 3) one per
        epoch at the intervals' ends (m, in x, from the still point to the IMU site);
        lever_arm_rate its rate of change in x likewise (m/s; None: fixed in x); C_xs (n, 3, 3) at
        the intervals' ends (None: x is s). Returns the FineTrack of the updates among those
        epochs."""
        dtheta, dvel = np.asarray(dtheta, float), np.asarray(dvel, float)
        n = len(dtheta)
        lever = None if lever_arm is None else np.broadcast_to(np.asarray(lever_arm, float), (n, 3))
        rate = None if lever_arm_rate is None else np.broadcast_to(np.asarray(lever_arm_rate, float), (n, 3))
        turn = _IDENTITY if C_xs is None else np.ascontiguousarray(C_xs, float)
        rows, start = [], 0
        while start < n:
            stop = min(n, start + self.m - self._since)
            self._integrate(dtheta[start:stop], dvel[start:stop], turn if C_xs is None else turn[start:stop])
            start = stop
            if self._since == self.m:
                rows.append(self._update(None if lever is None else lever[stop - 1],
                                         None if rate is None else rate[stop - 1]))
                self._reset_sums()
        return _track(rows)

    def _integrate(self, dtheta, dvel, C_xs):
        """Compensate the increments (the drift and bias turned into x by C_xs, (n, 3, 3) or
        (1, 3, 3) for every epoch), run the strapdown over them, add to the interval's sums."""
        dth = dtheta - (C_xs @ self.gyro_bias) * self.period
        dv = dvel - (C_xs @ self.accel_bias) * self.period
        n = len(dth)
        q_start = self.nav.state.q.copy()
        out = self.nav.step(dth, dv, np.full(n, self.h), np.zeros(n))
        _interval_sums(q_start, out.q, dv, C_xs, self.period, self._int_C, self._dv_n, self._C_end)
        self._dth_last = np.concatenate([self._dth_last, dth[-2:]])[-2:]
        self._since += n

    def _update(self, lever_s, lever_rate_s):
        """Propagate P over the interval, update it with the velocity measurement (lever arm
        lever_s (3,) or None, its rate lever_rate_s (3,) or None), feed the estimate back; the
        update's row of the track."""
        self._propagate()
        z = self._measurement(lever_s, lever_rate_s)
        (a, b), (c, d) = self.P[_DV, _DV] + self.R
        S_inv = np.array([[d, -b], [-c, a]]) / (a * d - b * c)
        K = self.P[:, _DV] @ S_inv                                       # P H^T S^-1, (11, 2)
        IKH = _EYE11.copy()
        IKH[:, _DV] -= K
        self.P = IKH @ self.P @ IKH.T + K @ self.R @ K.T                  # Joseph: stays positive
        self.P = 0.5 * (self.P + self.P.T)
        self._feed_back(K @ z)
        return (self.nav.i, self.nav.state.q.copy(), self.gyro_bias.copy(), self.accel_bias.copy(),
                np.sqrt(np.diag(self.P)), z)

    def _propagate(self):
        """P <- Phi P Phi^T + Q_d over the interval just integrated (the module docstring)."""
        dt = self.m * self.period
        f = self._dv_n
        A = self._F0 * dt
        A[_PHI, _EPS] = -self._int_C
        A[_DV, _PHI] = [[0.0, -f[2], f[1]], [f[2], 0.0, -f[0]]]          # [int f^n dt x], E and N rows
        A[_DV, _NAB] = self._int_C[:2]
        Phi = _EYE11 + A + 0.5 * A @ A
        self.P = Phi @ self.P @ Phi.T + 0.5 * dt * (Phi @ self.q_c @ Phi.T + self.q_c)

    def _measurement(self, lever_s, lever_rate_s):
        """z (2,): the strapdown's E, N velocity at the epoch, less the lever arm's
        C_nx (w_nx^x x r^x + dr^x/dt) if lever_s (3,), r^x, is given."""
        s = self.nav.state
        z = s.vel[:2].copy()
        if lever_s is not None:
            C_nx = self._C_end
            w_nx = (3.0 * self._dth_last[1] - self._dth_last[0]) / (2.0 * self.period) - self._w_ie @ C_nx
            rel = w_nx[_YZX] * lever_s[_ZXY] - w_nx[_ZXY] * lever_s[_YZX]
            z -= (C_nx @ (rel if lever_rate_s is None else rel + lever_rate_s))[:2]
        return z

    def _feed_back(self, x):
        """Reset the estimate x (11,) into the strapdown and the compensation (closed loop)."""
        s = self.nav.state
        s.q[:] = qmul(*rotvec_to_quat(x[_PHI]), *s.q)
        s.vel[:2] -= x[_DV]
        s.vel_prev[:2] -= x[_DV]
        self.gyro_bias += x[_EPS]
        self.accel_bias += x[_NAB]
        self.i_update = self.nav.i

    def result(self):
        """The FineResult at the last epoch fed."""
        s = self.nav.state
        return FineResult(self.nav.i, s.q.copy(), s.vel.copy(), s.lla.copy(), self.gyro_bias.copy(),
                          self.accel_bias.copy(), np.sqrt(np.diag(self.P)), self.i_update)


def _track(rows):
    """The FineTrack of a list of update rows (epoch, q_nx, gyro_bias, accel_bias, sigma, z)."""
    if not rows:
        return FineTrack(np.zeros(0, int), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3)),
                         np.zeros((0, len(STATES))), np.zeros((0, 2)))
    cols = list(zip(*rows))
    return FineTrack(np.array(cols[0]), *(np.array(c) for c in cols[1:]))


_IDENTITY = np.eye(3)[None]
_EYE11 = np.eye(11)


@numba.njit(cache=True, nogil=True)
def _interval_sums(q0, q, dvel, C_xs, T, int_C, dv_n, C_end):
    """Add the sums of the transition over intervals with end attitudes q (n, 4) of x and start
    q0 (4,): T sum_k C(q_k) C_xs_k to int_C (3, 3) (C_xs (n, 3, 3), or (1, 3, 3) for every k),
    sum_k C(q_(k-1)) dvel_k (dvel (n, 3); q_(-1) = q0) to dv_n (3,); the last C(q_k) into
    C_end (3, 3)."""
    every = C_xs.shape[0] == 1
    pw, px, py, pz = q0[0], q0[1], q0[2], q0[3]
    for k in range(q.shape[0]):
        e = rotate_of(pw, px, py, pz, dvel[k, 0], dvel[k, 1], dvel[k, 2])
        dv_n[0] += e[0]
        dv_n[1] += e[1]
        dv_n[2] += e[2]
        w, x, y, z = q[k, 0], q[k, 1], q[k, 2], q[k, 3]
        r0, r1, r2 = dcm_of(w, x, y, z)
        C_end[0, 0], C_end[0, 1], C_end[0, 2] = r0
        C_end[1, 0], C_end[1, 1], C_end[1, 2] = r1
        C_end[2, 0], C_end[2, 1], C_end[2, 2] = r2
        M = C_xs[0] if every else C_xs[k]
        for i in range(3):
            for j in range(3):
                int_C[i, j] += T * (C_end[i, 0] * M[0, j] + C_end[i, 1] * M[1, j] + C_end[i, 2] * M[2, j])
        pw, px, py, pz = w, x, y, z
