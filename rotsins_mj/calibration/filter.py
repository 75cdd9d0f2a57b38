"""The system-level calibration filter: a 40-state Kalman filter on the navigation errors of the
IMU site while the turntable runs its calibration schedule on a still base, measuring the zero
velocity of the still point (the swing table's centre) through the lever arm to the site.

It runs its own strapdown on the raw measured increments (no compensation at all): attitude,
three-component velocity, the site's surveyed position held (the point is still). The states
(:data:`STATES`, SI):

    phi (3)        attitude error in n: C_est = (I - [phi x]) C_true (reset after each update)
    dv (3)         velocity error, ENU (reset after each update)
    eps (3)        gyro bias, s, rad/s                 (dtheta_m = Kg dtheta + eps T)
    nabla (3)      accelerometer bias, s, m/s^2
    dKg (9)        Kg - I, row-major: all nine, the gyro triad's three rotations included
    dKa (6)        Ka - I: xx, yx, zx, yy, yz, zz (the frame's convention below)
    ka2 (3)        the accelerometers' quadratic term, s^2/m  (dvel_m_i += ka2_i (u_i / T)^2 T)
    r (9)          the accelerometers' points from the IMU site, row i accelerometer i, m
    tau (1)        the accelerometers' lag behind the gyros, s

The convention for the frame (:func:`canonical`): a rotation R = I - [theta x] of the sensor frame
common to both triads changes (Kg, Ka) into (Kg + [theta x], Ka + [theta x]) and is absorbed by
the attitude, so three of the eighteen off-diagonals cannot be told from it. The filter's frame s'
has its x axis along the x accelerometer and its z axis in the plane of the x and z
accelerometers: theta = (-Ka_zy, -Ka_xz, Ka_xy) makes Ka'_xy = Ka'_xz = Ka'_zy = 0, so
Ka'_yx = Ka_yx + Ka_xy, Ka'_zx = Ka_zx + Ka_xz, Ka'_yz = Ka_yz + Ka_zy and Kg' = Kg + [theta x];
the biases, the quadratic term, the lever arms (to 10 arcsec times their length) and the skew are
the same in s'. A navigator compensating with these estimates navigates s' (10 arcsec from the
site's axes for 10 arcsec misalignments). The choice is the dual-axis model's: its inner axis,
s_x, stays level on a still base, so no input ever reaches the accelerometers along x and their
x column (Ka_xx, Ka_yx, Ka_zx) cannot be seen; this convention puts the three rotations in the
other two columns, which are seen, and leaves exactly the x column unobserved (with ka2_x). In
a convention that fixed a rotation with an unseen element (the upper or lower triangle) that
rotation would stay free and take two of the gyros' misalignments with it.

The error model and its discretisation are calibration._numba_filter's (its docstring). A term
is observable (:meth:`SystemCalibration.observable`) where the schedule brought its 1-sigma
below OBSERVED times its prior; the others are reported at their prior, never as estimates.
"""

from dataclasses import dataclass

import numpy as np

from .. import earth, units
from ..alignment.checks import require_latitude, require_positive
from ..rotations import skew
from . import _numba_filter as kernel

STATES = (("phi_E", "phi_N", "phi_U", "dv_E", "dv_N", "dv_U")
          + tuple(f"eps_{a}" for a in "xyz") + tuple(f"nabla_{a}" for a in "xyz")
          + tuple(f"Kg_{a}{b}" for a in "xyz" for b in "xyz")
          + tuple(f"Ka_{'xyz'[i]}{'xyz'[j]}" for i, j in kernel.KA_IJ)
          + tuple(f"ka2_{a}" for a in "xyz")
          + tuple(f"r_{a}{b}" for a in "xyz" for b in "xyz") + ("tau",))
OBSERVED = 0.2                          # sigma / prior below which a term counts as observed
RECORD_S = 10.0                         # the sigma history's interval, s
CLOSURE_NOISE = 0.2 * units.ARCSEC      # a whole-turn closure's 1-sigma per axis (calibration.calibrator)


@dataclass(frozen=True)
class Prior:
    """The filter's prior: mean (40,) and 1-sigma (40,) of STATES (SI)."""

    mean: np.ndarray
    sigma: np.ndarray


@dataclass(frozen=True)
class History:
    """The filter's record at RECORD_S: t (k,) s, estimate (k, 40) and 1-sigma (k, 40)."""

    t: np.ndarray
    estimate: np.ndarray
    sigma: np.ndarray


