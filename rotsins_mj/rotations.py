"""Rotations: quaternions (w-first, as MuJoCo), DCMs, rotation vectors and attitude angles.

Naming: ``C_ab`` is the DCM that takes a vector from frame b to frame a (v_a = C_ab @ v_b);
``q_ab`` the matching unit quaternion, w-first. All functions are vectorized over leading axes.

Attitude angles (ENU navigation frame, body x right / y forward / z up) follow the gimbal order of
the swing table: C_nb = Rz(yaw) @ Rx(pitch) @ Ry(roll). Pitch is about x (nose up positive), roll
about y (right wing down positive), yaw about z (counter-clockwise from north seen from above);
heading = -yaw, clockwise from north, in [0, 2pi).
"""

import numba
import numpy as np
from numba.extending import register_jitable


def skew(v):
    """Skew-symmetric matrix [v x], shape (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    z = np.zeros_like(v[..., 0])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def quat_mul(p, q):
    """Hamilton product p * q (w-first)."""
    return np.stack(qmul(*np.moveaxis(np.asarray(p, float), -1, 0), *np.moveaxis(np.asarray(q, float), -1, 0)), -1)


@register_jitable(inline="always")
def qmul(pw, px, py, pz, qw, qx, qy, qz):
    """Hamilton product p * q of quaternions given by their components (scalars, or arrays
    elementwise; compiled into kernels too): the (w, x, y, z) tuple."""
    return (pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw)


def quat_conj(q):
    """Conjugate (inverse of a unit quaternion)."""
    return np.asarray(q, float) * np.array([1.0, -1.0, -1.0, -1.0])


def quat_to_dcm(q):
    """Unit quaternion q_ab (..., 4) -> DCM C_ab (..., 3, 3), by :func:`dcm_of`."""
    rows = dcm_of(*np.moveaxis(np.asarray(q, float), -1, 0))
    return np.stack([np.stack(row, -1) for row in rows], -2)


@register_jitable(inline="always")
def dcm_of(w, x, y, z):
    """The DCM C(q) of the unit quaternion q = (w, x, y, z) by rows, ((C00, C01, C02), (C10, C11,
    C12), (C20, C21, C22)); components as scalars or arrays elementwise (inlined into kernels,
    compiled with their flags). The one quaternion-to-DCM formula of the package:

        C = (w^2 - |v|^2) I + 2 v v^T + 2 w [v x],  v = (x, y, z),  w^2 + |v|^2 = 1,

    its diagonal written 1 - 2 (the other two squares)."""
    return ((1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)),
            (2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)),
            (2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)))


@register_jitable(inline="always")
def rotate_of(w, x, y, z, v0, v1, v2):
    """C(q) v for the unit quaternion q = (w, x, y, z) and the vector v (components), by
    :func:`dcm_of`: the tuple (3,)."""
    r0, r1, r2 = dcm_of(w, x, y, z)
    return (r0[0] * v0 + r0[1] * v1 + r0[2] * v2,
            r1[0] * v0 + r1[1] * v1 + r1[2] * v2,
            r2[0] * v0 + r2[1] * v1 + r2[2] * v2)


@register_jitable(inline="always")
def cross_of(a0, a1, a2, b0, b1, b2):
    """a x b of vectors given by their components: the tuple (3,)."""
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@numba.njit(cache=True, inline="always")
def quat_of_rotvec(v0, v1, v2):
    """Rotation vector v (rad, components) -> unit quaternion (w, x, y, z): (cos a/2, sin(a/2)/a v),
    a = |v|, compiled into kernels; below a = 0.01 rad by the series, whose next terms (a^6 / 46080, a^6 / 645120) are
    under 1e-16 there: exact in double precision."""
    a2 = v0 * v0 + v1 * v1 + v2 * v2
    if a2 < 1e-4:
        c = 1.0 - a2 * (1.0 / 8.0) + a2 * a2 * (1.0 / 384.0)
        k = 0.5 - a2 * (1.0 / 48.0) + a2 * a2 * (1.0 / 3840.0)
    else:
        a = np.sqrt(a2)
        c = np.cos(0.5 * a)
        k = np.sin(0.5 * a) / a
    return c, k * v0, k * v1, k * v2


def dcm_to_quat(C):
    """DCM C_ab -> unit quaternion q_ab with w >= 0 (Shepperd's method, see :func:`quat_of_dcm`)."""
    C = np.asarray(C, float)
    flat = np.ascontiguousarray(C.reshape(-1, 3, 3))
    q = np.empty((len(flat), 4))
    _dcm_to_quat_many(flat, q)
    return q.reshape(C.shape[:-2] + (4,))


@numba.njit(cache=True, nogil=True)
def _dcm_to_quat_many(C, q):
    for i in range(C.shape[0]):
        q[i, 0], q[i, 1], q[i, 2], q[i, 3] = quat_of_dcm(C[i])


@numba.njit(cache=True, inline="always")
def quat_of_dcm(C):
    """One DCM (3, 3) -> (w, x, y, z) with w >= 0: Shepperd's method, from the largest of the
    trace and the diagonal, so no division is by a small number."""
    tr = C[0, 0] + C[1, 1] + C[2, 2]
    d21, d02, d10 = C[2, 1] - C[1, 2], C[0, 2] - C[2, 0], C[1, 0] - C[0, 1]
    s21, s02, s10 = C[2, 1] + C[1, 2], C[0, 2] + C[2, 0], C[1, 0] + C[0, 1]
    if tr >= C[0, 0] and tr >= C[1, 1] and tr >= C[2, 2]:
        w, x, y, z = 1.0 + tr, d21, d02, d10
        k = w
    elif C[0, 0] >= C[1, 1] and C[0, 0] >= C[2, 2]:
        w, x, y, z = d21, 1.0 + C[0, 0] - C[1, 1] - C[2, 2], s10, s02
        k = x
    elif C[1, 1] >= C[2, 2]:
        w, x, y, z = d02, s10, 1.0 - C[0, 0] + C[1, 1] - C[2, 2], s21
        k = y
    else:
        w, x, y, z = d10, s02, s21, 1.0 - C[0, 0] - C[1, 1] + C[2, 2]
        k = z
    f = 0.5 / np.sqrt(k)
    if w < 0.0:
        f = -f
    return w * f, x * f, y * f, z * f


@numba.njit(cache=True, inline="always")
def sincos(x):
    """sin x, cos x; below 1e-3 rad (the mount's angles, small changes of an angle) by their
    series, exact to rounding (the first term left out is under 1e-27 of the result)."""
    if abs(x) < 1e-3:
        x2 = x * x
        return x * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0))), \
            1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0))
    return np.sin(x), np.cos(x)


