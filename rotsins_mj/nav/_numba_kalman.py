"""Compiled pieces every Kalman filter of the package shares (the fine alignment's, the aided
navigation's, the calibration's): the frame's DCMs from its quaternions, the compensation of the
increments by estimated drifts and biases, the sums over an update interval its transition takes,
dense products in a fixed order (no BLAS, no fastmath: their bytes do not depend on the machine),
and one scalar measurement's Joseph update. alignment._numba_fine's module docstring derives the
filter they serve.
"""

import numba
import numpy as np

from ..rotations import dcm_of


@numba.njit(cache=True, inline="always")
def row(M, k):
    """Row k of M (n, ...), or its only row where n is 1 (one value for every epoch)."""
    return M[0] if M.shape[0] == 1 else M[k]


@numba.njit(cache=True)
def dcm_xs(q_sx):
    """C_xs (n, 3, 3) = C(q_sx)^T of q_sx (n, 4), by dcm_of."""
    C = np.empty((q_sx.shape[0], 3, 3))
    for k in range(q_sx.shape[0]):
        rows = dcm_of(q_sx[k, 0], q_sx[k, 1], q_sx[k, 2], q_sx[k, 3])
        for i in range(3):
            for j in range(3):
                C[k, j, i] = rows[i][j]
    return C


@numba.njit(cache=True, inline="always")
def times_columns(r, C, k):
    """The row r (3-tuple) times C[k] (or C[0] for every k where C is (1, 3, 3)): a 3-tuple."""
    k = 0 if C.shape[0] == 1 else k
    return (r[0] * C[k, 0, 0] + r[1] * C[k, 1, 0] + r[2] * C[k, 2, 0],
            r[0] * C[k, 0, 1] + r[1] * C[k, 1, 1] + r[2] * C[k, 2, 1],
            r[0] * C[k, 0, 2] + r[1] * C[k, 1, 2] + r[2] * C[k, 2, 2])


@numba.njit(cache=True, inline="always")
def times_vector(C, k, v):
    """C[k] (or C[0] where C is (1, 3, 3)) times v (3-tuple): a 3-tuple."""
    k = 0 if C.shape[0] == 1 else k
    return (C[k, 0, 0] * v[0] + C[k, 0, 1] * v[1] + C[k, 0, 2] * v[2],
            C[k, 1, 0] * v[0] + C[k, 1, 1] * v[1] + C[k, 1, 2] * v[2],
            C[k, 2, 0] * v[0] + C[k, 2, 1] * v[1] + C[k, 2, 2] * v[2])


@numba.njit(cache=True, inline="always")
def add_scaled(acc, T, a):
    """acc + T a, elementwise (3-tuples)."""
    return acc[0] + T * a[0], acc[1] + T * a[1], acc[2] + T * a[2]


@numba.njit(cache=True)
def compensate(dtheta, dvel, C_xs, gyro_bias, accel_bias, T, start, stop, dth, dv):
    """dth, dv [start:stop] = the increments less C_xs eps_hat T, C_xs nabla_hat T."""
    g = (gyro_bias[0], gyro_bias[1], gyro_bias[2])
    a = (accel_bias[0], accel_bias[1], accel_bias[2])
    for k in range(start, stop):
        eg, ea = times_vector(C_xs, k, g), times_vector(C_xs, k, a)
        for i in range(3):
            dth[k, i] = dtheta[k, i] - eg[i] * T
            dv[k, i] = dvel[k, i] - ea[i] * T


@numba.njit(cache=True)
def interval_sums(q0, o_q, dv, C_xs, T, start, stop, int_C, dv_n, C_end):
    """Add the intervals start..stop-1 to the sums: T C_nx(t_k) C_xs,k to int_C (3, 3),
    C_nx(t_(k-1)) dv_k to dv_n (3,) (the strapdown's attitudes o_q (n, 4) at the intervals' ends,
    q0 (4,) before the first); the last C_nx(t_k) into C_end (3, 3). Each C_nx by dcm_of once,
    kept for the next interval's dv; the sums in registers, each in the order of the intervals."""
    r0, r1, r2 = dcm_of(q0[0], q0[1], q0[2], q0[3])
    s0, s1, s2 = (int_C[0, 0], int_C[0, 1], int_C[0, 2]), (int_C[1, 0], int_C[1, 1], int_C[1, 2]), \
        (int_C[2, 0], int_C[2, 1], int_C[2, 2])
    e0, e1, e2 = dv_n[0], dv_n[1], dv_n[2]
    for k in range(start, stop):
        v0, v1, v2 = dv[k, 0], dv[k, 1], dv[k, 2]
        e0 += r0[0] * v0 + r0[1] * v1 + r0[2] * v2
        e1 += r1[0] * v0 + r1[1] * v1 + r1[2] * v2
        e2 += r2[0] * v0 + r2[1] * v1 + r2[2] * v2
        r0, r1, r2 = dcm_of(o_q[k, 0], o_q[k, 1], o_q[k, 2], o_q[k, 3])
        s0 = add_scaled(s0, T, times_columns(r0, C_xs, k))
        s1 = add_scaled(s1, T, times_columns(r1, C_xs, k))
        s2 = add_scaled(s2, T, times_columns(r2, C_xs, k))
    for j in range(3):
        int_C[0, j], int_C[1, j], int_C[2, j] = s0[j], s1[j], s2[j]
        if stop > start:
            C_end[0, j], C_end[1, j], C_end[2, j] = r0[j], r1[j], r2[j]
    dv_n[0], dv_n[1], dv_n[2] = e0, e1, e2


@numba.njit(cache=True)
def matmul(A, B, transpose_b, out):
    """out = A B (transpose_b False) or A B^T (True), (r, c) by loops in a fixed order."""
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            s = 0.0
            for k in range(A.shape[1]):
                s += A[i, k] * (B[j, k] if transpose_b else B[k, j])
            out[i, j] = s


@numba.njit(cache=True)
def sandwich(M, P, out):
    """out = M P M^T, (r, r) for M (r, c), P (c, c)."""
    tmp = np.empty((M.shape[0], P.shape[1]))
    matmul(M, P, False, tmp)
    matmul(tmp, M, True, out)


@numba.njit(cache=True)
def scalar_update(P, x, ph, s, nu):
    """One scalar measurement's update in Joseph's form, x and P (N, N) in place: ph = P H^T (N,),
    s its innovation variance H P H^T + r, nu the innovation: k = ph / s, x += k nu,
    P += -k ph^T - ph k^T + k k^T s."""
    n = P.shape[0]
    kv = ph / s
    for a in range(n):
        x[a] += kv[a] * nu
    for a in range(n):
        for b in range(n):
            P[a, b] += -kv[a] * ph[b] - ph[a] * kv[b] + kv[a] * kv[b] * s