class SystemCalibration:
    """The filter (module docstring), fed chunk by chunk with ``add``.

    q_ns : the attitude at the first epoch fed (a coarse alignment's); lla : the surveyed site
    (lat rad, lon rad, h m); period : T (s); prior : a Prior; arw (rad/sqrt(s)), vrw
    (m/s/sqrt(s)) : the noise densities; vel_noise : the measurement's 1-sigma (m/s);
    closure_noise : the whole-turn closures' 1-sigma per axis (rad);
    update_s : the update interval (s); dth_p, dv_p : the increments of the interval before the
    first one fed (the rate's change and the skew look one interval back); i0 : its epoch.
    """

    def __init__(self, q_ns, lla, period, prior, *, arw, vrw, vel_noise, closure_noise=CLOSURE_NOISE,
                 update_s=1.0, dth_p=np.zeros(3), dv_p=np.zeros(3), i0=0):
        for key, value in (("period", period), ("update_s", update_s), ("vel_noise", vel_noise)):
            require_positive(key, value)
        require_latitude("lat", lla[0])
        self.period = float(period)
        self.m = max(1, round(update_s / self.period))
        self.every = max(1, round(RECORD_S / (self.m * self.period)))
        self.prior = prior
        self.q = np.array(q_ns, float)
        self.v = np.zeros(3)
        self.dth_p, self.dv_p = np.array(dth_p, float), np.array(dv_p, float)
        self.dth_last = np.stack([self.dth_p, self.dth_p])
        self.q_clone = self.q.copy()
        self.P = np.zeros((kernel.N, kernel.N))           # the states, then the clone (kernel)
        self.P[:len(STATES), :len(STATES)] = np.diag(np.asarray(prior.sigma, float) ** 2)
        self.x = np.zeros(kernel.N)
        self.x[:len(STATES)] = prior.mean
        self.A = np.zeros((kernel.NAV, kernel.N))
        w_ie = earth.omega_ie_n(lla[0])
        self.F0 = np.zeros((6, 6))
        self.F0[:3, :3] = -skew(w_ie)
        self.F0[3:, 3:] = -2.0 * skew(w_ie)
        self.q_c = np.array([arw ** 2] * 3 + [vrw ** 2] * 3)
        self.r = np.full(3, float(vel_noise) ** 2)
        self.r_att = np.array([float(closure_noise) ** 2])
        self.w_ie = np.ascontiguousarray(w_ie, float)
        self.g = np.array([earth.gravity(lla[0], lla[2])])
        self.count = np.array([i0, 0, 0], np.int64)
        self._rows = []

    def add(self, dtheta, dvel, lever_arm, lever_arm_rate=None, events=None):
        """Feed the raw increments dtheta, dvel (n, 3) of the next n intervals, the arm r^s (3,) or
        (n, 3) at their ends (m, from the still point to the IMU site) and its rate (n, 3) (None:
        fixed in s); ``events`` the whole-turn closures among their update epochs, (epochs (e,),
        kinds (e,): 0 clone, 1 closure, d_s (e, 3) rad) in order (None: none; the kernel's
        docstring)."""
        dtheta, dvel = np.ascontiguousarray(dtheta, float), np.ascontiguousarray(dvel, float)
        n = len(dtheta)
        k = n // (self.m * self.every) + 1
        out = np.empty(k, np.int64), np.empty((k, kernel.N)), np.empty((k, kernel.N))
        lever = np.ascontiguousarray(np.broadcast_to(lever_arm, (1, 3)) if np.ndim(lever_arm) == 1 else lever_arm, float)
        rate = np.zeros((0, 3)) if lever_arm_rate is None else np.ascontiguousarray(lever_arm_rate, float)
        ev = _NO_EVENTS if events is None else (np.asarray(events[0], np.int64), np.asarray(events[1], np.int64),
                                                 np.ascontiguousarray(events[2], float).reshape(-1, 3))
        rows = kernel.run(dtheta, dvel, lever, rate, self.period, self.m, self.every,
                          (self.q, self.v, self.dth_p, self.dv_p, self.dth_last, self.q_clone),
                          (self.P, self.x, self.A, self.F0, self.q_c, self.r, self.w_ie, self.g, self.r_att),
                          self.count, *ev, *out)
        if rows:
            self._rows.append((out[0][:rows], out[1][:rows, :len(STATES)], out[2][:rows, :len(STATES)]))

    @property
    def estimate(self):
        """The estimate (40,) of STATES now."""
        return self.x[:len(STATES)].copy()

    def sigma(self):
        """The 1-sigma (40,) of STATES now."""
        return np.sqrt(np.diag(self.P)[:len(STATES)])

    def observable(self):
        """(40,) bool: the states the schedule observed (1-sigma below OBSERVED times the prior)."""
        prior = np.asarray(self.prior.sigma, float)
        return self.sigma() < OBSERVED * np.where(prior > 0, prior, np.inf)

    def claimed(self):
        """(40,) what a calibration may claim: the estimate where the schedule observed the state,
        the prior's mean where it did not (an unobserved state wanders with what it is correlated
        to, and a navigator given that value would be worse off than with the data sheet's)."""
        return np.where(self.observable(), self.estimate, np.asarray(self.prior.mean, float))

    def history(self):
        """The History of the recorded updates."""
        if not self._rows:
            return History(np.empty(0), np.empty((0, len(STATES))), np.empty((0, len(STATES))))
        i, x, s = (np.concatenate(a) for a in zip(*self._rows))
        return History(i * self.period, x, s)


