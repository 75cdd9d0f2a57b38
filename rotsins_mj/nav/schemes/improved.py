"""The seed's improved scheme (its Fig. 3): strapdown in the IMU frame.

The strapdown in the s-frame on the raw increments gives the IMU attitude, velocity and position;
the measured turntable angle alpha_m at each epoch only turns the IMU attitude into the vehicle
attitude, C_nb = C_ns C_sb(alpha_m), C_sb = Rz(alpha_m)^T. Velocity and position never see the
encoder. Where the encoder gives no reading (NaN), the vehicle attitude is reported unavailable
(NaN) and the rest goes on.

Started in the frame it integrates: the IMU's attitude as its initialiser estimates it (a
self-alignment on the raw increments), so a static offset of the IMU from the turntable's nominal frame (the mount's sag, an axis wobble) is
absorbed at the start and stays visible only in the vehicle attitude compared with the case.
"""

import numba
import numpy as np

from ...rotations import ANGLE_SUM_RUN, sincos_next
from ..scheme import Scheme, SchemeOutput, register
from ..strapdown import NavState, Strapdown


@numba.njit(cache=True, nogil=True)
def _turn_back_z(q, angle):
    """Rows q * q_z(-angle): the attitude of the frame q turned back about its own z axis by angle
    (rad), C = C(q) Rz(angle)^T; a NaN angle gives NaN."""
    out = np.empty_like(q)
    s, c, half = 0.0, 1.0, np.nan
    for k in range(q.shape[0]):
        s, c = sincos_next(0.5 * angle[k], half, s, c, k % ANGLE_SUM_RUN == 0)
        half = 0.5 * angle[k]
        w, x, y, z = q[k, 0], q[k, 1], q[k, 2], q[k, 3]
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = w * c + z * s, x * c - y * s, y * c + x * s, z * c - w * s
    return out


@register
class Improved(Scheme):
    name = "improved"
    description = ("strapdown in the IMU frame on the raw increments; the measured turntable angle only "
                   "turns the IMU attitude into the vehicle attitude")
    colour = "#1f77b4"
    order = 3
    outputs = ("q_nb", "vel_enu", "lla", "q_ns")

    def start(self, i0, q_nx, vel_enu, lla, encoder):
        state = NavState.start(q_nx, vel_enu, lla)
        self.sd = Strapdown(state, 1.0 / self.sc.imu_rate, i0)
        q = state.q[None].copy()                # the strapdown updates its state in place
        return SchemeOutput(i0, _turn_back_z(q, np.atleast_1d(float(encoder))), q,
                            state.vel[None].copy(), state.lla[None].copy())

    def step(self, inc, encoder, height, vel_up):
        out = self.sd.step(inc.dtheta, inc.dvel, height, vel_up)
        return SchemeOutput(out.i0, _turn_back_z(out.q, np.ascontiguousarray(encoder, float)), out.q,
                            out.vel_enu, out.lla)
