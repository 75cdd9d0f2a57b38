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
                   (an arm given in s: r^x = C_xs r^s at the epoch, dr^x/dt from the epochs beside)
    update         S = P_dv,dv + R,  K = P H^T S^-1 (S^-1 by its adjugate),
                   P <- (I - K H) P (I - K H)^T + K R K^T, symmetrized (Joseph: stays positive)
    feedback       q_nx <- q(K z [phi]) q_nx,  v_EN -= K z [dv] (and in the previous velocity the
                   midpoint extrapolation uses),  eps_hat += K z [eps],  nabla_hat += K z [nabla]

The products are written as loops in a fixed order (no BLAS, no fastmath), so their bytes do not
depend on the machine's BLAS (the two large ones leave out their sparse factors' zeros, which
changes no bits: see the note above _transition_sandwich); C_xs is C(q_sx)^T by dcm_of where
q_sx is given; the strapdown is nav.strapdown.integrate itself, compiled with its own flags, the
same bytes as the navigation's Strapdown on the same increments.
"""

import numba
import numpy as np

from ..nav._numba_kalman import compensate, dcm_xs, interval_sums, row, sandwich
from ..nav.strapdown import integrate
from ..rotations import cross_of, qmul, quat_of_rotvec

_N = 11                                 # states: phi 0-2, dv 3-4, eps 5-7, nabla 8-10
_MOVING = 5                             # the states before the drift and bias (constants in F)


@numba.njit(cache=True, nogil=True)
def run(dtheta, dvel, C_xs, q_sx, lever, lever_rate, lever_s, T, m, h, nav, filt, count,
        out_i, out_q, out_gyro, out_accel, out_sigma, out_z):
    """Process the n intervals of dtheta, dvel (n, 3) in x (rad, m/s).

    C_xs : (n, 3, 3) at the intervals' ends, or (1, 3, 3) for every one; unused where q_sx is given.
    q_sx : (n, 4) x's attitude against s at the intervals' ends, C_xs = C(q_sx)^T (dcm_of), or
        (0, 4) to take C_xs.
    lever, lever_rate : the arm r^x (m) and its rate dr^x/dt (m/s) at the intervals' ends, (n, 3)
        or (1, 3) for every one, or (0, 3) for none (no arm: the IMU site measured; no rate: the
        arm fixed in x).
    lever_s : lever is r^s instead (lever_rate unused), turned into x at each update's epoch,
        r^x = C_xs r^s, with its rate from r^x's differences at the epochs beside it (np.gradient's
        over the n epochs: central, one-sided at the first and the last, zero for n = 1).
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
    if q_sx.shape[0] != 0:
        C_xs = dcm_xs(q_sx)
    dth, dv = np.empty((n, 3)), np.empty((n, 3))
    h_ref, vu_ref = np.full(n, h), np.zeros(n)
    o_q, o_v, o_lla = np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3))
    arm, arm_rate = np.empty((1, 3)), np.empty((1, 3))
    work = np.empty((5, _N, _N))                        # the updates' 11 x 11 scratch
    rows, start = 0, 0
    while start < n:
        stop = min(n, start + m - count[1])
        compensate(dtheta, dvel, C_xs, gyro_bias, accel_bias, T, start, stop, dth, dv)
        q0 = (q[0], q[1], q[2], q[3])
        integrate(dth[start:stop], dv[start:stop], h_ref[start:stop], vu_ref[start:stop], T,
                  q, vel, lla, dth_p, dv_p, vel_p, lla_p, o_q[start:stop], o_v[start:stop], o_lla[start:stop])
        interval_sums(q0, o_q, dv, C_xs, T, start, stop, int_C, dv_n, C_end)
        for k in range(max(start, stop - 2), stop):      # the last two compensated dtheta
            dth_last[0, :] = dth_last[1, :]
            dth_last[1, :] = dth[k, :]
        count[0] += stop - start
        count[1] += stop - start
        start = stop
        if count[1] == m:
            _propagate(P, F0, q_c, int_C, dv_n, m * T, work)
            if lever_s:
                _arm_in_x(C_xs, lever, n, stop - 1, T, arm, arm_rate)
                z = _measurement(vel, C_end, dth_last, w_ie, arm, arm_rate, 0, T)
            else:
                z = _measurement(vel, C_end, dth_last, w_ie, lever, lever_rate, stop - 1, T)
            x = _update(P, R, z, work)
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


@numba.njit(cache=True)
def _turned(C_xs, r_s, k, out):
    """out (3,) = C_xs,k r^s_k (either of them (1, ...) for every epoch)."""
    M, r = row(C_xs, k), row(r_s, k)
    for i in range(3):
        out[i] = M[i, 0] * r[0] + M[i, 1] * r[1] + M[i, 2] * r[2]


@numba.njit(cache=True)
def _arm_in_x(C_xs, r_s, n, k, T, arm, arm_rate):
    """arm[0] = r^x at the epoch k of n, arm_rate[0] its rate by differences (run's lever_s)."""
    _turned(C_xs, r_s, k, arm[0])
    if n == 1:
        arm_rate[0, :] = 0.0
        return
    lo, hi = max(0, k - 1), min(n - 1, k + 1)
    a, b = np.empty(3), np.empty(3)
    _turned(C_xs, r_s, lo, a)
    _turned(C_xs, r_s, hi, b)
    step = T if hi - lo == 1 else 2.0 * T
    for i in range(3):
        arm_rate[0, i] = (b[i] - a[i]) / step


