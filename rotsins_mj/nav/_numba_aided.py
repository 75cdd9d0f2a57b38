"""The aided navigation's chunk, compiled (nav.aided derives the filter): per IMU sample the
compensated strapdown and the update interval's sums, per update the propagation, the velocity
and position measurements, the update and the closed-loop feedback, no Python per update.

States x (13): phi (3, rad, n), dv (E, N; m/s), dp (E, N; m), eps (3, rad/s, s), nabla (3, m/s^2, s).
Per update interval of c samples, dt = c T, at the state (L, h, v) of its end:

    compensation   dtheta_k -= C_xs,k eps_hat T,   dvel_k -= C_xs,k nabla_hat T
    strapdown      nav.strapdown.integrate over the compensated increments
    sums           int_C = T sum_k C_nx(t_k) C_xs,k,   dv_n = sum_k C_nx(t_(k-1)) dvel_k
    transition     A = F dt with
                   A[phi, phi] = -[w_in^n x] dt,  A[phi, dv] and A[phi, dp_N]: dw_in^n's terms
                   (-dv_N / (R_M + h), dv_E / (R_N + h) - W sin L dp_N / (R_M + h),
                    dv_E tan L / (R_N + h) + W cos L dp_N / (R_M + h)) dt,
                   A[phi, eps] = -int_C,  A[dv, phi] = [dv_n x]_EN,
                   A[dv, dv] = -[(2 w_ie^n + w_en^n) x]_EN,EN dt,  A[dv, nabla] = int_C_EN,
                   A[dp, dv] = I2 dt;   Phi = I + A + A^2 / 2
    propagation    P <- Phi P Phi^T + (Phi Q Phi^T + Q) dt / 2
    measurements   where the epoch has them: v_EN - v_ref,EN (H picks dv), and
                   (wrap(lon - lon_ref) (R_N + h) cos L, (lat - lat_ref) (R_M + h)) (H picks dp;
                   wrap to (-pi, pi]: the reference's longitude is wrapped, the navigation's not),
                   scalar Joseph updates in turn (nav._numba_kalman.scalar_update)
    feedback       q_nx <- q(x[phi]) q_nx,  v_EN -= x[dv],  lat -= x[dp_N] / (R_M + h),
                   lon -= x[dp_E] / ((R_N + h) cos L) (in the previous epoch's too: the midpoint
                   extrapolation), eps_hat += x[eps],  nabla_hat += x[nabla]; x <- 0

The velocity error's terms in the position error through the rates, (2 dw_ie + dw_en) x v, are
left out: on the Schuler loop (dp ~ R phi) they are 2 Omega v / g = 1.5e-4 (dw_ie) and v^2 / (R g)
= 2e-6 (dw_en) of the f x phi term beside them at a ship's 10 m/s, far below what a fix corrects.
"""

import numba
import numpy as np

from ..earth import OMEGA_IE, radii
from ..rotations import qmul, quat_of_rotvec, wrap_angle
from ._numba_kalman import compensate, dcm_xs, interval_sums, matmul, scalar_update
from .strapdown import integrate

N = 13                                  # states: phi 0-2, dv 3-4, dp 5-6, eps 7-9, nabla 10-12


