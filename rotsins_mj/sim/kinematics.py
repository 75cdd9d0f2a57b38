"""Forward kinematics of the model's joint chain with velocities and accelerations.

MuJoCo's own ``mj_kinematics`` gives poses only. The ideal IMU needs the angular rate and the
linear acceleration of the sensor site along a smooth trajectory (q, dq/dt, d2q/dt2), so this
module walks the same chain (body offsets, then each joint in the body's order, exactly as
``mj_kinematics`` does) with the classical outward recursion of rigid-body velocities and
accelerations (Featherstone 2008, ch. 3), all in the world frame:

    fixed offset d = R o:   p += d,   v += w x d,   a += al x d + w x (w x d),   R <- R R_o
    slide along e = R u:    p += e x, v += w x (e x) + e x',
                            a += al x (e x) + w x (w x (e x)) + 2 w x (e x') + e x''
    hinge about e = R u:    R <- Rot(e, theta) R,  al += e theta'' + w x (e theta'),  w += e theta'

Frames: w = MuJoCo world. The state of a frame x is R = R_wx (3, 3), p (m), v (m/s), a (m/s^2)
of its origin, and w (rad/s), al (rad/s^2) its angular velocity and acceleration, all in w.
A hinge's anchor c becomes offsets c and -c around it, and consecutive fixed offsets are merged,
so the compiled op table holds four kinds of op (an offset with or without a rotation, a hinge, a
slide, three slides along the body's x, y, z as one translation) and a mark: where an inner
body's frame is complete, its rotation is kept on the way out (the vehicle's attitude on the
IMU's walk).
"""

import mujoco
import numba
import numpy as np

from ..rotations import quat_to_dcm, sincos

FIXED, HINGE, SLIDE, OFFSET, MARK, TRANSLATE = 0, 1, 2, 3, 4, 5   # OFFSET: without rotation; MARK: keep R
# here; TRANSLATE: three slides along the frame's own x, y, z (a shock mount), as one op


class Chain:
    """The path of bodies from the world to ``body`` (and optionally a site on it), as an op table;
    ``mark``, a body on the path, has its rotation R_w,mark kept by the walk (see :func:`motion`).

    Only hinge and slide joints are supported (the swing table, mount and turntable are made of
    them): every joint coordinate is a scalar, so the chain is driven by qpos and its derivatives
    directly. Arrays: ``kind`` (n_ops,), ``vec`` (n_ops, 3) offset (m) or joint axis, ``rot``
    (n_ops, 3, 3) the fixed rotation of an offset, ``adr`` the joint's qpos address, ``ref``
    its qpos0 (the angle or length at which the body sits at its MJCF pose), and ``axis`` 0, 1, 2
    for a joint along that body axis (the common case, taken by a shorter path) or -1.
    """

    def __init__(self, model, body, site=None, mark=None):
        path = []
        b = body
        while b != 0:
            path.append(b)
            b = model.body_parentid[b]
        ops = []
        for b in reversed(path):
            ops.append((FIXED, model.body_pos[b], quat_to_dcm(model.body_quat[b]), 0, 0.0))
            for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b]):
                jt = int(model.jnt_type[j])
                kind = {int(mujoco.mjtJoint.mjJNT_HINGE): HINGE, int(mujoco.mjtJoint.mjJNT_SLIDE): SLIDE}.get(jt)
                if kind is None:
                    raise ValueError(f"joint {model.joint(j).name!r}: only hinge and slide joints are supported")
                adr = int(model.jnt_qposadr[j])
                joint = (kind, model.jnt_axis[j], np.eye(3), adr, float(model.qpos0[adr]))
                anchor = model.jnt_pos[j] if kind == HINGE else np.zeros(3)
                ops += [(FIXED, anchor, np.eye(3), 0, 0.0), joint, (FIXED, -anchor, np.eye(3), 0, 0.0)]
            if b == mark:
                ops.append((MARK, np.zeros(3), np.eye(3), 0, 0.0))
        if mark is not None and not any(o[0] == MARK for o in ops):
            raise ValueError(f"body {model.body(mark).name!r} is not on the path to {model.body(body).name!r}")
        if site is not None:
            ops.append((FIXED, model.site_pos[site], quat_to_dcm(model.site_quat[site]), 0, 0.0))
        ops = _merged(ops)
        self.kind = np.array([o[0] for o in ops], dtype=np.int64)
        self.vec = np.array([o[1] for o in ops], dtype=float)
        self.rot = np.array([o[2] for o in ops], dtype=float)
        self.adr = np.array([o[3] for o in ops], dtype=np.int64)
        self.ref = np.array([o[4] for o in ops], dtype=float)
        self.axis = np.array([_coordinate_axis(o[1]) if o[0] in (HINGE, SLIDE) else -1 for o in ops], dtype=np.int64)

    @property
    def table(self):
        """The op table as the tuple the compiled kernels take."""
        return self.kind, self.vec, self.rot, self.adr, self.ref, self.axis

    def motion(self, q, qd=None, qdd=None):
        """State of the chain's end frame for joint positions q (N, nq), velocities qd and
        accelerations qdd (default zero): R (N, 3, 3), p, v, a, w, al (N, 3), in the world frame,
        and the marked body's rotation R_w,mark (N, 3, 3) (the identity without a mark)."""
        q = np.ascontiguousarray(q, dtype=float)
        qd = np.zeros_like(q) if qd is None else np.ascontiguousarray(qd, dtype=float)
        qdd = np.zeros_like(q) if qdd is None else np.ascontiguousarray(qdd, dtype=float)
        n = len(q)
        R, R_mark = np.empty((n, 3, 3)), np.tile(np.eye(3), (n, 1, 1))
        out = np.empty((n, 15))
        _motion_many(*self.table, q, qd, qdd, R, out, R_mark)
        return (R, *np.moveaxis(out.reshape(n, 5, 3), 1, 0), R_mark)


