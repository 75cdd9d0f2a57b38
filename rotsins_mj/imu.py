"""Truth and ideal IMU increments from the MuJoCo knots, on the rotating Earth.

The true motion is defined as the C2 cubic spline through MuJoCo's joint positions at every
physics knot (MuJoCo's own motion between knots is piecewise-constant-velocity, which no IMU
could see; the spline differs from it by the integrator's O(dt^2) error only). The sensor site's
pose, velocity and acceleration along it come from :mod:`kinematics`; the truth attitude and
position at the knots are exactly MuJoCo's poses.

Ideal increments over each IMU interval, in the s-frame (the site frame), as an integrating RLG
IMU outputs them (Gauss-Legendre, 2 nodes per physics step):
    dtheta = int w_is^s dt,   w_is^s = C_sw (w_ie^w) + w_ws^s
    dvel   = int f^s dt,      f^s    = C_sw (a_w + 2 w_ie^w x v_w - g_w(p_w))
with w the Earth-fixed world (ENU at the scenario's origin), w_ie^w the Earth rate in it, a_w and
v_w the site's acceleration and velocity relative to the Earth, and g_w WGS-84 normal gravity at
the site's position, the same model the navigation uses, taken to first order about the origin
(earth.LocalTangent.gravity_linear: off by 7e-13 |p|^2 m/s^2, under 1e-8 m/s^2 within
MAX_EXCURSION of it).

Two Gauss-Legendre nodes integrate a cubic exactly: the parts of the integrands that are linear
in the joint rates and accelerations (the spline's quadratics and lines) are integrated without
error, and what is left comes from products of the mount's micro-radians with the swing's slow
rates (the closure in the README is the measurement). The per-node work (spline, kinematics,
Earth terms, sum) is one compiled kernel that allocates nothing.

Streaming: the spline of each chunk is fitted over the chunk's knots plus MARGIN knots on each
side; the influence of a cubic spline's end conditions decays by (2 - sqrt 3) ~ 0.27 per knot, so
a margin of 64 makes windowed and global splines agree to rounding.
"""

import numba
import numpy as np

from . import spline
from .earth import LocalTangent, ecef_to_lla, enu_axes
from .kinematics import Chain, motion
from .rotations import quat_of_dcm
from .stream import IdealChunk, Increments, Truth
from .userror import UserError

MARGIN = 64
MAX_EXCURSION = 100.0                                     # m from the world origin (gravity model)
_GL_X = np.array([-1.0, 1.0]) / np.sqrt(3.0)              # Gauss-Legendre nodes on [-1, 1], weights 1


