"""Forward kinematics of the model's joint chain, with first and second time derivatives.

MuJoCo's own ``mj_kinematics`` gives poses only. The ideal IMU needs the angular rate and the
linear acceleration of the sensor site along a smooth trajectory q(t), so this module walks the
same chain (body offsets, then each joint in the body's order, exactly as ``mj_kinematics``
does) on second-order jets: each quantity is carried with its first and second time derivative,
(x, dx/dt, d2x/dt2), vectorized over many time points.

Frames: w = MuJoCo world. A pose jet is (R, p) with R (3, N, 3, 3) = (R_wx, dR_wx/dt, d2R_wx/dt2)
and p (3, N, 3) = (p_w, v_w, a_w) of a frame x's origin.
"""

import mujoco
import numba
import numpy as np

from .rotations import quat_to_dcm, vee


_FIXED, _HINGE, _SLIDE = 0, 1, 2


class Chain:
    """The path of bodies from the world to ``body`` (and optionally a site on it).

    Only hinge and slide joints are supported (the swing table, mount and turntable are made of
    them); every joint coordinate is a scalar, so the chain is driven by qpos jets directly. The
    walk is compiled to an op table (fixed offset, hinge, slide) run by a numba kernel.
    """

    def __init__(self, model, body, site=None):
        path = []
        b = body
        while b != 0:
            path.append(b)
            b = model.body_parentid[b]
        ops = []
        for b in reversed(path):
            ops.append((_FIXED, model.body_pos[b], np.zeros(3), quat_to_dcm(model.body_quat[b]), 0, 0.0))
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                jt = int(model.jnt_type[j])
                kind = {int(mujoco.mjtJoint.mjJNT_HINGE): _HINGE, int(mujoco.mjtJoint.mjJNT_SLIDE): _SLIDE}.get(jt)
                if kind is None:
                    raise ValueError(f"joint {model.joint(j).name!r}: only hinge and slide joints are supported")
                adr = int(model.jnt_qposadr[j])
                ops.append((kind, model.jnt_axis[j], model.jnt_pos[j], np.eye(3), adr, float(model.qpos0[adr])))
        if site is not None:
            ops.append((_FIXED, model.site_pos[site], np.zeros(3), quat_to_dcm(model.site_quat[site]), 0, 0.0))
        self.op_kind = np.array([o[0] for o in ops], dtype=np.int64)
        self.op_vec = np.array([o[1] for o in ops], dtype=float)
        self.op_anchor = np.array([o[2] for o in ops], dtype=float)
        self.op_rot = np.array([o[3] for o in ops], dtype=float)
        self.op_adr = np.array([o[4] for o in ops], dtype=np.int64)
        self.op_ref = np.array([o[5] for o in ops], dtype=float)

    def pose(self, q, order=2):
        """Pose jets of the chain's end frame.

        q : (order + 1, N, nq) joint position jets (qpos, qvel, qacc along the trajectory).
        Returns R (order + 1, N, 3, 3) and p (order + 1, N, 3).
        """
        q = np.ascontiguousarray(q[: order + 1], dtype=float)
        R = np.empty((order + 1, q.shape[1], 3, 3))
        p = np.empty((order + 1, q.shape[1], 3))
        _walk(self.op_kind, self.op_vec, self.op_anchor, self.op_rot, self.op_adr, self.op_ref, q, R, p)
        return R, p


def body_rate(R):
    """Angular rate of the frame relative to w, in the frame itself: vee(R^T dR/dt), (N, 3)."""
    return vee(np.swapaxes(R[0], -1, -2) @ R[1])


@numba.njit(cache=True, inline="always")
def _mm(A, B, out):
    for i in range(3):
        for j in range(3):
            out[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]


@numba.njit(cache=True, inline="always")
def _mm_add(A, B, s, out):
    """out += s * A @ B"""
    for i in range(3):
        for j in range(3):
            out[i, j] += s * (A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j])


