"""The system-level calibration filter's chunk, compiled: per IMU sample the still-base strapdown
and the update interval's sums (the columns of A = int F dt), per update the propagation, the
three velocity measurements and the reset, so that no Python runs per update
(calibration.filter's SystemCalibration.add calls :func:`run` once per chunk).

States (calibration.filter.STATES, 40): phi (3, n), dv (3, ENU), eps (3, s, rad/s), nabla (3, s,
m/s^2), dKg (9, row-major), dKa (6: xx yx zx yy yz zz, calibration.filter's
convention), ka2 (3, s^2/m), the
accelerometers' lever arms (9, row i accelerometer i, m), tau (1, s): the increments are the raw
measured ones, so every parameter state is the total error (Kg - I, Ka - I, ...), estimated
about its prior mean and never fed back; phi and dv are reset into the strapdown after each
update (closed loop on the navigation, open loop on the parameters).

Per IMU interval k, with C = C_ns at the interval's start, theta, u the raw increments (s),
theta_p, u_p the previous interval's and theta_pp the one before, w = theta / T and dw the rate's
change over the interval, (3 theta - 4 theta_p + theta_pp) / (2 T) (the rates at its ends
extrapolated from the intervals' means, as the lever velocity's: the first-order difference lags
half an interval):

    strapdown   q <- nav.strapdown.attitude_update (zeta = w_ie^n T: the point is still, so the
                n frame turns with the Earth only), v += velocity_increment - 2 w_ie^n x v T
                + g^n T (all three components; the position is the surveyed site's, held)
    A[phi, eps]   -= C T                     A[phi, dKg_ij]  -= C[:, i] theta_j
    A[dv, phi]    += [C u x]                 A[dv, nabla]    += C T
    A[dv, dKa_ij] += C[:, i] u_j             A[dv, ka2_i]    += C[:, i] u_i^2 / T
    A[dv, r_ij]   += C[:, i] M_ij,  M = [dw x] + T [w x][w x]   (accelerometer i at r_i sees
                 f_i + ((dw/dt x) + (w x)^2) r_i, the i-th component only)
    A[dv, tau]    -= C (u - u_p) / T         (u_skewed = u - tau (u - u_p) / T)

The update (every m intervals, dt = m T): A += F0 dt (F0: -[w_ie x] on phi, -2 [w_ie x] on dv),
Phi = [I 0] + A + A[:, :6] A / 2 for the six navigation rows (the parameters are constant: their
rows of Phi are I's), so with P = [[P_nn, P_np], [P_pn, P_pp]]:
    B = Phi P (6, 40),  P_nn <- B Phi^T + Q dt,  P_np <- B[:, 6:],  P_pp unchanged,
    x_n <- Phi x (the parameters' estimate drives the predicted navigation error)
Measurements: z_j = v_j - (C_ns (w_ns^s x r^s + dr^s/dt))_j, j = E, N, U (alignment._numba_fine
lever_velocity), H_j = e_(3+j), one at a time (R diagonal): k = P e / (P_jj + r),
x += k (z_j - x_(3+j)), P <- P - k P_j^T - P_j k^T + k k^T (P_jj + r) (Joseph's form for one
component: stays positive). Reset: q <- q(phi) q, v -= dv, x[:6] = 0.

Whole-turn closures (calibration.calibrator's events): where the turntable comes back to rest at
the angles (mod 360 deg) of an earlier rest, the IMU is back at the same attitude but for the
small difference the encoders read, d_s (C_ns1 = C_ns2 (I + [d_s x]); at the same angles the
encoders' harmonic errors cancel), so the strapdown's attitude change between the two epochs is
the gyros' error over the turns alone. At the first epoch (kind 0) the attitude error is cloned
(stochastic cloning: states 40-42 = phi, their rows and columns of P copied, q stored); at the
second (kind 1):
    z = rotvec(C_e2 C_e1^T) + C_e2 d_s = phi_1 - phi_2,  H = [-I on phi, I on the clone],
one component at a time with variance r_att.
Products are loops in a fixed order (no BLAS), as in alignment._numba_fine.
"""