class IdealImu:
    """Turns a stream of KnotBlocks into IdealChunks of ``chunk`` IMU intervals.

    The first chunk's truth also carries epoch 0 (its ``truth.i0`` is 0; later chunks' truth
    starts at the epoch after their first interval).
    """

    def __init__(self, scenario, rig, chunk=2000):
        self.sc = scenario
        self.rig = rig
        self.chunk = int(chunk)
        self.dt = 1.0 / scenario.physics_rate
        self.sub = scenario.substeps
        self.earth = LocalTangent(scenario.latitude, scenario.longitude, scenario.height)
        self.g0, self.G = self.earth.gravity_linear()
        m = rig.model
        self.imu_chain = Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu)
        self.vehicle_chain = Chain(m, rig.body_vehicle)

    def run(self, blocks, start=0, stop=None):
        """Consume KnotBlocks (covering knots start * substeps - MARGIN .. stop * substeps + MARGIN)
        and yield the IdealChunks of IMU epochs ``start`` .. ``stop`` (default the run's end)."""
        n_total, sub, M = self.sc.n_epochs if stop is None else stop, self.sub, MARGIN
        qpos, drive, k0 = None, None, None
        i = start
        for blk in blocks:
            if qpos is None:
                qpos, drive, k0 = blk.qpos, blk.drive, blk.k0
            else:
                qpos, drive = np.concatenate([qpos, blk.qpos]), np.concatenate([drive, blk.drive])
            while i < n_total:
                n = min(self.chunk, n_total - i)
                lo, hi = i * sub - M, (i + n) * sub + M
                if k0 + len(qpos) - 1 < hi:
                    break
                yield self._chunk(i, n, qpos[lo - k0: hi - k0 + 1], drive[lo - k0: hi - k0 + 1])
                i += n
                keep = i * sub - M
                qpos, drive, k0 = qpos[keep - k0:], drive[keep - k0:], keep
        if i < n_total:
            raise RuntimeError(f"knot stream ended at epoch {i} of {n_total}")

    def _chunk(self, i0, n, y, drive):
        """IdealChunk of intervals i0 .. i0 + n - 1 from the knots y (joint positions) and the
        drive's perturbation on them, MARGIN knots either side."""
        sub, dt, M = self.sub, self.dt, MARGIN
        m = spline.second_derivatives(y, dt)
        dtheta, dvel = np.empty((n, 3)), np.empty((n, 3))
        excursion = _increments(y, m, dt, M, sub, 0.5 * dt * (1.0 + _GL_X), *self.imu_chain.table,
                                self.earth.omega_ie_w, self.g0, self.G, dtheta, dvel)
        if excursion > MAX_EXCURSION:
            raise UserError(f"{self.rig.path}: the IMU site is {excursion:.0f} m from the world origin, "
                            f"beyond the {MAX_EXCURSION:g} m the ideal IMU's gravity model allows")
        first = 0 if i0 == 0 else 1                          # epoch 0 travels with chunk 0
        knots = M + np.arange(first, n + 1) * sub
        truth = self._truth(i0 + first, y, m, knots, drive[knots])
        return IdealChunk(Increments(i0, dtheta, dvel), truth)

    def _truth(self, i0, y, m, knots, drive):
        n = len(knots)
        q_ns, q_nb, vel, lla = np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3))
        _knot_truth(y, m, self.dt, knots, *self.imu_chain.table, *self.vehicle_chain.table,
                    self.earth.r0, self.earth.C_ew, q_ns, q_nb, vel, lla)
        qk = y[knots]
        return Truth(i0=i0, q_ns=q_ns, q_nb=q_nb, vel_enu=vel, lla=lla,
                     turntable_angle=qk[:, self.rig.qadr_turntable].copy(), mount=self._mount(qk), drive=drive)

    def _mount(self, qpos):
        if len(self.rig.qadr_mount) == 0:                    # rigid mount
            return np.zeros((len(qpos), 6))
        return qpos[:, self.rig.qadr_mount].copy()