@numba.njit(cache=True, nogil=True)
def run(dtheta, dvel, h_ref, vu_ref, T, m, C_xs, q_sx, z_vel, z_pos, r_diag, nav, filt, count,
        out_q, out_v, out_lla, out_i, out_bias, out_sigma):
    """Process the n intervals of dtheta, dvel (n, 3) in x (rad, m/s).

    h_ref, vu_ref (n,) : the vertical channel's reference at the intervals' ends; T the interval (s);
    m : samples per propagation at most (an update interval without a measurement).
    C_xs (n, 3, 3) or (1, 3, 3), q_sx (n, 4) or (0, 4): x against s, as alignment._numba_fine.run.
    z_vel (n, 3) : the reference velocity (ENU, m/s) at the intervals' ends, NaN where none;
    z_pos (n, 3) : the reference position (lat, lon rad, h m) there, NaN where none;
    r_diag (n, 4) : the measurements' variances (v_E, v_N in m^2/s^2; p_E, p_N in m^2) at the intervals' ends.
    nav : the NavState's arrays (q, vel, lla, dth_p, dv_p, vel_p, lla_p).
    filt : (P (13, 13), gyro_bias (3,), accel_bias (3,), int_C (3, 3), dv_n (3,), C_end (3, 3),
        q_c (13, 13)), updated in place.
    count : int64 (2,): the samples since the last propagation, the epoch of the last interval fed.
    out_q (n, 4), out_v (n, 3), out_lla (n, 3) : the state at each interval's end (after a
    feedback there); out_i (k,), out_bias (k, 6), out_sigma (k, 13), k at least n // m + n's
    measurement epochs + 1: each update's epoch, the drift and bias estimates, the states' 1-sigma.
    Returns the number of updates."""
    q, vel, lla, dth_p, dv_p, vel_p, lla_p = nav
    P, gyro_bias, accel_bias, int_C, dv_n, C_end, q_c = filt
    n = dtheta.shape[0]
    if q_sx.shape[0] != 0:
        C_xs = dcm_xs(q_sx)
    dth, dv = np.empty((n, 3)), np.empty((n, 3))
    x = np.zeros(N)
    work = np.empty((4, N, N))
    rows, start = 0, 0
    while start < n:
        stop = min(n, start + m - count[0])
        for k in range(start, stop):                      # up to the next measurement
            if not (np.isnan(z_vel[k, 0]) and np.isnan(z_pos[k, 0])):
                stop = k + 1
                break
        compensate(dtheta, dvel, C_xs, gyro_bias, accel_bias, T, start, stop, dth, dv)
        q0 = (q[0], q[1], q[2], q[3])
        integrate(dth[start:stop], dv[start:stop], h_ref[start:stop], vu_ref[start:stop], T,
                  q, vel, lla, dth_p, dv_p, vel_p, lla_p, out_q[start:stop], out_v[start:stop], out_lla[start:stop])
        interval_sums(q0, out_q, dv, C_xs, T, start, stop, int_C, dv_n, C_end)
        count[0] += stop - start
        count[1] += stop - start
        k = stop - 1
        measured = not (np.isnan(z_vel[k, 0]) and np.isnan(z_pos[k, 0]))
        start = stop
        if count[0] < m and not measured:
            continue
        _propagate(P, q_c, int_C, dv_n, lla, vel, count[0] * T, work)
        if measured:
            x[:] = 0.0
            _measure(P, x, vel, lla, z_vel[k], z_pos[k], r_diag[k])
            _feed_back(x, q, vel, vel_p, lla, lla_p, gyro_bias, accel_bias)
            out_q[k, :] = q
            out_v[k, :] = vel
            out_lla[k, :] = lla
        out_i[rows] = count[1]
        for i in range(3):
            out_bias[rows, i], out_bias[rows, 3 + i] = gyro_bias[i], accel_bias[i]
        for i in range(N):
            out_sigma[rows, i] = np.sqrt(P[i, i])
        rows += 1
        int_C[:, :] = 0.0
        dv_n[:] = 0.0
        count[0] = 0
    return rows


