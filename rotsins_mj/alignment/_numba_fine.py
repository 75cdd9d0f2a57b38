"""The fine alignment's chunk, compiled: per IMU sample the strapdown and the interval's sums,
per update the Kalman filter's propagation, measurement, update and feedback, so that no Python
runs per update (alignment.fine's FineAlignment.add calls :func:`run` once per chunk).

The equations are alignment.fine's (its module docstring derives them); per update interval of
m samples, dt = m T, with the states x = (phi (3), dv_EN (2), eps (3), nabla (3)):

    compensation   dtheta_k -= C_xs,k eps_hat T,   dvel_k -= C_xs,k nabla_hat T
    strapdown      nav.strapdown.integrate over the compensated increments (height held)
    sums           int_C = T sum_k C_nx(t_k) C_xs,k,   dv_n = sum_k C_nx(t_(k-1)) dvel_k
    transition     A = F0 dt,  A[phi, eps] = -int_C,  A[dv, phi] = [dv_n x]_EN,
                   A[dv, nabla] = int_C_EN;   Phi = I + A + A^2 / 2
    propagation    P <- Phi P Phi^T + (Phi Q Phi^T + Q) dt / 2
    measurement    z = v_EN - (C_nx (w_nx^x x r^x + dr^x/dt))_EN,
                   w_nx^x = (3 dtheta_k - dtheta_(k-1)) / (2 T) - C_nx^T w_ie^n;  H = [0 I2 0]
    update         S = P_dv,dv + R,  K = P H^T S^-1 (S^-1 by its adjugate),
                   P <- (I - K H) P (I - K H)^T + K R K^T, symmetrized (Joseph: stays positive)
    feedback       q_nx <- q(K z [phi]) q_nx,  v_EN -= K z [dv] (and in the previous velocity the
                   midpoint extrapolation uses),  eps_hat += K z [eps],  nabla_hat += K z [nabla]

The products are written as loops in a fixed order (no BLAS, no fastmath), so their bytes do not
depend on the machine's BLAS; the strapdown is nav.strapdown.integrate itself, compiled with its
own flags, the same bytes as the navigation's Strapdown on the same increments.
"""

import numba
import numpy as np

from ..nav.strapdown import integrate
from ..rotations import cross_of, dcm_of, qmul, quat_of_rotvec, rotate_of

_N = 11                                 # states: phi 0-2, dv 3-4, eps 5-7, nabla 8-10


@numba.njit(cache=True, nogil=True)
def run(dtheta, dvel, C_xs, lever, lever_rate, T, m, h, nav, filt, count,
        out_i, out_q, out_gyro, out_accel, out_sigma, out_z):
    """Process the n intervals of dtheta, dvel (n, 3) in x (rad, m/s).

    C_xs : (n, 3, 3) at the intervals' ends, or (1, 3, 3) for every one.
    lever, lever_rate : the arm r^x (m) and its rate dr^x/dt (m/s) at the intervals' ends, (n, 3)
        or (1, 3) for every one, or (0, 3) for none (no arm: the IMU site measured; no rate: the
        arm fixed in x).
    T : the IMU interval (s); m : samples per update; h : the held height (m).
    nav : the NavState's arrays (q (4,), vel (3,), lla (3,), dth_p, dv_p, vel_p, lla_p (3,)).
    filt : (P (11, 11), gyro_bias (3,), accel_bias (3,), int_C (3, 3), dv_n (3,), C_end (3, 3),
        dth_last (2, 3), F0 (11, 11), q_c (11, 11), R (2, 2), w_ie (3,)): the filter's state and
        constants (alignment.fine.FineAlignment's attributes), updated in place.
    count : int64 (3,): the epoch of the last interval fed, the samples since the last update, the
        epoch of the last update; updated in place.
    out_i (k,), out_q (k, 4), out_gyro, out_accel (k, 3), out_sigma (k, 11), out_z (k, 2), k at
        least n // m + 1: each update's epoch, q_nx after the feedback, the estimated drift and
        bias, the 1-sigma of the states and the measurement.
    Returns the number of updates."""
    q, vel, lla, dth_p, dv_p, vel_p, lla_p = nav
    P, gyro_bias, accel_bias, int_C, dv_n, C_end, dth_last, F0, q_c, R, w_ie = filt
    n = dtheta.shape[0]
    dth, dv = np.empty((n, 3)), np.empty((n, 3))
    h_ref, vu_ref = np.full(n, h), np.zeros(n)
    o_q, o_v, o_lla = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3))
    rows, start = 0, 0
    while start < n:
        stop = min(n, start + m - count[1])
        _compensate(dtheta, dvel, C_xs, gyro_bias, accel_bias, T, start, stop, dth, dv)
        q0 = (q[0], q[1], q[2], q[3])
        integrate(dth[start:stop], dv[start:stop], h_ref[start:stop], vu_ref[start:stop], T,
                  q, vel, lla, dth_p, dv_p, vel_p, lla_p, o_q[start:stop], o_v[start:stop], o_lla[start:stop])
        _interval_sums(q0, o_q, dv, C_xs, T, start, stop, int_C, dv_n, C_end)
        for k in range(max(start, stop - 2), stop):      # the last two compensated dtheta
            dth_last[0, :] = dth_last[1, :]
            dth_last[1, :] = dth[k, :]
        count[0] += stop - start
        count[1] += stop - start
        start = stop
        if count[1] == m:
            _propagate(P, F0, q_c, int_C, dv_n, m * T)
            z = _measurement(vel, C_end, dth_last, w_ie, lever, lever_rate, stop - 1, T)
            x = _update(P, R, z)
            _feed_back(x, q, vel, vel_p, gyro_bias, accel_bias)
            count[2] = count[0]
            out_i[rows] = count[0]
            out_q[rows, :] = q
            out_gyro[rows, :] = gyro_bias
            out_accel[rows, :] = accel_bias
            for i in range(_N):
                out_sigma[rows, i] = np.sqrt(P[i, i])
            out_z[rows, 0], out_z[rows, 1] = z
            rows += 1
            int_C[:, :] = 0.0
            dv_n[:] = 0.0
            count[1] = 0
    return rows


