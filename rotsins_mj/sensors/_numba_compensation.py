"""The compensation's compiled kernel (sensors.compensation: the model and its inverse)."""

import math

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def compensate(dtheta_m, dvel_m, Kg_inv, bg, Ka_inv, ba, quad, arms, a, T, R, last_u, last_d, started,
               dtheta, dvel):
    """Compensated increments dtheta, dvel (n, 3) of the measured dtheta_m, dvel_m (n, 3), row by
    row (sensors.compensation's module docstring): the gyros' Kg_inv (3, 3) and bias bg (3,)
    rad/s, the accelerometers' Ka_inv, ba, quad (3,) s^2/m, the skew a = tau / T, the lever arms
    arms (3, 3) m (all zero: no size effect) and the Earth's radius R. The state carried across
    calls is updated in place: last_u (3,) the previous interval's u, last_d (2, 3) the two
    previous intervals' dtheta (last_d[1] the latest); ``started`` False on a run's first call
    (the first interval then stands for the missing past). Returns True (now started)."""
    sized = False
    for i in range(3):
        for j in range(3):
            sized = sized or arms[i, j] != 0.0
    y, u0, u = np.empty(3), np.empty(3), np.empty(3)
    for k in range(dtheta_m.shape[0]):
        for i in range(3):
            dtheta[k, i] = (Kg_inv[i, 0] * (dtheta_m[k, 0] - bg[0] * T) + Kg_inv[i, 1] * (dtheta_m[k, 1] - bg[1] * T)
                            + Kg_inv[i, 2] * (dtheta_m[k, 2] - bg[2] * T))
            y[i] = dvel_m[k, i] - ba[i] * T
        for i in range(3):
            u0[i] = Ka_inv[i, 0] * y[0] + Ka_inv[i, 1] * y[1] + Ka_inv[i, 2] * y[2]
        for i in range(3):                       # the quadratic term, to first order
            y[i] = y[i] - quad[i] * u0[i] * u0[i] / T
        for i in range(3):
            u[i] = Ka_inv[i, 0] * y[0] + Ka_inv[i, 1] * y[1] + Ka_inv[i, 2] * y[2]
        if not started:
            for i in range(3):
                last_u[i] = u[i]
                last_d[0, i] = last_d[1, i] = dtheta[k, i]
            started = True
        for i in range(3):                       # the skew, by linear extrapolation
            prev = last_u[i]
            last_u[i] = u[i]
            u[i] = u[i] + a * (u[i] - prev)
        if sized:
            _size_effect(dtheta[k], last_d, arms, u, T, R)
        for i in range(3):
            last_d[0, i] = last_d[1, i]
            last_d[1, i] = dtheta[k, i]
            dvel[k, i] = u[i]
    return started


@numba.njit(cache=True, inline="always")
def _size_effect(d, last_d, arms, u, T, R):
    """Take from u (3,) each accelerometer's own axis's size effect over the interval of gyro
    increment d (3,), last_d (2, 3) the two before: dw x r_i + T w x (w x r_i) - T Gamma r_i."""
    w0, w1, w2 = d[0] / T, d[1] / T, d[2] / T
    c0 = (3.0 * d[0] - 4.0 * last_d[1, 0] + last_d[0, 0]) / (2.0 * T)
    c1 = (3.0 * d[1] - 4.0 * last_d[1, 1] + last_d[0, 1]) / (2.0 * T)
    c2 = (3.0 * d[2] - 4.0 * last_d[1, 2] + last_d[0, 2]) / (2.0 * T)
    ww = w0 * w0 + w1 * w1 + w2 * w2
    g = math.sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]) / T     # the specific force: the vertical
    s = 1.0 / (g * T) if g > 0.0 else 0.0
    v0, v1, v2 = u[0] * s, u[1] * s, u[2] * s
    k = g / R
    e0 = e1 = e2 = 0.0
    for i in range(3):
        r0, r1, r2 = arms[i, 0], arms[i, 1], arms[i, 2]
        wr = w0 * r0 + w1 * r1 + w2 * r2
        vr = v0 * r0 + v1 * r1 + v2 * r2
        if i == 0:
            tangential, wi, vi, ri = c1 * r2 - c2 * r1, w0, v0, r0
        elif i == 1:
            tangential, wi, vi, ri = c2 * r0 - c0 * r2, w1, v1, r1
        else:
            tangential, wi, vi, ri = c0 * r1 - c1 * r0, w2, v2, r2
        e = tangential + T * (wi * wr - ri * ww) - T * k * (3.0 * vi * vr - ri)
        if i == 0:
            e0 = e
        elif i == 1:
            e1 = e
        else:
            e2 = e
    u[0] -= e0
    u[1] -= e1
    u[2] -= e2