@numba.njit(cache=True)
def _increments(y, m, dt, k0, sub, nodes, kind, vec, rot, adr, ref, axis, w_ie, g0, G, dtheta, dvel):
    """dtheta, dvel (n, 3) over IMU intervals of ``sub`` steps from knot k0 of the spline (y, m),
    Gauss-Legendre ``nodes`` (offsets in s, equal weights) in each step; see the module
    docstring. Returns the largest distance (m) of the site from the origin at the nodes."""
    nq = y.shape[1]
    q, qd, qdd = np.empty(nq), np.empty(nq), np.empty(nq)
    R = np.empty((3, 3))
    st = np.empty(15)                            # p, v, a, w, al
    weight = dt / nodes.shape[0]
    W0, W1, W2 = w_ie[0], w_ie[1], w_ie[2]
    far = 0.0
    for i in range(dtheta.shape[0]):
        th0 = th1 = th2 = dv0 = dv1 = dv2 = 0.0
        for s in range(sub):
            k = k0 + i * sub + s
            for j in range(nodes.shape[0]):
                spline.evaluate(y, m, dt, k, nodes[j], q, qd, qdd)
                motion(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, st)
                p0, p1, p2, v0, v1, v2, a0, a1, a2, w0, w1, w2 = st[0], st[1], st[2], st[3], st[4], st[5], \
                    st[6], st[7], st[8], st[9], st[10], st[11]
                far = max(far, p0 * p0 + p1 * p1 + p2 * p2)
                # w_is = w + w_ie and f = a + 2 w_ie x v - (g0 + G p), in w; then into s by R^T
                o0, o1, o2 = w0 + W0, w1 + W1, w2 + W2
                f0 = a0 + 2.0 * (W1 * v2 - W2 * v1) - g0[0] - (G[0, 0] * p0 + G[0, 1] * p1 + G[0, 2] * p2)
                f1 = a1 + 2.0 * (W2 * v0 - W0 * v2) - g0[1] - (G[1, 0] * p0 + G[1, 1] * p1 + G[1, 2] * p2)
                f2 = a2 + 2.0 * (W0 * v1 - W1 * v0) - g0[2] - (G[2, 0] * p0 + G[2, 1] * p1 + G[2, 2] * p2)
                th0 += R[0, 0] * o0 + R[1, 0] * o1 + R[2, 0] * o2
                th1 += R[0, 1] * o0 + R[1, 1] * o1 + R[2, 1] * o2
                th2 += R[0, 2] * o0 + R[1, 2] * o1 + R[2, 2] * o2
                dv0 += R[0, 0] * f0 + R[1, 0] * f1 + R[2, 0] * f2
                dv1 += R[0, 1] * f0 + R[1, 1] * f1 + R[2, 1] * f2
                dv2 += R[0, 2] * f0 + R[1, 2] * f1 + R[2, 2] * f2
        dtheta[i, 0], dtheta[i, 1], dtheta[i, 2] = th0 * weight, th1 * weight, th2 * weight
        dvel[i, 0], dvel[i, 1], dvel[i, 2] = dv0 * weight, dv1 * weight, dv2 * weight
    return np.sqrt(far)


@numba.njit(cache=True)
def _knot_truth(y, m, dt, knots, kind, vec, rot, adr, ref, axis, kind_b, vec_b, rot_b, adr_b, ref_b, axis_b,
                r0, C_ew, q_ns, q_nb, vel, lla):
    """The truth at the given knots of the spline (y, m): attitudes q_ns, q_nb (w-first), ENU
    velocity and geodetic position of the IMU site, with n the local level at the site (the
    Earth functions of rotsins_mj.earth, compiled)."""
    nq = y.shape[1]
    q, qd, qdd = np.empty(nq), np.empty(nq), np.empty(nq)
    st = np.empty(15)
    R, Rb, C_nw, C = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    r = np.empty(3)
    for t in range(knots.shape[0]):
        spline.evaluate(y, m, dt, knots[t], 0.0, q, qd, qdd)
        motion(kind_b, vec_b, rot_b, adr_b, ref_b, axis_b, q, qd, qdd, Rb, st)
        motion(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, st)
        for i in range(3):
            r[i] = r0[i] + C_ew[i, 0] * st[0] + C_ew[i, 1] * st[1] + C_ew[i, 2] * st[2]
        lat, lon, h = ecef_to_lla(r)
        lla[t, 0], lla[t, 1], lla[t, 2] = lat, lon, h
        east, north, up = enu_axes(lat, lon)
        for i, axis_e in enumerate((east, north, up)):       # C_nw = C_ne C_ew
            for j in range(3):
                C_nw[i, j] = axis_e[0] * C_ew[0, j] + axis_e[1] * C_ew[1, j] + axis_e[2] * C_ew[2, j]
        for i in range(3):
            vel[t, i] = C_nw[i, 0] * st[3] + C_nw[i, 1] * st[4] + C_nw[i, 2] * st[5]
        for out, Rx in ((q_ns, R), (q_nb, Rb)):
            for i in range(3):
                for j in range(3):
                    C[i, j] = C_nw[i, 0] * Rx[0, j] + C_nw[i, 1] * Rx[1, j] + C_nw[i, 2] * Rx[2, j]
            out[t, 0], out[t, 1], out[t, 2], out[t, 3] = quat_of_dcm(C)