@numba.njit(cache=True, inline="always")
def _row(M, k):
    """Row k of M (n, ...), or its only row where n is 1 (one value for every epoch)."""
    return M[0] if M.shape[0] == 1 else M[k]


@numba.njit(cache=True)
def _compensate(dtheta, dvel, C_xs, gyro_bias, accel_bias, T, start, stop, dth, dv):
    """dth, dv [start:stop] = the increments less C_xs eps_hat T, C_xs nabla_hat T."""
    for k in range(start, stop):
        M = _row(C_xs, k)
        for i in range(3):
            dth[k, i] = dtheta[k, i] - (M[i, 0] * gyro_bias[0] + M[i, 1] * gyro_bias[1] + M[i, 2] * gyro_bias[2]) * T
            dv[k, i] = dvel[k, i] - (M[i, 0] * accel_bias[0] + M[i, 1] * accel_bias[1] + M[i, 2] * accel_bias[2]) * T


@numba.njit(cache=True)
def _interval_sums(q0, o_q, dv, C_xs, T, start, stop, int_C, dv_n, C_end):
    """Add the intervals start..stop-1 to the sums: T C_nx(t_k) C_xs,k to int_C (3, 3),
    C_nx(t_(k-1)) dv_k to dv_n (3,) (the strapdown's attitudes o_q (n, 4) at the intervals' ends,
    q0 (4,) before the first); the last C_nx(t_k) into C_end (3, 3)."""
    pw, px, py, pz = q0
    for k in range(start, stop):
        e = rotate_of(pw, px, py, pz, dv[k, 0], dv[k, 1], dv[k, 2])
        dv_n[0] += e[0]
        dv_n[1] += e[1]
        dv_n[2] += e[2]
        w, x, y, z = o_q[k, 0], o_q[k, 1], o_q[k, 2], o_q[k, 3]
        r0, r1, r2 = dcm_of(w, x, y, z)
        C_end[0, 0], C_end[0, 1], C_end[0, 2] = r0
        C_end[1, 0], C_end[1, 1], C_end[1, 2] = r1
        C_end[2, 0], C_end[2, 1], C_end[2, 2] = r2
        M = _row(C_xs, k)
        for i in range(3):
            for j in range(3):
                int_C[i, j] += T * (C_end[i, 0] * M[0, j] + C_end[i, 1] * M[1, j] + C_end[i, 2] * M[2, j])
        pw, px, py, pz = w, x, y, z