# The filter's two large products, out = M P M^T with M the transition Phi or I - K H, are mostly
# the identity's rows: each element is the sum matmul takes (in order over l, from +0.0) of
# (M P)[i, l] M[j, l], with the terms of M's zeros left out. For a finite P that changes no bits:
# such a term is +-0, and adding it to a sum started at +0.0 (never -0.0) leaves the sum as it
# is; a sum whose one term is 1.0 x is 0.0 + x.


@numba.njit(cache=True)
def _transition_sandwich(Phi, P, out, tmp):
    """out = Phi P Phi^T (11, 11) for Phi whose rows _MOVING.. are the identity's (the drift and
    the bias: random constants, their rows of F zero); tmp (11, 11) scratch."""
    for i in range(_N):
        for j in range(_N):
            if i < _MOVING:
                s = 0.0
                for k in range(_N):
                    s += Phi[i, k] * P[k, j]
                tmp[i, j] = s
            else:
                tmp[i, j] = 0.0 + P[i, j]
    for i in range(_N):
        for j in range(_N):
            if j < _MOVING:
                s = 0.0
                for k in range(_N):
                    s += tmp[i, k] * Phi[j, k]
                out[i, j] = s
            else:
                out[i, j] = 0.0 + tmp[i, j]


@numba.njit(cache=True, inline="always")
def _gain_row_dot(i, c3, c4, v3, v4, v_i):
    """Row i of I - K H (c3, c4 its elements in the columns 3, 4 of dv, 1 on the diagonal
    elsewhere, zeros else) dotted with a vector (v3, v4 its elements 3, 4, v_i its element i), in
    matmul's order."""
    if i < 3:
        return ((0.0 + v_i) + c3 * v3) + c4 * v4
    if i < 5:
        return (0.0 + c3 * v3) + c4 * v4
    return ((0.0 + c3 * v3) + c4 * v4) + v_i


@numba.njit(cache=True)
def _gain_sandwich(IKH, P, out, tmp):
    """out = (I - K H) P (I - K H)^T (11, 11) for H = [0 I2 0] (IKH = I - K H); tmp (11, 11)
    scratch."""
    for i in range(_N):
        for j in range(_N):
            tmp[i, j] = _gain_row_dot(i, IKH[i, 3], IKH[i, 4], P[3, j], P[4, j], P[i, j])
    for i in range(_N):
        for j in range(_N):
            out[i, j] = _gain_row_dot(j, IKH[j, 3], IKH[j, 4], tmp[i, 3], tmp[i, 4], tmp[i, j])


@numba.njit(cache=True)
def _propagate(P, F0, q_c, int_C, dv_n, dt, work):
    """P <- Phi P Phi^T + (Phi Q Phi^T + Q) dt / 2 over the interval (the module docstring);
    work (5, 11, 11) scratch."""
    A, Phi, PP, PQ, tmp = work[0], work[1], work[2], work[3], work[4]
    for i in range(_N):
        for j in range(_N):
            A[i, j] = F0[i, j] * dt
    for i in range(3):
        for j in range(3):
            A[i, 5 + j] = -int_C[i, j]
    A[3, 0], A[3, 1], A[3, 2] = 0.0, -dv_n[2], dv_n[1]           # [int f^n dt x], E and N rows
    A[4, 0], A[4, 1], A[4, 2] = dv_n[2], 0.0, -dv_n[0]
    for i in range(2):
        for j in range(3):
            A[3 + i, 8 + j] = int_C[i, j]
    for i in range(_N):                                # Phi = I + A + A^2 / 2
        for j in range(_N):
            if i < _MOVING:                            # A's rows _MOVING.. are zero: A^2's too
                s = 0.0
                for k in range(_MOVING):
                    s += A[i, k] * A[k, j]
                Phi[i, j] = (1.0 if i == j else 0.0) + A[i, j] + 0.5 * s
            else:
                Phi[i, j] = 1.0 if i == j else 0.0
    _transition_sandwich(Phi, P, PP, tmp)
    _transition_sandwich(Phi, q_c, PQ, tmp)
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
    r = row(lever, k)
    w = np.empty(3)                                      # w_nx^x
    for j in range(3):
        w_ix = (3.0 * dth_last[1, j] - dth_last[0, j]) / (2.0 * T)
        w[j] = w_ix - (w_ie[0] * C_nx[0, j] + w_ie[1] * C_nx[1, j] + w_ie[2] * C_nx[2, j])
    u = cross_of(w[0], w[1], w[2], r[0], r[1], r[2])
    if lever_rate.shape[0] != 0:
        d = row(lever_rate, k)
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
def _update(P, R, z, work):
    """The update with z (E, N) (the module docstring): P in place (Joseph, symmetrized); returns
    the state's estimate K z (11,); work (5, 11, 11) scratch."""
    IKH, PP, KR, tmp = work[0], work[1], work[2], work[3]
    a, b = P[3, 3] + R[0, 0], P[3, 4] + R[0, 1]
    c, d = P[4, 3] + R[1, 0], P[4, 4] + R[1, 1]
    det = a * d - b * c
    s00, s01, s10, s11 = d / det, -b / det, -c / det, a / det
    K = np.empty((_N, 2))
    for i in range(_N):
        K[i, 0] = P[i, 3] * s00 + P[i, 4] * s10
        K[i, 1] = P[i, 3] * s01 + P[i, 4] * s11
    for i in range(_N):
        for j in range(_N):
            IKH[i, j] = 1.0 if i == j else 0.0
    for i in range(_N):
        IKH[i, 3] -= K[i, 0]
        IKH[i, 4] -= K[i, 1]
    _gain_sandwich(IKH, P, PP, tmp)
    sandwich(K, R, KR)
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
