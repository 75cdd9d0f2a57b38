"""Coarse alignment on a still or swinging base by the inertial-frame method.

After Qin, Yan, Gu et al. (2005, coarse alignment on a rocking base) and PSINS's ``alnI0``
(gravity's apparent motion in inertial space). Let s0 and n0 be the IMU frame and the
local-level frame at the start epoch, both frozen in inertial space. Then

    C_ns(t) = C_n,n0(t) C_n0,s0 C_s0,s(t)

with C_s0,s(t) the IMU's attitude relative to its own start, from the gyros alone (any motion:
swing, turntable); C_n0,n(t) the Earth's turn of a still site's local-level frame, Omega t about
the Earth's axis u = (0, cos L, sin L) (in n0); and C_n0,s0 the constant unknown. The increments
may be in any frame x the scheme integrates (the IMU's s, or a conventional scheme's vehicle
frame, resolved with the measured angle): the method holds for x as for s, and ``q_nx`` returns
the attitude of the frame the increments are in.

The specific force integrated into the two frozen frames,

    V_m(t) = int_0^t C_s0,s f^s dtau           (measured: the increments, rotation and sculling
                                                 terms as the strapdown's)
    V_a(t) = int_0^t C_n0,n f^n dtau,  f^n = (0, 0, g):  V_a = [t I + (1 - cos Wt)/W K
                                                        + (t - sin(Wt)/W) K^2] f^n,  K = [u x]

are related by C_n0,s0 V_m = V_a + C_n0,n(t) dv^n(t) - dv^n(0) + O(Omega |dr|), dv^n and dr the
site's velocity and displacement relative to the Earth (the swing's: bounded, zero mean; normal
gravity holds the Earth's centripetal term). Integrated once more (the trapezoidal rule on both
sides, so that the rule's error cancels) to P_m, P_a:

    C_n0,s0 P_m(t) = P_a(t) - dv^n(0) t - dr(0) + dr(t),

the unknown start of the swing is a polynomial of degree 1 in t. It is projected out by least
squares, leaving the swing's displacement dr(t) (centimetres) against P_a's growth, g t^2 / 2
vertically (the level) and g Omega cos L t^3 / 6 east (the heading: 180 m at 120 s). Minimizing
sum_k |P_a'(t_k) - C P_m'(t_k)|^2 over the rotations C (the primes: the projected vectors at
every epoch) is Wahba's problem, solved by the SVD of B = sum_k P_a'(t_k) P_m'(t_k)^T; the
projection makes B = S_am - S_a G^-1 S_m^T from running sums (S_am = sum P_a P_m^T,
S_a = sum P_a [1, t], S_m likewise, G = sum [1, t]^T [1, t]): memory flat, any length.

Sensor errors: a constant accelerometer bias adds nabla t^2 / 2 to P_m, the shape of gravity's:
level errors nabla_h / g. A gyro drift eps turns C_s0,s by eps t: P_m gains
(eps x f) t^3 / 6, whose component along Earth rate's (east) is a heading error
eps_E / (Omega cos L) and whose other (north) has no matching shape: it tilts by about eps_N t / 2
at the end of a window of t (0.6 arcsec for 0.004 deg/h over 300 s).
"""

import numba
import numpy as np

from .. import earth
from ..nav.strapdown import attitude_update, velocity_increment
from ..rotations import axis_rot, quat_to_dcm, dcm_to_quat, skew
from .checks import require_positive, require_latitude