ANGLE_SUM_RUN = 16      # steps of sincos_next between fresh evaluations: at most 2 roundings each


@numba.njit(cache=True, inline="always")
def sincos_next(x, x_prev, s_prev, c_prev, fresh):
    """sin x, cos x for an angle x (rad) that walks in small steps: by the angle sum from
    s_prev, c_prev = sin, cos of x_prev with the series of the step (sincos), each step adding
    at most two roundings, so that a caller evaluates afresh (``fresh``) every ANGLE_SUM_RUN
    steps (the result is then within 1e-14 of libm's); afresh as well where the step is 1e-3
    rad or more or not finite (a NaN angle gives NaN, and the next angle starts afresh)."""
    d = x - x_prev
    if fresh or not abs(d) < 1e-3:
        return np.sin(x), np.cos(x)
    sd, cd = sincos(d)
    return s_prev * cd + c_prev * sd, c_prev * cd - s_prev * sd


def rotvec_to_quat(phi):
    """Rotation vector (rad) -> unit quaternion, accurate for small angles."""
    phi = np.asarray(phi, float)
    a = np.linalg.norm(phi, axis=-1, keepdims=True)
    half = 0.5 * a
    small = a < 1e-4
    k = np.where(small, 0.5 - a * a / 48.0, np.sin(half) / np.where(small, 1.0, a))
    return np.concatenate([np.cos(half), k * phi], -1)


