"""The seed's conventional scheme (its Fig. 1 and section 3): increments resolved in the vehicle
frame, the turntable's rotation removed, then strapdown in the vehicle frame.

The increments are resolved in the vehicle frame with the measured angle alpha_m, and the rotation
the turntable is commanded to make is removed from the gyro data, as the seed's equation
omega_ib^b = C_s^b(alpha~) omega_is^s - omega~_bs^b writes it: two separate error sources, the
angle measurement error inside C_s^b and the rotation rate instability in omega~_bs (the rate the
scheme assumes, the commanded one, against the rate the turntable really turns at). Then the
classical strapdown in the b-frame gives the vehicle attitude, velocity and position.
:mod:`rotsins_mj.nav.schemes.conventional_encoder` removes the encoder's rotation instead. Resolving an increment x (dtheta or
dvel) is int Rz(a(t)) x'(t) dt; expanded about the interval's mean angle a_mid = (a_i + a_{i+1}) / 2
with the rate x' and the angle a varying linearly and quadratically,
    x_b = Rz(a_mid) [x_k + K (da (x_k - x_{k-1}) - dda x_k) / 12 + K^2 da^2 x_k / 24],
    dtheta_b -= da e_z,   K = [e_z x],  da = a_{i+1} - a_i,  dda = a_{i+1} - 2 a_i + a_{i-1},
which is exact to third order (rotating by a_mid alone leaves a second-order error that the
swing and the turntable's motion rectify into a drift of about 0.02 arcsec per 6 min).
The removed rotation is the profile's angle increments (``removed_rotation = "commanded"``).
The scheme cannot go on without an angle: from the first epoch without a reading its outputs are
NaN (flagged invalid), and ``failed_at`` says when.

The difference between the measured and the commanded angle, D = alpha_m - alpha_cmd (the
encoder's error, the servo's tracking lag, the rate instability), is a rate error dD/dt about the
turntable axis in the frame the scheme integrates: it reaches velocity and position, and
nav/linear.py models it.

Started in the frame it integrates, s Rz(-alpha_m): from the truth, the IMU's attitude turned by
the measured angle, C_ns Rz(a_m)^T; after a self-alignment, what the alignment found on the
resolved increments themselves (in that frame the IMU's horizontal drifts and biases turn with the
turntable, and the alignment sees the rate error dD/dt). What the encoder cannot see while moving
(the mount flexing) the scheme takes for vehicle motion.

Lever arm: like every scheme it navigates the IMU sensor site (where the accelerometers measure),
and the truth velocity and position are the site's. The site circles the turntable axis at
5.4 cm; the scheme does not remove that circle (it is real motion of the point navigated).
"""

import numba
import numpy as np

from ...chunks import Increments
from ...rotations import ANGLE_SUM_RUN, quat_about_z, sincos_next
from ..scheme import Scheme, SchemeOutput, register
from ..strapdown import NavState, Strapdown


@numba.njit(cache=True, inline="always")
def _expand(xx, xy, px, py, da, dda):
    """The x, y components of the third-order expansion (module docstring) before the turn."""
    return (xx + (da * -(xy - py) - dda * -xy) * (1.0 / 12.0) + da * da * -xx * (1.0 / 24.0),
            xy + (da * (xx - px) - dda * xx) * (1.0 / 12.0) + da * da * -xy * (1.0 / 24.0))


@numba.njit(cache=True, nogil=True)
def _to_vehicle(dtheta, dvel, dtheta_prev, dvel_prev, a, removed, th, dv):
    """Increments dtheta, dvel (n, 3) in s resolved in the vehicle frame into th, dv, by the
    third-order expansion of the module docstring over the turntable angles a (n + 2,: the epoch
    before the first interval's start, then its ends), with the rotation of the angles
    ``removed`` (n + 1,: the intervals' ends) taken out of dtheta_z; the *_prev are the
    increments before the first row. Stops at the first interval whose end angle is not finite
    and returns the number of intervals resolved."""
    tpx, tpy, vpx, vpy = dtheta_prev[0], dtheta_prev[1], dvel_prev[0], dvel_prev[1]
    s, c, mid = 0.0, 1.0, np.nan
    for k in range(dtheta.shape[0]):
        if not np.isfinite(a[k + 2]):
            return k
        da, dda = a[k + 2] - a[k + 1], a[k + 2] - 2.0 * a[k + 1] + a[k]
        s, c = sincos_next(0.5 * (a[k + 1] + a[k + 2]), mid, s, c, k % ANGLE_SUM_RUN == 0)
        mid = 0.5 * (a[k + 1] + a[k + 2])
        tx, ty = _expand(dtheta[k, 0], dtheta[k, 1], tpx, tpy, da, dda)
        vx, vy = _expand(dvel[k, 0], dvel[k, 1], vpx, vpy, da, dda)
        th[k, 0], th[k, 1], th[k, 2] = c * tx - s * ty, s * tx + c * ty, dtheta[k, 2] - (removed[k + 1] - removed[k])
        dv[k, 0], dv[k, 1], dv[k, 2] = c * vx - s * vy, s * vx + c * vy, dvel[k, 2]
        tpx, tpy, vpx, vpy = dtheta[k, 0], dtheta[k, 1], dvel[k, 0], dvel[k, 1]
    return dtheta.shape[0]