def _coordinate_axis(u):
    """k if the unit vector u is the k-th coordinate axis exactly, else -1."""
    hits = np.flatnonzero(u == 1.0)
    return int(hits[0]) if len(hits) == 1 and np.count_nonzero(u) == 1 else -1


def _merged(ops):
    """Merge runs of fixed offsets into one (R_1 R_2, o_1 + R_1 o_2); drop identity ones; three
    slides along x, y, z of one frame (consecutive coordinates) become a TRANSLATE whose vec holds
    their reference lengths."""
    merged = []
    for op in ops:
        if op[0] == FIXED and merged and merged[-1][0] == FIXED:
            _, o1, R1, _, _ = merged[-1]
            merged[-1] = (FIXED, o1 + R1 @ op[1], R1 @ op[2], 0, 0.0)
        else:
            merged.append(op)
    table = []
    for op in merged:
        if op[0] == FIXED and np.array_equal(op[2], np.eye(3)):
            if not op[1].any():
                continue
            op = (OFFSET,) + op[1:]
        table.append(op)
        xyz = table[-3:]
        if len(xyz) == 3 and all(o[0] == SLIDE and np.array_equal(o[1], e) and o[3] == xyz[0][3] + i
                                 for i, (o, e) in enumerate(zip(xyz, np.eye(3)))):
            table[-3:] = [(TRANSLATE, np.array([o[4] for o in xyz]), np.eye(3), xyz[0][3], 0.0)]
    return table


@numba.njit(cache=True, inline="always")
def _carry(d0, d1, d2, w0, w1, w2, l0, l1, l2, p0, p1, p2, v0, v1, v2, a0, a1, a2):
    """Move the origin by d (world) on the same rigid frame: p + d, v + w x d,
    a + al x d + w x (w x d), with w x (w x d) = w (w . d) - d |w|^2."""
    wd = w0 * d0 + w1 * d1 + w2 * d2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    return (p0 + d0, p1 + d1, p2 + d2,
            v0 + w1 * d2 - w2 * d1, v1 + w2 * d0 - w0 * d2, v2 + w0 * d1 - w1 * d0,
            a0 + l1 * d2 - l2 * d1 + w0 * wd - d0 * ww,
            a1 + l2 * d0 - l0 * d2 + w1 * wd - d1 * ww,
            a2 + l0 * d1 - l1 * d0 + w2 * wd - d2 * ww)


