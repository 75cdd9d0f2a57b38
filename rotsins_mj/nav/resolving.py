"""Increments of the IMU frame resolved in the vehicle frame through the turntable's axes, the
turntable's own rotation taken out: the conventional schemes' first step (nav.schemes.conventional).

Over an IMU interval of T = t_{i+1} - t_i the turntable turns the IMU against the vehicle, C_bs(t),
and resolving an increment x (dtheta or dvel, in s) in the vehicle frame is int C_bs(t) x'(t) dt;
the gyro's part that is the turntable's own rotation is int w_bs^b dt. Both are expanded about
the interval's middle from the measured angles at the epochs: tau = t - (t_i + t_{i+1}) / 2, each
axis's angle quadratic through a_{i-1}, a_i, a_{i+1} and its deviation from the mean of the ends,
a_mid = (a_i + a_{i+1}) / 2,

    beta(tau) = da tau / T + dda (tau^2 - T^2 / 4) / (2 T^2),  da = a_{i+1} - a_i,
                                                              dda = a_{i+1} - 2 a_i + a_{i-1},

and the rate x' linear through this interval's increment x_k and the one before, x_{k-1}:
x'(tau) = x_k / T + (x_k - x_{k-1}) tau / T^2. The integrals over [-T/2, T/2] used below:
int beta x' = (da (x_k - x_{k-1}) - dda x_k) / 12, int beta_i beta_j x' = da_i da_j x_k / 12,
int beta_j' beta_i = (da_i dda_j - da_j dda_i) / 12, int beta_j' beta_i beta_l = da_i da_j da_l / 12,
each to the order kept (T^3: the error left is O(T^4)).

One axis about z (:func:`to_vehicle`'s fast path, _to_vehicle_z): C_bs = Rz(a), so

    x_b = Rz(a_mid) [x_k + K (da (x_k - x_{k-1}) - dda x_k) / 12 + K^2 da^2 x_k / 24],
    dtheta_b -= da e_z,   K = [e_z x],

exact to third order (rotating by a_mid alone leaves a second-order error that the swing and the
turntable's motion rectify into a drift of about 0.02 arcsec per 6 min).

Any chain of axes (_to_vehicle_chain): C_bs(a) = R_1(a_1) .. R_k(a_k), R_j a rotation about its
rotor's own coordinate axis u_j, outer to inner. With C_m = C_bs(a_mid), E(tau) = C_m^T C_bs(a(tau))
is the product of rotations about axes fixed in s at the middle,

    E = Rot(w_1, beta_1) .. Rot(w_k, beta_k),   w_j = (R_{j+1}(a_mid,j+1) .. R_k(a_mid,k))^T u_j

(each axis seen in the IMU frame at the middle: the inner rotations turn the outer axes), and to
second order in beta, with W_j = [w_j x],

    E = I + sum_j beta_j W_j + Q(beta),   Q(beta) = sum_j beta_j^2 W_j^2 / 2 + sum_{i<j} beta_i beta_j W_i W_j,

the product's ordered square (the axes do not commute). So

    x_b = C_m [x_k + sum_j W_j (da_j (x_k - x_{k-1}) - dda_j x_k) / 12 + Q(da) x_k / 12],

and the turntable's rotation, C_m int w of E (w = sum_j beta_j' P_j w_j the angular velocity of E
in the middle frame, P_j = Rot(w_1, beta_1) .. Rot(w_{j-1}, beta_{j-1}) = I + sum_{i<j} beta_i W_i
+ Q_{<j}(beta)),

    int w_bs^b = C_m sum_j [da_j w_j + sum_{i<j} (da_i dda_j - da_j dda_i) / 12 w_i x w_j
                            + da_j / 12 Q_{<j}(da) w_j],

computed from the angles whose rotation is removed (the measured ones, or the commanded: their
own C_m and w_j). One axis z: Q(da) = da^2 K^2 / 2 and the sum is da e_z, the fast path's
formulas, which the chain kernel reproduces to rounding (tests/test_schemes.py).
"""

import numba
import numpy as np

from ..rotations import ANGLE_SUM_RUN, AXIS_INDEX, sincos_next


def to_vehicle(dtheta, dvel, dtheta_prev, dvel_prev, a, removed, axes):
    """Increments dtheta, dvel (n, 3) in s resolved in the vehicle frame through the turntable
    ``axes`` (names, outer to inner) by the expansions of the module docstring: (th, dv, ok), th
    and dv (n, 3), valid in their first ``ok`` rows (resolving stops at the first interval whose
    end has an angle that is not finite). ``a`` (n + 2, k): the measured angles at the epoch
    before the first interval's start, then at the intervals' ends; ``removed`` (n + 2, k) the
    same of the angles whose rotation is taken out of dtheta; the *_prev (3,) the increments
    before the first row. One axis z: the fast path, bit for bit the single-axis scheme's."""
    n = len(dtheta)
    th, dv = np.empty((n, 3)), np.empty((n, 3))
    if tuple(axes) == ("z",):
        ok = _to_vehicle_z(dtheta, dvel, dtheta_prev, dvel_prev, np.ascontiguousarray(a[:, 0]),
                           np.ascontiguousarray(removed[1:, 0]), th, dv)
    else:
        ok = _to_vehicle_chain(dtheta, dvel, dtheta_prev, dvel_prev, np.ascontiguousarray(a),
                               np.ascontiguousarray(removed), np.array([AXIS_INDEX[x] for x in axes]),
                               removed is a, th, dv)
    return th, dv, ok


