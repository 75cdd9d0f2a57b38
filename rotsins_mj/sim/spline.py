"""C2 cubic spline through uniformly spaced knots, compiled: the true motion between MuJoCo's knots.

Knots y_k at t = k h (k = 0 .. L-1), each column a joint coordinate. The spline is given by its
second derivatives m_k, from the tridiagonal system

    m_{k-1} + 4 m_k + m_{k+1} = 6 (y_{k+1} - 2 y_k + y_{k-1}) / h^2,   m_0 = m_{L-1} = 0 (natural)

(Thomas algorithm). On the step [t_k, t_k + h], with u = t - t_k and dm = (m_{k+1} - m_k) / h:

    y(u)   = y_k + b_k u + m_k u^2 / 2 + dm u^3 / 6,   b_k = (y_{k+1} - y_k) / h - h (2 m_k + m_{k+1}) / 6
    y'(u)  = b_k + m_k u + dm u^2 / 2
    y''(u) = m_k + dm u

The influence of the end conditions decays by 2 - sqrt(3) ~ 0.27 per knot, so a window's spline
agrees with the whole run's to rounding more than ~30 knots from the window's ends.
"""

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def second_derivatives(y, h):
    """Second derivatives m (L, ncol) of the natural spline through y (L, ncol) at spacing h."""
    L, ncol = y.shape
    m = np.zeros((L, ncol))
    if L < 3:
        return m
    c = np.empty(L)                  # forward-elimination factors, shared by every column
    c[1] = 1.0 / 4.0
    for k in range(2, L - 1):
        c[k] = 1.0 / (4.0 - c[k - 1])
    s = 6.0 / (h * h)
    for k in range(1, L - 1):        # row by row: the columns of a row sit together in memory
        for j in range(ncol):
            rhs = s * (y[k + 1, j] - 2.0 * y[k, j] + y[k - 1, j])
            m[k, j] = (rhs - m[k - 1, j]) * c[k]
    for k in range(L - 3, 0, -1):
        for j in range(ncol):
            m[k, j] -= c[k] * m[k + 1, j]
    return m


@numba.njit(cache=True, inline="always")
def evaluate(y, m, h, k, u, q, qd, qdd):
    """Spline value, first and second derivative on step k at offset u (s) into q, qd, qdd."""
    for j in range(y.shape[1]):
        mk = m[k, j]
        dm = (m[k + 1, j] - mk) / h
        b = (y[k + 1, j] - y[k, j]) / h - h * (2.0 * mk + m[k + 1, j]) / 6.0
        q[j] = y[k, j] + u * (b + u * (0.5 * mk + u * dm / 6.0))
        qd[j] = b + u * (mk + 0.5 * u * dm)
        qdd[j] = mk + u * dm