@numba.njit(cache=True, inline="always")
def _turn(e0, e1, e2, s, c, r0, r1, r2):
    """Rodrigues: the vector r turned by the angle with sine s and cosine c about the unit axis e."""
    k = (e0 * r0 + e1 * r1 + e2 * r2) * (1.0 - c)
    return (r0 * c + (e1 * r2 - e2 * r1) * s + e0 * k,
            r1 * c + (e2 * r0 - e0 * r2) * s + e1 * k,
            r2 * c + (e0 * r1 - e1 * r0) * s + e2 * k)


@numba.njit(cache=True, inline="always")
def _pair(s, c, a0, a1, a2, b0, b1, b2):
    """Two columns (a, b) of R turned about the third, body axis: a c + b s, b c - a s."""
    return a0 * c + b0 * s, a1 * c + b1 * s, a2 * c + b2 * s, b0 * c - a0 * s, b1 * c - a1 * s, b2 * c - a2 * s


@numba.njit(cache=True, inline="always")
def motion(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, out, R_mark):
    """End-frame state for one time point (see module docstring): R (3, 3) = R_wx, and out (15,)
    = p, v, a, w, al; R_mark (3, 3) gets the rotation at the table's MARK, if it has one. Scalar
    code: nothing is allocated or aliased per op."""
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    p0 = p1 = p2 = v0 = v1 = v2 = a0 = a1 = a2 = w0 = w1 = w2 = l0 = l1 = l2 = 0.0
    for o in range(kind.shape[0]):
        op = kind[o]
        if op == MARK:
            R_mark[0, 0], R_mark[0, 1], R_mark[0, 2], R_mark[1, 0], R_mark[1, 1], R_mark[1, 2] = (
                R00, R01, R02, R10, R11, R12)
            R_mark[2, 0], R_mark[2, 1], R_mark[2, 2] = R20, R21, R22
            continue
        if op == TRANSLATE:                            # d = R x, and its rates R x', R x''
            j = adr[o]
            s0, s1, s2 = q[j] - vec[o, 0], q[j + 1] - vec[o, 1], q[j + 2] - vec[o, 2]
            d0, d1, d2 = R00 * s0 + R01 * s1 + R02 * s2, R10 * s0 + R11 * s1 + R12 * s2, R20 * s0 + R21 * s1 + R22 * s2
            s0, s1, s2 = qd[j], qd[j + 1], qd[j + 2]
            u0, u1, u2 = R00 * s0 + R01 * s1 + R02 * s2, R10 * s0 + R11 * s1 + R12 * s2, R20 * s0 + R21 * s1 + R22 * s2
            s0, s1, s2 = qdd[j], qdd[j + 1], qdd[j + 2]
            f0, f1, f2 = R00 * s0 + R01 * s1 + R02 * s2, R10 * s0 + R11 * s1 + R12 * s2, R20 * s0 + R21 * s1 + R22 * s2
            p0, p1, p2, v0, v1, v2, a0, a1, a2 = _carry(d0, d1, d2, w0, w1, w2, l0, l1, l2,
                                                        p0, p1, p2, v0, v1, v2, a0, a1, a2)
            v0, v1, v2 = v0 + u0, v1 + u1, v2 + u2
            a0 += 2.0 * (w1 * u2 - w2 * u1) + f0
            a1 += 2.0 * (w2 * u0 - w0 * u2) + f1
            a2 += 2.0 * (w0 * u1 - w1 * u0) + f2
            continue
        ax = axis[o]
        if ax == 0:                                    # e = R u: the offset or the axis in w
            e0, e1, e2 = R00, R10, R20
        elif ax == 1:
            e0, e1, e2 = R01, R11, R21
        elif ax == 2:
            e0, e1, e2 = R02, R12, R22
        else:
            u0, u1, u2 = vec[o, 0], vec[o, 1], vec[o, 2]
            e0 = R00 * u0 + R01 * u1 + R02 * u2
            e1 = R10 * u0 + R11 * u1 + R12 * u2
            e2 = R20 * u0 + R21 * u1 + R22 * u2
        if op == OFFSET or op == FIXED:
            p0, p1, p2, v0, v1, v2, a0, a1, a2 = _carry(e0, e1, e2, w0, w1, w2, l0, l1, l2,
                                                        p0, p1, p2, v0, v1, v2, a0, a1, a2)
            if op == FIXED:
                F = rot[o]
                R00, R01, R02 = (R00 * F[0, 0] + R01 * F[1, 0] + R02 * F[2, 0], R00 * F[0, 1] + R01 * F[1, 1] + R02 * F[2, 1],
                                 R00 * F[0, 2] + R01 * F[1, 2] + R02 * F[2, 2])
                R10, R11, R12 = (R10 * F[0, 0] + R11 * F[1, 0] + R12 * F[2, 0], R10 * F[0, 1] + R11 * F[1, 1] + R12 * F[2, 1],
                                 R10 * F[0, 2] + R11 * F[1, 2] + R12 * F[2, 2])
                R20, R21, R22 = (R20 * F[0, 0] + R21 * F[1, 0] + R22 * F[2, 0], R20 * F[0, 1] + R21 * F[1, 1] + R22 * F[2, 1],
                                 R20 * F[0, 2] + R21 * F[1, 2] + R22 * F[2, 2])
            continue
        x = q[adr[o]] - ref[o]
        x1, x2 = qd[adr[o]], qdd[adr[o]]
        if op == SLIDE:
            p0, p1, p2, v0, v1, v2, a0, a1, a2 = _carry(e0 * x, e1 * x, e2 * x, w0, w1, w2, l0, l1, l2,
                                                        p0, p1, p2, v0, v1, v2, a0, a1, a2)
            v0, v1, v2 = v0 + e0 * x1, v1 + e1 * x1, v2 + e2 * x1
            a0 += 2.0 * x1 * (w1 * e2 - w2 * e1) + e0 * x2
            a1 += 2.0 * x1 * (w2 * e0 - w0 * e2) + e1 * x2
            a2 += 2.0 * x1 * (w0 * e1 - w1 * e0) + e2 * x2
            continue
        s, c = sincos(x)                              # hinge: R <- R Rot(u, x) = Rot(e, x) R
        if ax == 0:
            R01, R11, R21, R02, R12, R22 = _pair(s, c, R01, R11, R21, R02, R12, R22)
        elif ax == 1:
            R02, R12, R22, R00, R10, R20 = _pair(s, c, R02, R12, R22, R00, R10, R20)
        elif ax == 2:
            R00, R10, R20, R01, R11, R21 = _pair(s, c, R00, R10, R20, R01, R11, R21)
        else:
            R00, R10, R20 = _turn(e0, e1, e2, s, c, R00, R10, R20)
            R01, R11, R21 = _turn(e0, e1, e2, s, c, R01, R11, R21)
            R02, R12, R22 = _turn(e0, e1, e2, s, c, R02, R12, R22)
        l0 += x1 * (w1 * e2 - w2 * e1) + e0 * x2
        l1 += x1 * (w2 * e0 - w0 * e2) + e1 * x2
        l2 += x1 * (w0 * e1 - w1 * e0) + e2 * x2
        w0, w1, w2 = w0 + e0 * x1, w1 + e1 * x1, w2 + e2 * x1
    R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0], R[2, 1], R[2, 2] = (
        R00, R01, R02, R10, R11, R12, R20, R21, R22)
    out[0], out[1], out[2], out[3], out[4], out[5], out[6], out[7] = p0, p1, p2, v0, v1, v2, a0, a1
    out[8], out[9], out[10], out[11], out[12], out[13], out[14] = a2, w0, w1, w2, l0, l1, l2


@numba.njit(cache=True, nogil=True)
def _motion_many(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, out, R_mark):
    for t in range(q.shape[0]):
        motion(kind, vec, rot, adr, ref, axis, q[t], qd[t], qdd[t], R[t], out[t], R_mark[t])