import numba
import numpy as np

from ..alignment._numba_fine import lever_velocity
from ..nav._numba_kalman import scalar_update
from ..nav.strapdown import attitude_update, velocity_increment
from ..rotations import cross_of, dcm_of, qmul, quat_of_rotvec, rotvec_of

N, NAV, CLONE = 43, 6, 40
EPS, NAB, KG, KA, KA2, LEV, TAU = 6, 9, 12, 21, 27, 30, 39
KA_IJ = ((0, 0), (1, 0), (2, 0), (1, 1), (1, 2), (2, 2))     # the dKa states' elements (Ka'_xy = Ka'_xz = Ka'_zy = 0)


@numba.njit(cache=True, nogil=True)
def run(dtheta, dvel, lever, lever_rate, T, m, every, nav, filt, count, ev_epoch, ev_kind, ev_delta,
        out_i, out_x, out_sigma):
    """Process the n intervals of raw increments dtheta, dvel (n, 3) (rad, m/s, s-frame).

    lever, lever_rate : the arm r^s from the still point to the IMU site (m) and its rate (m/s) at
        the intervals' ends, (n, 3) or (1, 3); lever_rate (0, 3) for an arm fixed in s.
    T : the IMU interval (s); m : intervals per update; every : updates per recorded row.
    nav : (q (4,), v (3,), dth_p (3,), dv_p (3,), dth_last (2, 3), q_clone (4,)): the strapdown's
        attitude, velocity, the previous increments, the last two (for the rate at the epoch) and
        the attitude at the last clone.
    filt : (P (43, 43), x (43,), A (6, 43), F0 (6, 6), q_c (6,), r (3,), w_ie (3,), g (1,),
        r_att (1,)): covariance, estimate, the interval's sums, the constant dynamics, the process
        noise densities, the velocity measurements' variances, the Earth rate (n), gravity
        (m/s^2) and the closures' variance (rad^2).
    count : int64 (3,): epoch of the last interval fed, intervals since the last update, updates.
    ev_epoch (e,), ev_kind (e,), ev_delta (e, 3): the closures' update epochs in this chunk, in
        order, their kind (0 clone, 1 closure) and the encoders' d_s (rad) of a closure.
    out_i (k,), out_x (k, 43), out_sigma (k, 43): the epoch, estimate and 1-sigma of every
        ``every``-th update, k at least n // (m every) + 1.
    Returns the number of rows written."""
    q, v, dth_p, dv_p, dth_last, q_clone = nav
    P, x, A, F0, q_c, r, w_ie, g, r_att = filt
    n = dtheta.shape[0]
    rows, e = 0, 0
    C = np.empty((3, 3))
    zeta = (w_ie[0] * T, w_ie[1] * T, w_ie[2] * T)
    for k in range(n):
        t = (dtheta[k, 0], dtheta[k, 1], dtheta[k, 2])
        u = (dvel[k, 0], dvel[k, 1], dvel[k, 2])
        tp = (dth_p[0], dth_p[1], dth_p[2])
        tpp = (dth_last[0, 0], dth_last[0, 1], dth_last[0, 2])
        up = (dv_p[0], dv_p[1], dv_p[2])
        qc = (q[0], q[1], q[2], q[3])
        r0, r1, r2 = dcm_of(q[0], q[1], q[2], q[3])
        C[0, 0], C[0, 1], C[0, 2] = r0
        C[1, 0], C[1, 1], C[1, 2] = r1
        C[2, 0], C[2, 1], C[2, 2] = r2
        _sums(A, C, t, u, tp, tpp, up, T)
        dv_f = velocity_increment(qc, t, u, tp, up, zeta)
        cc = cross_of(2.0 * w_ie[0], 2.0 * w_ie[1], 2.0 * w_ie[2], v[0], v[1], v[2])
        v[0] += dv_f[0] - cc[0] * T
        v[1] += dv_f[1] - cc[1] * T
        v[2] += dv_f[2] - cc[2] * T - g[0] * T
        q[0], q[1], q[2], q[3] = attitude_update(qc, t, tp, zeta)
        for j in range(3):
            dth_p[j], dv_p[j] = t[j], u[j]
            dth_last[0, j] = dth_last[1, j]
            dth_last[1, j] = t[j]
        count[0] += 1
        count[1] += 1
        if count[1] == m:
            r0, r1, r2 = dcm_of(q[0], q[1], q[2], q[3])
            C[0, 0], C[0, 1], C[0, 2] = r0
            C[1, 0], C[1, 1], C[1, 2] = r1
            C[2, 0], C[2, 1], C[2, 2] = r2
            _propagate(P, x, A, F0, q_c, m * T)
            u_e = lever_velocity(C, dth_last, w_ie, lever, lever_rate, k, T)
            for j in range(3):
                _update_one(P, x, NAV // 2 + j, v[j] - u_e[j], r[j])
            event = e < ev_epoch.shape[0] and ev_epoch[e] == count[0]
            if event and ev_kind[e] == 1:
                _closure(P, x, q, q_clone, C, ev_delta[e], r_att[0])
            _reset(x, q, v)
            if event and ev_kind[e] == 0:
                _clone(P, x, q, q_clone)
            if event:
                e += 1
            A[:, :] = 0.0
            count[1] = 0
            count[2] += 1
            if count[2] % every == 0:
                out_i[rows] = count[0]
                for i in range(N):
                    out_x[rows, i] = x[i]
                    out_sigma[rows, i] = np.sqrt(P[i, i])
                rows += 1
    return rows


@numba.njit(cache=True, inline="always")
def _sums(A, C, t, u, tp, tpp, up, T):
    """Add one interval's columns to A (6, 40) (the module docstring's table)."""
    fn = (C[0, 0] * u[0] + C[0, 1] * u[1] + C[0, 2] * u[2], C[1, 0] * u[0] + C[1, 1] * u[1] + C[1, 2] * u[2],
          C[2, 0] * u[0] + C[2, 1] * u[1] + C[2, 2] * u[2])
    A[3, 1] -= fn[2]                          # [C u x]
    A[3, 2] += fn[1]
    A[4, 0] += fn[2]
    A[4, 2] -= fn[0]
    A[5, 0] -= fn[1]
    A[5, 1] += fn[0]
    w = (t[0] / T, t[1] / T, t[2] / T)
    dw = ((3.0 * t[0] - 4.0 * tp[0] + tpp[0]) / (2.0 * T), (3.0 * t[1] - 4.0 * tp[1] + tpp[1]) / (2.0 * T),
          (3.0 * t[2] - 4.0 * tp[2] + tpp[2]) / (2.0 * T))
    ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    for i in range(3):
        for a in range(3):
            c = C[a, i]
            A[a, EPS + i] -= c * T
            A[3 + a, NAB + i] += c * T
            A[3 + a, KA2 + i] += c * u[i] * u[i] / T
            for j in range(3):
                A[a, KG + 3 * i + j] -= c * t[j]
                # M = [dw x] + T ([w w^T] - |w|^2 I), row i, column j
                Mij = T * (w[i] * w[j] - (ww if i == j else 0.0))
                if i != j:
                    Mij += (-dw[3 - i - j] if (j - i) % 3 == 1 else dw[3 - i - j])
                A[3 + a, LEV + 3 * i + j] += c * Mij
    for s in range(6):
        i, j = KA_IJ[s]
        for a in range(3):
            A[3 + a, KA + s] += C[a, i] * u[j]
    for a in range(3):
        A[3 + a, TAU] -= (C[a, 0] * (u[0] - up[0]) + C[a, 1] * (u[1] - up[1]) + C[a, 2] * (u[2] - up[2])) / T


@numba.njit(cache=True)
def _propagate(P, x, A, F0, q_c, dt):
    """P, x over the update interval (the module docstring): the six navigation rows of Phi from
    A (6, 40) plus F0 dt, the parameters constant."""
    for i in range(NAV):
        for j in range(NAV):
            A[i, j] += F0[i, j] * dt
    Phi = np.empty((NAV, N))
    for i in range(NAV):
        for j in range(N):
            s = 0.0
            for k in range(NAV):
                s += A[i, k] * A[k, j]
            Phi[i, j] = (1.0 if i == j else 0.0) + A[i, j] + 0.5 * s
    B = np.empty((NAV, N))
    for i in range(NAV):
        for j in range(N):
            s = 0.0
            for k in range(N):
                s += Phi[i, k] * P[k, j]
            B[i, j] = s
    nn = np.empty((NAV, NAV))
    for i in range(NAV):
        for j in range(NAV):
            s = 0.0
            for k in range(N):
                s += B[i, k] * Phi[j, k]
            nn[i, j] = s + (q_c[i] * dt if i == j else 0.0)
    for i in range(NAV):
        for j in range(N):
            if j >= NAV:
                P[i, j] = B[i, j]
                P[j, i] = B[i, j]
    for i in range(NAV):
        for j in range(NAV):
            P[i, j] = 0.5 * (nn[i, j] + nn[j, i])
    xn = np.empty(NAV)
    for i in range(NAV):
        s = 0.0
        for k in range(N):
            s += Phi[i, k] * x[k]
        xn[i] = s
    x[:NAV] = xn


@numba.njit(cache=True)
def _update_one(P, x, j, z, r):
    """The update with one component z = x_j + noise of variance r: x and P in place (Joseph)."""
    scalar_update(P, x, P[:, j].copy(), P[j, j] + r, z - x[j])


@numba.njit(cache=True)
def _clone(P, x, q, q_clone):
    """Clone the attitude error (states 0-2) into CLONE.. and keep q (just reset: phi's estimate 0)."""
    for i in range(3):
        x[CLONE + i] = x[i]
        for a in range(N):
            P[CLONE + i, a] = P[i, a]
        for a in range(N):
            P[a, CLONE + i] = P[a, i]
    for i in range(3):
        for j in range(3):
            P[CLONE + i, CLONE + j] = P[i, j]
    q_clone[:] = q


@numba.njit(cache=True)
def _closure(P, x, q, q_clone, C, d_s, r):
    """The closure's three updates (the module docstring): z = rotvec(C_e2 C_e1^T) + C_e2 d_s, with
    C the strapdown's C_ns now; x and P in place."""
    c = (q_clone[0], -q_clone[1], -q_clone[2], -q_clone[3])
    rel = qmul(q[0], q[1], q[2], q[3], c[0], c[1], c[2], c[3])
    rho = rotvec_of(rel[0], rel[1], rel[2], rel[3])
    for j in range(3):
        z = rho[j] + C[j, 0] * d_s[0] + C[j, 1] * d_s[1] + C[j, 2] * d_s[2]
        s = P[j, j] + P[CLONE + j, CLONE + j] - 2.0 * P[j, CLONE + j] + r
        ph = np.empty(N)
        for a in range(N):
            ph[a] = P[a, CLONE + j] - P[a, j]
        scalar_update(P, x, ph, s, z - (x[CLONE + j] - x[j]))


@numba.njit(cache=True)
def _reset(x, q, v):
    """Reset phi and dv of x (40,) into the strapdown's q (4,) and v (3,); they return to zero."""
    rq = quat_of_rotvec(x[0], x[1], x[2])
    q[0], q[1], q[2], q[3] = qmul(rq[0], rq[1], rq[2], rq[3], q[0], q[1], q[2], q[3])
    for i in range(3):
        v[i] -= x[3 + i]
        x[i] = 0.0
        x[3 + i] = 0.0