@numba.njit(cache=True)
def _expand(xx, xy, px, py, da, dda):
    """The x, y components of the third-order expansion about z (module docstring) before the turn."""
    return (xx + (da * -(xy - py) - dda * -xy) * (1.0 / 12.0) + da * da * -xx * (1.0 / 24.0),
            xy + (da * (xx - px) - dda * xx) * (1.0 / 12.0) + da * da * -xy * (1.0 / 24.0))


@numba.njit(cache=True, nogil=True)
def _to_vehicle_z(dtheta, dvel, dtheta_prev, dvel_prev, a, removed, th, dv):
    """The fast path of one axis about z: increments dtheta, dvel (n, 3) in s resolved in the
    vehicle frame into th, dv over the turntable angles a (n + 2,: the epoch before the first
    interval's start, then its ends), with the rotation of the angles ``removed`` (n + 1,: the
    intervals' ends) taken out of dtheta_z; the *_prev are the increments before the first row.
    Stops at the first interval whose end angle is not finite and returns the number of
    intervals resolved."""
    tpx, tpy, vpx, vpy = dtheta_prev[0], dtheta_prev[1], dvel_prev[0], dvel_prev[1]
    s, c, mid = 0.0, 1.0, np.nan
    for k in range(dtheta.shape[0]):
        if not np.isfinite(a[k + 2]):
            return k
        da, dda = a[k + 2] - a[k + 1], a[k + 2] - 2.0 * a[k + 1] + a[k]
        s, c = sincos_next(0.5 * (a[k + 1] + a[k + 2]), mid, s, c, k % ANGLE_SUM_RUN == 0)
        mid = 0.5 * (a[k + 1] + a[k + 2])
        tx, ty = _expand(dtheta[k, 0], dtheta[k, 1], tpx, tpy, da, dda)
        vx, vy = _expand(dvel[k, 0], dvel[k, 1], vpx, vpy, da, dda)
        th[k, 0], th[k, 1], th[k, 2] = c * tx - s * ty, s * tx + c * ty, dtheta[k, 2] - (removed[k + 1] - removed[k])
        dv[k, 0], dv[k, 1], dv[k, 2] = c * vx - s * vy, s * vx + c * vy, dvel[k, 2]
        tpx, tpy, vpx, vpy = dtheta[k, 0], dtheta[k, 1], dvel[k, 0], dvel[k, 1]
    return dtheta.shape[0]


@numba.njit(cache=True)
def _cross(a, b, out):
    """out = a x b, each (3,)."""
    out[0], out[1], out[2] = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]


@numba.njit(cache=True)
def _middle(a, n, axes, mid, s, c, C, W, da, dda):
    """The chain at the middle of interval n of the angles a (rows n, n + 1, n + 2: the epochs
    before, at the start and at the end): C (3, 3) = C_bs(a_mid), W (k, 3) each axis in s there,
    da, dda (k,) the angles' first and second differences; mid, s, c (k,) carry each axis's
    sincos_next state (its mean angle, sine, cosine) from interval to interval."""
    C[:] = 0.0
    C[0, 0] = C[1, 1] = C[2, 2] = 1.0                 # C accumulates R_j .. R_k, inner first
    for j in range(axes.shape[0] - 1, -1, -1):
        m = 0.5 * (a[n + 1, j] + a[n + 2, j])
        s[j], c[j] = sincos_next(m, mid[j], s[j], c[j], n % ANGLE_SUM_RUN == 0)
        mid[j] = m
        da[j], dda[j] = a[n + 2, j] - a[n + 1, j], a[n + 2, j] - 2.0 * a[n + 1, j] + a[n, j]
        i = axes[j]
        W[j, 0], W[j, 1], W[j, 2] = C[i, 0], C[i, 1], C[i, 2]      # (R_{j+1} .. R_k)^T u_j: row i
        p, q = (i + 1) % 3, (i + 2) % 3                            # R_j about u_j turns rows p, q
        for col in range(3):
            cp, cq = C[p, col], C[q, col]
            C[p, col], C[q, col] = c[j] * cp - s[j] * cq, s[j] * cp + c[j] * cq