def quat_to_rotvec(q):
    """Unit quaternion -> rotation vector (rad) of the shortest equivalent rotation."""
    q = np.asarray(q, float)
    flat = np.ascontiguousarray(q.reshape(-1, 4))
    out = np.empty((len(flat), 3))
    _rotvec_many(flat, out)
    return out.reshape(q.shape[:-1] + (3,))


@numba.njit(cache=True, nogil=True)
def _rotvec_many(q, out):
    for i in range(q.shape[0]):
        out[i, 0], out[i, 1], out[i, 2] = rotvec_of(q[i, 0], q[i, 1], q[i, 2], q[i, 3])


@numba.njit(cache=True, inline="always")
def rotvec_of(w, x, y, z):
    """Rotation vector (rad) of the unit quaternion (w, x, y, z), the shortest equivalent
    rotation: 2 atan2(|v|, w) v / |v|, by its series 2 v / w below |v| = 1e-8."""
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    s = np.sqrt(x * x + y * y + z * z)
    k = 2.0 / w if s < 1e-8 else 2.0 * np.arctan2(s, w) / s
    return k * x, k * y, k * z


#: A frame's own axes by name, as the turntable's axes are named (sim.model): index into (x, y, z).
AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


def quat_about(axis, angle):
    """Quaternion (w-first) of a rotation by ``angle`` (rad, any shape) about the frame's own
    ``axis`` ("x", "y" or "z"), i.e. of Rx, Ry or Rz(angle); shape angle.shape + (4,)."""
    half = 0.5 * np.asarray(angle, float)
    z = np.zeros_like(half)
    parts = [z, z, z]
    parts[AXIS_INDEX[axis]] = np.sin(half)
    return np.stack([np.cos(half), *parts], -1)


def quat_about_z(angle):
    """Quaternion (w-first) of a rotation by ``angle`` (rad) about z, i.e. of Rz(angle); vectorized."""
    return quat_about("z", angle)


def quat_sb(angles, axes):
    """q_sb (n, 4), w-first, of the turntable's axes ``axes`` (names, outer to inner along the
    kinematic chain, each about its rotor's own axis) at the angles (n, k) rad: C_bs =
    R_1(alpha_1) .. R_k(alpha_k) (the nominal chain: no mount, no wobble), so q_sb = q_k(-alpha_k)
    .. q_1(-alpha_1). One axis z: quat_about_z(-alpha) to the bit."""
    angles = np.asarray(angles, float)
    q = quat_about(axes[-1], -angles[..., -1])
    for j in range(len(axes) - 2, -1, -1):
        q = quat_mul(q, quat_about(axes[j], -angles[..., j]))
    return q


def axes_in_s(angles, axes):
    """Each turntable axis in the IMU frame at the angles (n, k): (n, k, 3), axis j's unit vector
    w_j = (R_{j+1}(alpha_{j+1}) .. R_k(alpha_k))^T u_j (the inner rotations turn the outer axes;
    the innermost is its own coordinate axis u_k, exactly)."""
    angles = np.asarray(angles, float)
    n, k = angles.shape[:-1], len(axes)
    w = np.empty(n + (k, 3))
    T = np.broadcast_to(np.eye(3), n + (3, 3))               # R_{j+1} .. R_k
    for j in range(k - 1, -1, -1):
        w[..., j, :] = T[..., AXIS_INDEX[axes[j]], :]         # T^T u_j: a row of T
        T = axis_rot(np.eye(3)[AXIS_INDEX[axes[j]]], angles[..., j]) @ T
    return w


def dcm_bs(angles, axes):
    """C_bs (n, 3, 3) of the turntable's axes at the angles (n, k) (see quat_sb): the product
    R_1(alpha_1) .. R_k(alpha_k), left to right; one axis: axis_rot of it to the bit."""
    angles = np.asarray(angles, float)
    C = axis_rot(np.eye(3)[AXIS_INDEX[axes[0]]], angles[..., 0])
    for j in range(1, len(axes)):
        C = C @ axis_rot(np.eye(3)[AXIS_INDEX[axes[j]]], angles[..., j])
    return C