_NO_EVENTS = (np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)))


def fields_of(x):
    """The Compensation fields of a state vector x (40,) (SI): {name: array}; Ka'_xy, Ka'_xz,
    Ka'_zy are zero (the frame's convention), phi and dv are not fields."""
    Ka = np.eye(3)
    for s, (i, j) in enumerate(kernel.KA_IJ):
        Ka[i, j] += x[kernel.KA + s]
    return {"gyro_matrix": np.eye(3) + x[kernel.KG:kernel.KG + 9].reshape(3, 3),
            "gyro_bias": x[kernel.EPS:kernel.EPS + 3].copy(), "accel_matrix": Ka,
            "accel_bias": x[kernel.NAB:kernel.NAB + 3].copy(), "accel_quadratic": x[kernel.KA2:kernel.KA2 + 3].copy(),
            "lever_arms": x[kernel.LEV:kernel.LEV + 9].reshape(3, 3), "time_skew": float(x[kernel.TAU])}


def sigma_fields(s):
    """The 1-sigma per Compensation field of a 1-sigma vector s (40,), shaped as fields_of's
    (Ka'_xy, Ka'_xz, Ka'_zy 0: fixed by the convention)."""
    Ka = np.zeros((3, 3))
    for k, (i, j) in enumerate(kernel.KA_IJ):
        Ka[i, j] = s[kernel.KA + k]
    return {"gyro_matrix": s[kernel.KG:kernel.KG + 9].reshape(3, 3), "gyro_bias": s[kernel.EPS:kernel.EPS + 3].copy(),
            "accel_matrix": Ka, "accel_bias": s[kernel.NAB:kernel.NAB + 3].copy(),
            "accel_quadratic": s[kernel.KA2:kernel.KA2 + 3].copy(), "lever_arms": s[kernel.LEV:kernel.LEV + 9].reshape(3, 3),
            "time_skew": float(s[kernel.TAU])}


def canonical(gyro_matrix, accel_matrix):
    """The drawn (Kg, Ka) in the filter's frame s' (module docstring): (Kg + [theta x], Ka +
    [theta x]), theta = (-Ka_zy, -Ka_xz, Ka_xy), to first order; Ka'_xy, Ka'_xz, Ka'_zy then zero."""
    Kg, Ka = np.asarray(gyro_matrix, float), np.asarray(accel_matrix, float)
    theta = np.array([-Ka[2, 1], -Ka[0, 2], Ka[0, 1]])
    Ka_c = Ka + skew(theta)
    Ka_c[0, 1] = Ka_c[0, 2] = Ka_c[2, 1] = 0.0
    return Kg + skew(theta), Ka_c


def state_of(fields):
    """The state vector (40,) of Compensation-like fields (SI; phi, dv zero): fields_of's inverse
    on the convention's six elements of accel_matrix."""
    x = np.zeros(len(STATES))
    x[kernel.EPS:kernel.EPS + 3] = fields["gyro_bias"]
    x[kernel.NAB:kernel.NAB + 3] = fields["accel_bias"]
    x[kernel.KG:kernel.KG + 9] = (np.asarray(fields["gyro_matrix"]) - np.eye(3)).ravel()
    Ka = np.asarray(fields["accel_matrix"]) - np.eye(3)
    x[kernel.KA:kernel.KA + 6] = [Ka[i, j] for i, j in kernel.KA_IJ]
    x[kernel.KA2:kernel.KA2 + 3] = fields["accel_quadratic"]
    x[kernel.LEV:kernel.LEV + 9] = np.asarray(fields["lever_arms"]).ravel()
    x[kernel.TAU] = fields["time_skew"]
    return x