@numba.njit(cache=True)
def _ordered_square(W, da, upto, v, u, acc, tmp, out):
    """out += Q_{<upto}(da) v = sum_{i<upto} da_i W_i (da_i W_i v / 2 + sum_{i<l<upto} da_l W_l v),
    W_i v = w_i x v; u (k, 3), acc, tmp (3,) scratch."""
    for j in range(upto):
        _cross(W[j], v, u[j])
        for m in range(3):
            u[j, m] *= da[j]
    acc[:] = 0.0                                       # the sum over l > i
    for j in range(upto - 1, -1, -1):
        for m in range(3):
            tmp[m] = acc[m] + 0.5 * u[j, m]
            acc[m] += u[j, m]
        _cross(W[j], tmp, tmp)
        for m in range(3):
            out[m] += da[j] * tmp[m]


@numba.njit(cache=True)
def _resolved(x, prev, C, W, da, dda, u, acc, tmp, y, out):
    """out = C [x + sum_j W_j (da_j (x - prev) - dda_j x) / 12 + Q(da) x / 12] (module
    docstring); u, acc, tmp, y scratch."""
    k = W.shape[0]
    y[:] = 0.0
    _ordered_square(W, da, k, x, u, acc, tmp, y)
    for j in range(k):
        for m in range(3):
            tmp[m] = da[j] * (x[m] - prev[m]) - dda[j] * x[m]
        _cross(W[j], tmp, tmp)
        for m in range(3):
            y[m] += tmp[m]
    for m in range(3):
        y[m] = x[m] + y[m] * (1.0 / 12.0)
    for m in range(3):
        out[m] = C[m, 0] * y[0] + C[m, 1] * y[1] + C[m, 2] * y[2]


@numba.njit(cache=True)
def _rotation(C, W, da, dda, u, acc, tmp, y, out):
    """out = C sum_j [da_j w_j + sum_{i<j} (da_i dda_j - da_j dda_i) / 12 w_i x w_j
    + da_j / 12 Q_{<j}(da) w_j]: the turntable's rotation over the interval, in b (module
    docstring); u, acc, tmp, y scratch."""
    y[:] = 0.0
    for j in range(W.shape[0]):
        for i in range(j):
            _cross(W[i], W[j], tmp)
            for m in range(3):
                y[m] += (da[i] * dda[j] - da[j] * dda[i]) * (1.0 / 12.0) * tmp[m]
        for m in range(3):
            out[m] = 0.0
        _ordered_square(W, da, j, W[j], u, acc, tmp, out)
        for m in range(3):
            y[m] += da[j] * W[j, m] + da[j] * (1.0 / 12.0) * out[m]
    for m in range(3):
        out[m] = C[m, 0] * y[0] + C[m, 1] * y[1] + C[m, 2] * y[2]


@numba.njit(cache=True, nogil=True)
def _to_vehicle_chain(dtheta, dvel, dtheta_prev, dvel_prev, a, removed, axes, same, th, dv):
    """Increments dtheta, dvel (n, 3) in s resolved in the vehicle frame into th, dv through the
    chain of ``axes`` (each axis's coordinate axis 0, 1, 2 in its rotor, outer to inner) over the
    angles a (n + 2, k), the rotation of the angles ``removed`` (n + 2, k; ``same``: they are a)
    taken out of dtheta (module docstring); the *_prev (3,) are the increments before the first
    row. Stops at the first interval with an end angle that is not finite and returns the number
    of intervals resolved."""
    k = axes.shape[0]
    C, W, da, dda = np.empty((3, 3)), np.empty((k, 3)), np.empty(k), np.empty(k)
    Cr, Wr, dar, ddar = np.empty((3, 3)), np.empty((k, 3)), np.empty(k), np.empty(k)
    mid, s, c = np.full(k, np.nan), np.zeros(k), np.ones(k)
    mid_r, s_r, c_r = np.full(k, np.nan), np.zeros(k), np.ones(k)
    u, acc, tmp, y, rot = np.empty((k, 3)), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    tprev, vprev = dtheta_prev.copy(), dvel_prev.copy()
    for n in range(dtheta.shape[0]):
        for j in range(k):
            if not np.isfinite(a[n + 2, j]):
                return n
        _middle(a, n, axes, mid, s, c, C, W, da, dda)
        if not same:
            _middle(removed, n, axes, mid_r, s_r, c_r, Cr, Wr, dar, ddar)
        _resolved(dtheta[n], tprev, C, W, da, dda, u, acc, tmp, y, th[n])
        _resolved(dvel[n], vprev, C, W, da, dda, u, acc, tmp, y, dv[n])
        if same:
            _rotation(C, W, da, dda, u, acc, tmp, y, rot)
        else:
            _rotation(Cr, Wr, dar, ddar, u, acc, tmp, y, rot)
        for m in range(3):
            th[n, m] -= rot[m]
            tprev[m], vprev[m] = dtheta[n, m], dvel[n, m]
    return dtheta.shape[0]
