"""The paper's conventional scheme (its Fig. 1 and section 3): increments resolved in the vehicle
frame, the turntable's rotation removed, then strapdown in the vehicle frame.

The increments are resolved in the vehicle frame with the measured angles alpha_m, and the
rotation the turntable is commanded to make is removed from the gyro data, as the paper's equation
omega_ib^b = C_s^b(alpha~) omega_is^s - omega~_bs^b writes it: two separate error sources, the
angle measurement error inside C_s^b and the rotation rate instability in omega~_bs (the rate the
scheme assumes, the commanded one, against the rate the turntable really turns at). Then the
classical strapdown in the b-frame gives the vehicle attitude, velocity and position.
:mod:`rotsins_mj.nav.schemes.conventional_encoder` removes the encoder's rotation instead.
C_s^b is the full chain of the turntable's axes, C_bs = R_1(alpha_1) .. R_k(alpha_k), outer to
inner (one axis: Rz(alpha_m)); resolving over an interval is int C_bs(t) x'(t) dt and the rotation
removed int w_bs^b dt, both expanded to third order about the interval's middle from the angles at
the epochs (:mod:`rotsins_mj.nav.resolving`, with the derivation); the removed rotation is that of
every axis, by the profile's commanded angles (``removed_rotation = "commanded"``).
The scheme cannot go on without an angle: from the first epoch without a reading of any axis its
outputs are NaN (flagged invalid), and ``failed_at`` says when.

The difference between the measured and the commanded angles, D = alpha_m - alpha_cmd (the
encoder's error, the servo's tracking lag, the rate instability), is a rate error about the
turntable's axes in the frame the scheme integrates (dD/dt about the axis for one axis): it
reaches velocity and position, and evaluation/linear.py models it.

Started in the frame it integrates, s C_sb(alpha_m) (one axis: s Rz(-alpha_m)): from the truth,
the IMU's attitude turned by the measured angles, C_ns C_sb(alpha_m); after a self-alignment, what
the alignment found on the resolved increments themselves (in that frame the IMU's drifts and
biases turn with the turntable, and the alignment sees the rate error). What the encoder cannot
see while moving (the mount flexing) the scheme takes for vehicle motion.

Lever arm: like every scheme it navigates the IMU sensor site (where the accelerometers measure),
and the truth velocity and position are the site's. The site circles the turntable's axes (5.4 cm
off the single axis); the scheme does not remove that circle (it is real motion of the point navigated).
"""

import numpy as np

from ...chunks import Increments
from ...rotations import quat_sb
from ..resolving import to_vehicle
from ..scheme import Scheme, SchemeOutput, register
from ..strapdown import NavState, Strapdown


@register
class Conventional(Scheme):
    name = "conventional"
    description = ("increments resolved in the vehicle frame with the measured turntable angle and the "
                   "turntable's rotation removed, then strapdown in the vehicle frame")
    colour = "#ff7f0e"
    order = 1
    removed_rotation = "commanded"


    @staticmethod
    def frame(axes):
        """s Rz(-alpha_m) for one axis z, the chain turned back inner axis first for more."""
        if len(axes) == 1:
            return f"s R{axes[0]}(-alpha_m) (the vehicle, by the measured angle)"
        turns = " ".join(f"R{a}(-alpha_m,{a})" for a in reversed(axes))
        return f"s {turns} (the vehicle, by the measured angles)"

    @staticmethod
    def frame_of_imu(encoder, axes):
        """The IMU turned back by the measured angles (n, k) of the turntable ``axes``: s C_sb(alpha_m),
        the frame the resolved increments are in (its truth: the true IMU turned back by the same
        measured angles; NaN where an encoder gave no reading)."""
        return quat_sb(encoder, axes)

    def _removed(self, i0, encoder):
        """The angles (n, k) whose rotation is removed as the turntable's, at epochs i0 .."""
        if self.removed_rotation == "commanded":
            return self.sc.turntable(np.arange(i0, i0 + len(encoder)) / self.sc.imu_rate)[0]
        return encoder

    def reset(self, i0, encoder):
        """The stream begins at epoch i0 with the measured angles ``encoder`` (k,) there (taken as
        held before it)."""
        a0 = np.asarray(encoder, float).reshape(1, -1)
        if not np.isfinite(a0).all():
            self.failed_at = i0                            # no reading to start from
        self.alpha = np.concatenate([a0, a0])
        self.removed = np.concatenate([self._removed(i0, a0)] * 2)
        self.prev = (np.zeros(3), np.zeros(3))             # previous dtheta_s, dvel_s

    def resolve(self, imu, encoder):
        """The increments in s C_sb(alpha_m), the rotation removed (module docstring); up to the
        first interval whose end has no angle reading (``failed_at`` then says where)."""
        n = len(imu)
        if self.failed_at is not None or not n:
            return Increments(imu.i0, imu.dtheta[:0], imu.dvel[:0])
        a = np.concatenate([self.alpha, encoder])           # a_{i0-1} .. a_{i0+n}
        removed = a if self.removed_rotation == "encoder" else \
            np.concatenate([self.removed, self._removed(imu.i0 + 1, encoder)])
        th, dv, ok = to_vehicle(imu.dtheta, imu.dvel, self.prev[0], self.prev[1], a, removed, self.axes)
        if ok < n:
            self.failed_at = imu.i0 + 1 + ok
        if ok:
            self.alpha, self.removed = a[ok:ok + 2], removed[ok:ok + 2]
            self.prev = (imu.dtheta[ok - 1], imu.dvel[ok - 1])
        return Increments(imu.i0, th[:ok], dv[:ok])

    def start(self, i0, q_nx, vel_enu, lla, encoder):
        state = NavState.start(q_nx, vel_enu, lla)
        self.sd = Strapdown(state, 1.0 / self.sc.imu_rate, i0)
        return SchemeOutput(i0, state.q[None].copy(), None, state.vel[None].copy(), state.lla[None].copy())

    def step(self, inc, encoder, height, vel_up, feedback=None):
        n, ok = len(encoder), len(inc)
        if ok:
            r = self.sd.step(inc.dtheta, inc.dvel, height[:ok], vel_up[:ok], feedback)
            if ok == n:
                return SchemeOutput(r.i0, r.q, None, r.vel_enu, r.lla)
        out = SchemeOutput.unavailable(inc.i0 + 1, n, self.outputs)
        if ok:
            out.q_nb[:ok], out.vel_enu[:ok], out.lla[:ok] = r.q, r.vel_enu, r.lla
        self.sd.i += n - ok                                     # the epochs go on, unnavigated
        return out