@register
class Conventional(Scheme):
    name = "conventional"
    description = ("increments resolved in the vehicle frame with the measured turntable angle and the "
                   "turntable's rotation removed, then strapdown in the vehicle frame")
    colour = "#ff7f0e"
    order = 1
    frame = "s Rz(-alpha_m) (the vehicle, by the measured angle)"
    removed_rotation = "commanded"


    @staticmethod
    def frame_of_imu(encoder):
        """The IMU turned back by the measured angle: s Rz(-alpha_m), the frame the resolved
        increments are in (its truth: the true IMU turned back by the same measured angle; NaN
        where the encoder gave no reading)."""
        return quat_about_z(-np.asarray(encoder, float))

    def _removed(self, i0, encoder):
        """The angles whose increments are removed as the turntable's rotation."""
        if self.removed_rotation == "commanded":
            return self.sc.turntable(np.arange(i0, i0 + len(encoder)) / self.sc.imu_rate)[0]
        return encoder

    def reset(self, i0, encoder):
        """The stream begins at epoch i0 with the measured angle ``encoder`` there (taken as held
        before it)."""
        a0 = float(encoder)
        if not np.isfinite(a0):
            self.failed_at = i0                            # no reading to start from
        self.alpha = np.array([a0, a0])
        self.removed = self._removed(i0, [a0])[0]
        self.prev = (np.zeros(3), np.zeros(3))             # previous dtheta_s, dvel_s

    def resolve(self, imu, encoder):
        """The increments in s Rz(-alpha_m), the rotation removed (module docstring); up to the
        first interval whose end has no angle reading (``failed_at`` then says where)."""
        n = len(imu)
        if self.failed_at is not None or not n:
            return Increments(imu.i0, imu.dtheta[:0], imu.dvel[:0])
        a = np.concatenate([self.alpha, encoder])           # a_{i0-1} .. a_{i0+n}
        removed = a[1:] if self.removed_rotation == "encoder" else \
            np.concatenate([[self.removed], self._removed(imu.i0 + 1, encoder)])
        th, dv = np.empty((n, 3)), np.empty((n, 3))
        ok = _to_vehicle(imu.dtheta, imu.dvel, self.prev[0], self.prev[1], a, removed, th, dv)
        if ok < n:
            self.failed_at = imu.i0 + 1 + ok
        if ok:
            self.alpha, self.removed = a[ok:ok + 2], removed[ok]
            self.prev = (imu.dtheta[ok - 1], imu.dvel[ok - 1])
        return Increments(imu.i0, th[:ok], dv[:ok])

    def start(self, i0, q_nx, vel_enu, lla, encoder):
        state = NavState.start(q_nx, vel_enu, lla)
        self.sd = Strapdown(state, 1.0 / self.sc.imu_rate, i0)
        return SchemeOutput(i0, state.q[None].copy(), None, state.vel[None].copy(), state.lla[None].copy())

    def step(self, inc, encoder, height, vel_up):
        n, ok = len(encoder), len(inc)
        if ok:
            r = self.sd.step(inc.dtheta, inc.dvel, height[:ok], vel_up[:ok])
            if ok == n:
                return SchemeOutput(r.i0, r.q, None, r.vel_enu, r.lla)
        out = SchemeOutput.unavailable(inc.i0 + 1, n, self.outputs)
        if ok:
            out.q_nb[:ok], out.vel_enu[:ok], out.lla[:ok] = r.q, r.vel_enu, r.lla
        self.sd.i += n - ok                                     # the epochs go on, unnavigated
        return out