@numba.njit(cache=True)
def _propagate(P, q_c, int_C, dv_n, lla, vel, dt, work):
    """P <- Phi P Phi^T + (Phi Q Phi^T + Q) dt / 2 (the module docstring) at the state lla, vel;
    work (4, 13, 13) scratch."""
    A, Phi, tmp, PQ = work[0], work[1], work[2], work[3]
    lat, h = lla[0], lla[2]
    r_m, r_n = radii(lat)
    rm, rn = r_m + h, r_n + h
    sl, cl = np.sin(lat), np.cos(lat)
    tl = sl / cl
    w_in = (-vel[1] / rm, OMEGA_IE * cl + vel[0] / rn, OMEGA_IE * sl + vel[0] * tl / rn)
    A[:, :] = 0.0
    A[0, 1], A[0, 2] = w_in[2] * dt, -w_in[1] * dt               # -[w_in x]
    A[1, 0], A[1, 2] = -w_in[2] * dt, w_in[0] * dt
    A[2, 0], A[2, 1] = w_in[1] * dt, -w_in[0] * dt
    A[0, 4] = -dt / rm
    A[1, 3], A[1, 6] = dt / rn, -OMEGA_IE * sl * dt / rm
    A[2, 3], A[2, 6] = tl * dt / rn, OMEGA_IE * cl * dt / rm
    for i in range(3):
        for j in range(3):
            A[i, 7 + j] = -int_C[i, j]
    A[3, 1], A[3, 2] = -dv_n[2], dv_n[1]                         # [int f^n dt x], E and N rows
    A[4, 0], A[4, 2] = dv_n[2], -dv_n[0]
    w_cor_u = 2.0 * OMEGA_IE * sl + vel[0] * tl / rn
    A[3, 4], A[4, 3] = w_cor_u * dt, -w_cor_u * dt
    for i in range(2):
        for j in range(3):
            A[3 + i, 10 + j] = int_C[i, j]
    A[5, 3], A[6, 4] = dt, dt
    matmul(A, A, False, tmp)
    for i in range(N):                                # Phi = I + A + A^2 / 2
        for j in range(N):
            Phi[i, j] = (1.0 if i == j else 0.0) + A[i, j] + 0.5 * tmp[i, j]
    matmul(Phi, P, False, tmp)
    matmul(tmp, Phi, True, A)                          # A <- Phi P Phi^T
    matmul(Phi, q_c, False, tmp)
    matmul(tmp, Phi, True, PQ)
    for i in range(N):
        for j in range(N):
            P[i, j] = A[i, j] + 0.5 * dt * (PQ[i, j] + q_c[i, j])
    for i in range(N):
        for j in range(i + 1, N):
            s = 0.5 * (P[i, j] + P[j, i])
            P[i, j], P[j, i] = s, s


@numba.njit(cache=True)
def _measure(P, x, vel, lla, z_vel, z_pos, r_diag):
    """The scalar updates of the measurements there are (the module docstring): x, P in place."""
    lat, h = lla[0], lla[2]
    r_m, r_n = radii(lat)
    if not np.isnan(z_vel[0]):
        for j in range(2):
            scalar_update(P, x, P[:, 3 + j].copy(), P[3 + j, 3 + j] + r_diag[j], vel[j] - z_vel[j] - x[3 + j])
    if not np.isnan(z_pos[0]):
        y = (wrap_angle(lla[1] - z_pos[1]) * (r_n + h) * np.cos(lat), (lla[0] - z_pos[0]) * (r_m + h))
        for j in range(2):
            scalar_update(P, x, P[:, 5 + j].copy(), P[5 + j, 5 + j] + r_diag[2 + j], y[j] - x[5 + j])


@numba.njit(cache=True)
def _feed_back(x, q, vel, vel_p, lla, lla_p, gyro_bias, accel_bias):
    """Reset the estimate x (13,) into the strapdown's state and the compensation (closed loop)."""
    r = quat_of_rotvec(x[0], x[1], x[2])
    q[0], q[1], q[2], q[3] = qmul(r[0], r[1], r[2], r[3], q[0], q[1], q[2], q[3])
    r_m, r_n = radii(lla[0])
    d_lat, d_lon = x[6] / (r_m + lla[2]), x[5] / ((r_n + lla[2]) * np.cos(lla[0]))
    for i in range(2):
        vel[i] -= x[3 + i]
        vel_p[i] -= x[3 + i]
    lla[0] -= d_lat
    lla_p[0] -= d_lat
    lla[1] -= d_lon
    lla_p[1] -= d_lon
    for i in range(3):
        gyro_bias[i] += x[7 + i]
        accel_bias[i] += x[10 + i]
