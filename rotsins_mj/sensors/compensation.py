"""Compensation: what the navigator removes from the measured increments before any scheme.

The measurement model (sensors.error_models), s-frame, per IMU interval T:

    dtheta_m = Kg dtheta + ... + bg T + w_g
    dvel_m   = Ka u + ka2 (u / T)^2 T + ... + ba T + w_a,   u[k] = (1 - a) dvel[k] + a dvel[k-1]

with a = tau / T (the accelerometers lag the gyros by tau) and dvel[:, i] accelerometer i's
increment at its own point r_i (row i of ``lever_arms``, from the IMU site, in s). A Compensation
holds what is known of these (the drawing's lever arms only, or a calibration's estimates), and
its Compensator inverts them, streaming, using past samples only (a navigator in real time has
no later one):

    dtheta_c = Kg^-1 (dtheta_m - bg T)
    u0 = Ka^-1 (dvel_m - ba T),   u = Ka^-1 (dvel_m - ba T - ka2 (u0 / T)^2 T)    (quadratic, to
                                                                                   first order)
    dvel'[k] = u[k] + a (u[k] - u[k-1])                  (the skew: exact for a force linear in t)
    dvel_c[k, i] = dvel'[k, i] - (dw[k] x r_i + T w[k] x (w[k] x r_i))_i          (the size effect)

with w[k] = dtheta_c[k] / T the interval's mean rate and dw[k] its change over the interval (the
integral of dw/dt over it), from the interval and the two before:

    dw[k] = (3 dtheta_c[k] - 4 dtheta_c[k-1] + dtheta_c[k-2]) / (2 T)

exact for a rate quadratic in t (for w = c t^2 the mean rates are c T^2 (k^2 + k + 1/3), and the
combination gives c T^2 (2k + 1) = w(t_{k+1}) - w(t_k)). The first-order difference
(dtheta_c[k] - dtheta_c[k-1]) / T lags by half an interval: on the swing's ideal data it left a
velocity residual 100 times larger (docs/validation.md). The centripetal term from the mean rate
misses the rate's variation within the interval, T^3 (dw/dt x (dw/dt x r)) / 12 for a linear
rate (1e-12 m/s at 30 deg/s, 2 deg/s^2).

The size effect is the rigid block's (sim.ideal_imu): accelerometer i at r_i feels f(0) +
dw/dt x r_i + w x (w x r_i) - Gamma r_i; removing it makes every triad's output the specific force
at the IMU site, the point the schemes navigate. The last term, the gradient of gravitation over
r_i (at most 3 g / R |r_i| = 1.2e-7 m/s^2 on this block, 0.01 micro-g), needs the vertical in s,
which this stage takes from the measured force itself:

    Gamma ~ (g / R) (3 u u^T - I),   u = f / |f|, g = |f|, R the Earth's equatorial radius

the gradient of a spherical Earth's gravitation (normal gravity's differs by its flattening and
the centrifugal part, under 1 %; the vehicle's acceleration tilts u by |a| / g, 1e-3 on the
swing): what is left is 1e-9 m/s^2, against the 1e-7 the closure saw without it
(docs/validation.md). The first intervals of a run have no past: the missing u[k-1],
dtheta_c[k-1], dtheta_c[k-2] are the first interval's own (the block at rest before it).
"""

from dataclasses import dataclass, fields

import numpy as np

from .. import earth
from ..chunks import Increments, MeasuredChunk
from ._numba_compensation import compensate


@dataclass(frozen=True)
class Compensation:
    """What the navigator removes, SI, s-frame (see the module docstring).

    gyro_matrix (3, 3) Kg; gyro_bias (3,) rad/s; accel_matrix (3, 3) Ka; accel_bias (3,) m/s^2;
    accel_quadratic (3,) s^2/m; lever_arms (3, 3) m, row i accelerometer i from the IMU site;
    time_skew s.
    """

    gyro_matrix: np.ndarray
    gyro_bias: np.ndarray
    accel_matrix: np.ndarray
    accel_bias: np.ndarray
    accel_quadratic: np.ndarray
    lever_arms: np.ndarray
    time_skew: float

    @classmethod
    def identity(cls):
        """No compensation at all: identity matrices, everything else zero."""
        return cls(np.eye(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3), np.zeros((3, 3)), 0.0)

    @classmethod
    def nominal(cls, lever_arms):
        """The drawing's lever arms (3, 3) only: the size effect removed, nothing else."""
        return cls(np.eye(3), np.zeros(3), np.eye(3), np.zeros(3), np.zeros(3),
                   np.array(lever_arms, float).reshape(3, 3), 0.0)

    @classmethod
    def field_names(cls):
        """The fields in order (the calibration file's estimates are keyed by them)."""
        return tuple(f.name for f in fields(cls))

    def is_identity(self):
        """Whether this compensation changes nothing."""
        return self == Compensation.identity()

    def compensator(self, period):
        """A streaming Compensator for IMU intervals of ``period`` s."""
        return Compensator(self, period)

    def __eq__(self, other):                 # element by element: the fields are arrays
        return isinstance(other, Compensation) and all(
            np.array_equal(getattr(self, k), getattr(other, k)) for k in self.field_names())

    __hash__ = None


class Compensator:
    """The streaming inverse of a Compensation: ``apply`` takes a run's MeasuredChunks in order,
    carrying the last interval's skewed increment and the last two gyro increments across chunks
    (the compiled kernel sensors._numba_compensation.compensate)."""

    def __init__(self, compensation, period):
        c, self.T = compensation, float(period)
        self.c = c
        self.identity = c.is_identity()
        self.Kg_inv, self.Ka_inv = np.linalg.inv(c.gyro_matrix), np.linalg.inv(c.accel_matrix)
        self.a = c.time_skew / self.T
        self.arms = np.ascontiguousarray(c.lever_arms, float)
        self.gyro_bias, self.accel_bias = np.asarray(c.gyro_bias, float), np.asarray(c.accel_bias, float)
        self.started = False                    # the run's first interval seen
        self.last_u = np.zeros(3)               # the previous interval's u
        self.last_dtheta = np.zeros((2, 3))     # the two previous intervals' dtheta_c, the latest last

    def apply(self, measured: MeasuredChunk) -> MeasuredChunk:
        """The chunk with its increments compensated (n, 3 each); the rest (the ideal chunk, the
        encoders, the realized errors, the aiding) as measured."""
        if self.identity:
            return measured
        dtheta, dvel = self.increments(measured.imu.dtheta, measured.imu.dvel)
        return MeasuredChunk(measured.ideal, Increments(measured.imu.i0, dtheta, dvel), measured.encoder,
                             measured.realized, measured.aiding)

    def increments(self, dtheta_m, dvel_m):
        """Compensated (dtheta_c, dvel_c), (n, 3) each, of the next measured increments (n, 3)."""
        c = self.c
        dtheta, dvel = np.empty((len(dtheta_m), 3)), np.empty((len(dtheta_m), 3))
        self.started = compensate(np.ascontiguousarray(dtheta_m, float), np.ascontiguousarray(dvel_m, float),
                                  self.Kg_inv, self.gyro_bias, self.Ka_inv, self.accel_bias,
                                  np.asarray(c.accel_quadratic, float),
                                  self.arms, self.a, self.T, earth.A, self.last_u, self.last_dtheta, self.started,
                                  dtheta, dvel)
        return dtheta, dvel