def axis_rot(axis, angle):
    """DCM of a right-handed rotation by ``angle`` about a unit ``axis`` (Rodrigues)."""
    axis = np.asarray(axis, float)
    angle = np.asarray(angle, float)[..., None, None]
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * (K @ K)


def euler_to_dcm(roll, pitch, yaw):
    """(roll, pitch, yaw) (rad) -> C_nb = Rz(yaw) Rx(pitch) Ry(roll)."""
    return (axis_rot([0, 0, 1], yaw) @ axis_rot([1, 0, 0], pitch)) @ axis_rot([0, 1, 0], roll)


def dcm_to_euler(C):
    """C_nb -> (roll, pitch, yaw) in rad, the inverse of :func:`euler_to_dcm` for |pitch| < 90 deg."""
    C = np.asarray(C, float)
    return _euler(C[..., 2, 1], C[..., 2, 0], C[..., 2, 2], C[..., 0, 1], C[..., 1, 1])


def quat_to_euler(q):
    """q_nb -> (roll, pitch, yaw) as :func:`dcm_to_euler` of its DCM, from the five DCM elements
    the angles use, without forming the matrix."""
    return euler_of(*np.moveaxis(np.asarray(q, float), -1, 0))


@register_jitable(inline="always")
def euler_of(w, x, y, z):
    """(roll, pitch, yaw) of q_nb = (w, x, y, z), components as scalars or arrays (compiled into
    kernels too), from the DCM elements C21, C20, C22, C01, C11 of :func:`dcm_of`."""
    r0, r1, r2 = dcm_of(w, x, y, z)
    return _euler(r2[1], r2[0], r2[2], r0[1], r1[1])


@register_jitable(inline="always")
def _euler(c21, c20, c22, c01, c11):
    """Roll, pitch, yaw from the DCM elements C21, C20, C22, C01, C11 of Rz(yaw) Rx(pitch) Ry(roll)."""
    return np.arctan2(-c20, c22), np.arcsin(np.minimum(np.maximum(c21, -1.0), 1.0)), np.arctan2(-c01, c11)


def heading(yaw):
    """Heading clockwise from north in [0, 2pi) from the yaw angle."""
    return np.mod(-np.asarray(yaw, float), 2 * np.pi)


def euler_errors(q_est, q_true):
    """Roll, pitch and heading errors (rad), estimated minus true, (n, 3); heading is clockwise
    from north (minus yaw), roll and heading wrapped to (-pi, pi]. NaN attitudes give NaN."""
    return np.stack(euler_error_of(*np.moveaxis(np.asarray(q_est, float), -1, 0),
                                   *np.moveaxis(np.asarray(q_true, float), -1, 0)), -1)


@register_jitable(inline="always")
def euler_error_of(ew, ex, ey, ez, tw, tx, ty, tz):
    """euler_errors of one estimated and one true quaternion by components (or arrays of them)."""
    (r_e, p_e, y_e), (r_t, p_t, y_t) = euler_of(ew, ex, ey, ez), euler_of(tw, tx, ty, tz)
    return wrap_angle(r_e - r_t), p_e - p_t, wrap_angle(y_t - y_e)


@register_jitable(inline="always")
def wrap_angle(a):
    """An angle or an angle difference (rad; a scalar or an array, compiled into kernels too)
    less its nearest whole turns, into [-pi, pi]: a heading's, a course's, a longitude's across
    the date line. Near a whole turn the subtraction is exact (Sterbenz), so a small difference
    across the date line keeps its own rounding, not that of a sum near 3 pi."""
    return a - 2.0 * np.pi * np.rint(a / (2.0 * np.pi))


def attitude_error(q_est, q_true):
    """Small-angle attitude error phi (rad), shape (..., 3), in the reference frame a of q_ab.

    Defined by C_est = (I - [phi x]) C_true (the phi-angle convention of Titterton & Weston):
    phi = rotation vector of q_true * conj(q_est) expressed in frame a.
    """
    return quat_to_rotvec(quat_mul(q_true, quat_conj(q_est)))
