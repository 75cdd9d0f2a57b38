"""The paper's improved scheme (its Fig. 3): strapdown in the IMU frame.

The strapdown in the s-frame on the raw increments gives the IMU attitude, velocity and position;
the measured turntable angles alpha_m at each epoch only turn the IMU attitude into the vehicle
attitude, C_nb = C_ns C_sb(alpha_m), C_sb the transpose of C_bs = R_1(alpha_1) .. R_k(alpha_k)
over the turntable's axes outer to inner (one axis: Rz(alpha_m)^T; two: Rx(-alpha_x) Rz(-alpha_z)).
Velocity and position never see the encoder. Where an encoder gives no reading (NaN), the
vehicle attitude is reported unavailable (NaN) and the rest goes on.

Started in the frame it integrates: the IMU's attitude as its initialiser estimates it (a
self-alignment on the raw increments), so a static offset of the IMU from the turntable's nominal frame (the mount's sag, an axis wobble) is
absorbed at the start and stays visible only in the vehicle attitude compared with the case.
"""

import numba
import numpy as np

from ...rotations import ANGLE_SUM_RUN, AXIS_INDEX, sincos_next
from ..scheme import Scheme, SchemeOutput, register
from ..strapdown import NavState, Strapdown


@numba.njit(cache=True, inline="always")
def _times_back(w, x, y, z, axis, s, c):
    """q * (c, -s e_axis): the quaternion (w, x, y, z) turned back about its own coordinate axis
    ``axis`` (0, 1, 2) by the angle whose half has sine s and cosine c (the product's zero terms
    left out)."""
    if axis == 0:
        return w * c + x * s, x * c - w * s, y * c - z * s, z * c + y * s
    if axis == 1:
        return w * c + y * s, x * c + z * s, y * c - w * s, z * c - x * s
    return w * c + z * s, x * c - y * s, y * c + x * s, z * c - w * s


@numba.njit(cache=True, nogil=True)
def _turn_back(q, angle, axes):
    """Rows q * q_sb(angle): the attitude of the frame q (the IMU) turned back through the
    turntable's axes (indices 0, 1, 2 of each axis's name, outer to inner) by the angles (n, k)
    rad, inner axis first, C = C(q) C_sb, C_sb = (R_1(a_1) .. R_k(a_k))^T; a NaN angle gives NaN."""
    k = axes.shape[0]
    out = np.empty_like(q)
    s, c, half = np.zeros(k), np.ones(k), np.full(k, np.nan)
    for i in range(q.shape[0]):
        w, x, y, z = q[i, 0], q[i, 1], q[i, 2], q[i, 3]
        for j in range(k - 1, -1, -1):
            s[j], c[j] = sincos_next(0.5 * angle[i, j], half[j], s[j], c[j], i % ANGLE_SUM_RUN == 0)
            half[j] = 0.5 * angle[i, j]
            w, x, y, z = _times_back(w, x, y, z, axes[j], s[j], c[j])
        out[i, 0], out[i, 1], out[i, 2], out[i, 3] = w, x, y, z
    return out


@register
class Improved(Scheme):
    name = "improved"
    description = ("strapdown in the IMU frame on the raw increments; the measured turntable angle only "
                   "turns the IMU attitude into the vehicle attitude")
    colour = "#1f77b4"
    order = 3
    outputs = ("q_nb", "vel_enu", "lla", "q_ns")

    def __init__(self, scenario):
        super().__init__(scenario)
        self._axes = np.array([AXIS_INDEX[a] for a in self.axes])

    def start(self, i0, q_nx, vel_enu, lla, encoder):
        state = NavState.start(q_nx, vel_enu, lla)
        self.sd = Strapdown(state, 1.0 / self.sc.imu_rate, i0)
        q = state.q[None].copy()                # the strapdown updates its state in place
        return SchemeOutput(i0, _turn_back(q, np.asarray(encoder, float).reshape(1, -1), self._axes), q,
                            state.vel[None].copy(), state.lla[None].copy())

    def step(self, inc, encoder, height, vel_up, feedback=None):
        out = self.sd.step(inc.dtheta, inc.dvel, height, vel_up, feedback)
        return SchemeOutput(out.i0, _turn_back(out.q, np.ascontiguousarray(encoder, float), self._axes), out.q,
                            out.vel_enu, out.lla)