@numba.njit(cache=True, inline="always")
def _mv_add(A, x, s, out):
    """out += s * A @ x"""
    for i in range(3):
        out[i] += s * (A[i, 0] * x[0] + A[i, 1] * x[1] + A[i, 2] * x[2])


@numba.njit(cache=True)
def _walk(kind, vec, anchor, rot, adr, ref, q, R_out, p_out):
    """Jet forward kinematics for every time point (see module docstring)."""
    order = q.shape[0] - 1
    n = q.shape[1]
    R = np.zeros((3, 3, 3))
    Rn = np.zeros((3, 3, 3))
    p = np.zeros((3, 3))
    Q = np.zeros((3, 3, 3))
    K = np.zeros((3, 3))
    KK = np.zeros((3, 3))
    tmp = np.zeros((3, 3))
    for t in range(n):
        R[:] = 0.0
        p[:] = 0.0
        for i in range(3):
            R[0, i, i] = 1.0
        for o in range(kind.shape[0]):
            if kind[o] == _FIXED:
                for k in range(order + 1):
                    _mv_add(R[k], vec[o], 1.0, p[k])
                    _mm(R[k], rot[o], Rn[k])
                R, Rn = Rn, R
            elif kind[o] == _SLIDE:
                x0, x1, x2 = q[0, t, adr[o]] - ref[o], 0.0, 0.0
                if order >= 1:
                    x1 = q[1, t, adr[o]]
                if order >= 2:
                    x2 = q[2, t, adr[o]]
                _mv_add(R[0], vec[o], x0, p[0])
                if order >= 1:
                    _mv_add(R[1], vec[o], x0, p[1])
                    _mv_add(R[0], vec[o], x1, p[1])
                if order >= 2:
                    _mv_add(R[2], vec[o], x0, p[2])
                    _mv_add(R[1], vec[o], 2.0 * x1, p[2])
                    _mv_add(R[0], vec[o], x2, p[2])
            else:
                u = vec[o]
                c = anchor[o]
                th = q[0, t, adr[o]] - ref[o]
                x1, x2 = 0.0, 0.0
                if order >= 1:
                    x1 = q[1, t, adr[o]]
                if order >= 2:
                    x2 = q[2, t, adr[o]]
                K[0, 0], K[0, 1], K[0, 2] = 0.0, -u[2], u[1]
                K[1, 0], K[1, 1], K[1, 2] = u[2], 0.0, -u[0]
                K[2, 0], K[2, 1], K[2, 2] = -u[1], u[0], 0.0
                _mm(K, K, KK)
                sn, cs = np.sin(th), 1.0 - np.cos(th)
                for i in range(3):
                    for j in range(3):
                        Q[0, i, j] = (1.0 if i == j else 0.0) + sn * K[i, j] + cs * KK[i, j]
                if order >= 1:
                    Q[1] = 0.0
                    _mm_add(Q[0], K, x1, Q[1])
                if order >= 2:
                    for i in range(3):
                        for j in range(3):
                            tmp[i, j] = KK[i, j] * x1 * x1 + K[i, j] * x2
                    _mm(Q[0], tmp, Q[2])
                # anchor a = p + R c (jets), then R <- R Q (Leibniz), then p = a - R c
                for k in range(order + 1):
                    _mv_add(R[k], c, 1.0, p[k])
                _mm(R[0], Q[0], Rn[0])
                if order >= 1:
                    _mm(R[1], Q[0], Rn[1])
                    _mm_add(R[0], Q[1], 1.0, Rn[1])
                if order >= 2:
                    _mm(R[2], Q[0], Rn[2])
                    _mm_add(R[1], Q[1], 2.0, Rn[2])
                    _mm_add(R[0], Q[2], 1.0, Rn[2])
                R, Rn = Rn, R
                for k in range(order + 1):
                    _mv_add(R[k], c, -1.0, p[k])
        for k in range(order + 1):
            for i in range(3):
                p_out[k, t, i] = p[k, i]
                for j in range(3):
                    R_out[k, t, i, j] = R[k, i, j]