class CoarseAlignment:
    """Streaming coarse alignment of a still or swinging IMU (see the module docstring).

    Parameters
    ----------
    lat, h : the site's latitude (rad) and height (m).
    period : the IMU interval T (s).
    i0 : the start epoch (the epoch before the first interval fed).
    """

    def __init__(self, lat, h, period, i0=0):
        require_latitude("lat", lat)
        require_positive("period", period)
        self.lat, self.h, self.period = float(lat), float(h), float(period)
        self.i0 = self.i = int(i0)
        self._u = np.array([0.0, np.cos(self.lat), np.sin(self.lat)])     # Earth's axis in n
        self._K = skew(self._u)
        self._f_n = np.array([0.0, 0.0, earth.gravity(self.lat, self.h)])
        self._last = np.eye(3)[:, 2], self._K[:, 2], (self._K @ self._K)[:, 2]     # of I, K, K^2
        self._q = np.array([1.0, 0.0, 0.0, 0.0])                          # q_s0,s
        self._dth_prev, self._dv_prev = np.zeros(3), np.zeros(3)
        self._v_m, self._v_a = np.zeros(3), np.zeros(3)                   # V_m, V_a at the last epoch
        self._p_m, self._p_a = np.zeros(3), np.zeros(3)                   # P_m, P_a at the last epoch
        self._S_am = np.zeros((3, 3))
        self._S_a, self._S_m = np.zeros((3, 2)), np.zeros((3, 2))
        self._G = np.zeros((2, 2))

    def add(self, dtheta, dvel):
        """Feed the increments dtheta (rad), dvel (m/s), each (n, 3) in x (s for the IMU's), of the
        next n intervals."""
        n = len(dtheta)
        if n == 0:
            return
        v_m, v_m0 = np.empty((n, 3)), self._v_m.copy()
        _inertial(np.ascontiguousarray(dtheta, float), np.ascontiguousarray(dvel, float),
                  self._q, self._dth_prev, self._dv_prev, self._v_m, v_m)
        t = (self.i + 1 + np.arange(n) - self.i0) * self.period
        v_a = self._v_analytic(t)
        p_m = self._trapezoid(self._p_m, v_m0, v_m)
        p_a = self._trapezoid(self._p_a, self._v_a, v_a)
        basis = np.stack([np.ones(n), t], -1)
        self._S_am += p_a.T @ p_m
        self._S_a += p_a.T @ basis
        self._S_m += p_m.T @ basis
        self._G += basis.T @ basis
        self._v_a, self._p_m, self._p_a = v_a[-1], p_m[-1], p_a[-1]
        self.i += n

    def _v_analytic(self, t):
        """V_a (n, 3) at times t (n,) from the start (s), in n0: the closed form of the docstring,
        1 - cos as 2 sin^2 to keep its digits; with f^n = (0, 0, g), M f^n is M's last column
        times g (M = t I + a K + b K^2; the products with f^n's zeros add nothing)."""
        w = earth.OMEGA_IE
        a = 2.0 * np.sin(0.5 * w * t) ** 2 / w
        b = t - np.sin(w * t) / w
        return (t[:, None] * self._last[0] + a[:, None] * self._last[1] + b[:, None] * self._last[2]) * self._f_n[2]

    def _trapezoid(self, p0, v0, v):
        """P at the epochs of v (n, 3): P0 plus the trapezoidal integral of V from v0 (3,) on."""
        prev = np.vstack([v0, v[:-1]])
        return p0 + np.cumsum(0.5 * self.period * (prev + v), axis=0)

    def C_n0s0(self):
        """The least-squares C_n0,s0 (3, 3) from the epochs fed so far (Wahba by SVD, Markley 1988);
        needs epochs spanning two directions of P' (a few seconds)."""
        B = self._S_am - self._S_a @ np.linalg.solve(self._G, self._S_m.T)
        U, _, Vt = np.linalg.svd(B)
        d = np.sign(np.linalg.det(U) * np.linalg.det(Vt))
        return U @ np.diag([1.0, 1.0, d]) @ Vt

    def q_nx(self):
        """The estimated q_nx (4,), w-first, of the frame x the increments are in (s for the IMU's),
        at the last epoch fed (self.i)."""
        t = (self.i - self.i0) * self.period
        C_nn0 = axis_rot(self._u, -earth.OMEGA_IE * t)
        return dcm_to_quat(C_nn0 @ self.C_n0s0() @ quat_to_dcm(self._q))


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _inertial(dtheta, dvel, q, dth_p, dv_p, v, out_v):
    """Integrate q_s0,s and V_m over the intervals of dtheta, dvel (n, 3) by the strapdown's steps
    in the frame s0 frozen in inertial space (zeta = 0: no n-frame rotation, no Coriolis):
        V_m += C_s0,s (dvel + 1/2 dtheta x dvel + 1/12 (dth_p x dvel + dv_p x dtheta))
        q   <- q * q(dtheta + 1/12 dth_p x dtheta)
    with the previous interval's increments dth_p, dv_p. q (4,), dth_p, dv_p, v (3,) are updated
    in place; V_m after each interval into out_v (n, 3)."""
    qc = (q[0], q[1], q[2], q[3])
    tp, up = (dth_p[0], dth_p[1], dth_p[2]), (dv_p[0], dv_p[1], dv_p[2])
    vx, vy, vz = v[0], v[1], v[2]
    still = (0.0, 0.0, 0.0)
    for k in range(dtheta.shape[0]):
        t = (dtheta[k, 0], dtheta[k, 1], dtheta[k, 2])
        u = (dvel[k, 0], dvel[k, 1], dvel[k, 2])
        nx, ny, nz = velocity_increment(qc, t, u, tp, up, still)
        vx, vy, vz = vx + nx, vy + ny, vz + nz
        qc = attitude_update(qc, t, tp, still)
        tp, up = t, u
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = vx, vy, vz
    q[0], q[1], q[2], q[3] = qc
    dth_p[0], dth_p[1], dth_p[2] = tp
    dv_p[0], dv_p[1], dv_p[2] = up
    v[0], v[1], v[2] = vx, vy, vz