@numba.njit(cache=True)
def _matmul(A, B, transpose_b, out):
    """out = A B (transpose_b False) or A B^T (True), (r, c) by loops in a fixed order."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * (B[j, k] if transpose_b else B[k, j])
            out[i, j] = s


@numba.njit(cache=True)
def _sandwich(M, P, out):
    """out = M P M^T, (r, r) for M (r, c), P (c, c)."""
    tmp = np.empty((M.shape[0], P.shape[1]))
    _matmul(M, P, False, tmp)
    _matmul(tmp, M, True, out)


@numba.njit(cache=True)
def _propagate(P, F0, q_c, int_C, dv_n, dt):
    """P <- Phi P Phi^T + (Phi Q Phi^T + Q) dt / 2 over the interval (the module docstring)."""
    A = F0 * dt
    for i in range(3):
        for j in range(3):
            A[i, 5 + j] = -int_C[i, j]
    A[3, 0], A[3, 1], A[3, 2] = 0.0, -dv_n[2], dv_n[1]           # [int f^n dt x], E and N rows
    A[4, 0], A[4, 1], A[4, 2] = dv_n[2], 0.0, -dv_n[0]
    for i in range(2):
        for j in range(3):
            A[3 + i, 8 + j] = int_C[i, j]
    Phi = np.empty((_N, _N))
    _matmul(A, A, False, Phi)
    for i in range(_N):
        for j in range(_N):
            Phi[i, j] = (1.0 if i == j else 0.0) + A[i, j] + 0.5 * Phi[i, j]
    PP, PQ = np.empty((_N, _N)), np.empty((_N, _N))
    _sandwich(Phi, P, PP)
    _sandwich(Phi, q_c, PQ)
    for i in range(_N):
        for j in range(_N):
            P[i, j] = PP[i, j] + 0.5 * dt * (PQ[i, j] + q_c[i, j])


@numba.njit(cache=True, inline="always")
def lever_velocity(C_nx, dth_last, w_ie, lever, lever_rate, k, T):
    """C_nx (w_nx^x x r^x + dr^x/dt) (3,) tuple (m/s, n): the IMU site's velocity relative to a
    still point at the arm r^x (``lever`` (n, 3) or (1, 3)) at the interval k's end, its rate
    ``lever_rate`` (n, 3), (1, 3) or (0, 3) for an arm fixed in x, w_nx^x from the last two
    increments dth_last (2, 3) extrapolated to the epoch (the module docstring); C_nx (3, 3),
    w_ie (3,) the Earth rate in n (rad/s). The calibration measures all three components."""
    r = _row(lever, k)
    w = np.empty(3)                                      # w_nx^x
    for j in range(3):
        w_ix = (3.0 * dth_last[1, j] - dth_last[0, j]) / (2.0 * T)
        w[j] = w_ix - (w_ie[0] * C_nx[0, j] + w_ie[1] * C_nx[1, j] + w_ie[2] * C_nx[2, j])
    u = cross_of(w[0], w[1], w[2], r[0], r[1], r[2])
    if lever_rate.shape[0] != 0:
        d = _row(lever_rate, k)
        u = (u[0] + d[0], u[1] + d[1], u[2] + d[2])
    return (C_nx[0, 0] * u[0] + C_nx[0, 1] * u[1] + C_nx[0, 2] * u[2],
            C_nx[1, 0] * u[0] + C_nx[1, 1] * u[1] + C_nx[1, 2] * u[2],
            C_nx[2, 0] * u[0] + C_nx[2, 1] * u[1] + C_nx[2, 2] * u[2])


@numba.njit(cache=True)
def _measurement(vel, C_nx, dth_last, w_ie, lever, lever_rate, k, T):
    """z (E, N) (m/s): the strapdown's horizontal velocity, less C_nx (w_nx^x x r^x + dr^x/dt)
    with the arm r^x (lever (0, 3): none) at the interval k's end (the module docstring)."""
    if lever.shape[0] == 0:
        return vel[0], vel[1]
    e = lever_velocity(C_nx, dth_last, w_ie, lever, lever_rate, k, T)
    return vel[0] - e[0], vel[1] - e[1]


@numba.njit(cache=True)
def _update(P, R, z):
    """The update with z (E, N) (the module docstring): P in place (Joseph, symmetrized); returns
    the state's estimate K z (11,)."""
    a, b = P[3, 3] + R[0, 0], P[3, 4] + R[0, 1]
    c, d = P[4, 3] + R[1, 0], P[4, 4] + R[1, 1]
    det = a * d - b * c
    s00, s01, s10, s11 = d / det, -b / det, -c / det, a / det
    K = np.empty((_N, 2))
    for i in range(_N):
        K[i, 0] = P[i, 3] * s00 + P[i, 4] * s10
        K[i, 1] = P[i, 3] * s01 + P[i, 4] * s11
    IKH = np.eye(_N)
    for i in range(_N):
        IKH[i, 3] -= K[i, 0]
        IKH[i, 4] -= K[i, 1]
    PP, KR = np.empty((_N, _N)), np.empty((_N, _N))
    _sandwich(IKH, P, PP)
    _sandwich(K, R, KR)
    for i in range(_N):
        for j in range(_N):
            P[i, j] = PP[i, j] + KR[i, j]
    for i in range(_N):
        for j in range(i + 1, _N):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j], P[j, i] = s, s
    x = np.empty(_N)
    for i in range(_N):
        x[i] = K[i, 0] * z[0] + K[i, 1] * z[1]
    return x


@numba.njit(cache=True)
def _feed_back(x, q, vel, vel_p, gyro_bias, accel_bias):
    """Reset the estimate x (11,) into the strapdown's q (4,), vel, vel_p (3,) and the compensation
    gyro_bias, accel_bias (3,) (closed loop)."""
    r = quat_of_rotvec(x[0], x[1], x[2])
    q[0], q[1], q[2], q[3] = qmul(r[0], r[1], r[2], r[3], q[0], q[1], q[2], q[3])
    for i in range(2):
        vel[i] -= x[3 + i]
        vel_p[i] -= x[3 + i]
    for i in range(3):
        gyro_bias[i] += x[5 + i]
        accel_bias[i] += x[8 + i]
