"""Truth and ideal IMU increments from the MuJoCo knots, on the rotating Earth.

The true motion is defined as the C2 cubic spline through MuJoCo's joint positions at every
physics knot (MuJoCo's own motion between knots is piecewise-constant-velocity, which no IMU
could see; the spline differs from it by the integrator's O(dt^2) error only). The sensor site's
pose, velocity and acceleration along it come from :mod:`kinematics`; the truth attitude and
position at the knots are exactly MuJoCo's poses.

Ideal increments over each IMU interval, in the s-frame (the site frame), as an integrating RLG
IMU outputs them (Gauss-Legendre, 3 nodes per physics step):
    dtheta = int w_is^s dt,   w_is^s = C_sw (w_ie^w) + w_ws^s
    dvel   = int f^s dt,      f^s    = C_sw (a_w + 2 w_ie^w x v_w - g_w(p_w))
with w the Earth-fixed world (ENU at the scenario's origin), w_ie^w the Earth rate in it, a_w and
v_w the site's acceleration and velocity relative to the Earth, and g_w WGS-84 normal gravity at
the site's position, the same model the navigation uses.

Streaming: the spline of each chunk is fitted over the chunk's knots plus MARGIN knots on each
side; the influence of a cubic spline's end conditions decays by (2 - sqrt 3) ~ 0.27 per knot, so
a margin of 64 makes windowed and global splines agree to rounding.
"""

import numpy as np
from scipy.interpolate import CubicSpline

from .earth import LocalTangent
from .kinematics import Chain, body_rate
from .rotations import dcm_to_quat
from .stream import IdealChunk, Increments, Truth

MARGIN = 64
_GL_X = np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)])     # Gauss-Legendre nodes on [-1, 1]
_GL_W = np.array([5.0, 8.0, 5.0]) / 9.0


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
        m = rig.model
        self.imu_chain = Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu)
        self.vehicle_chain = Chain(m, rig.body_vehicle)

    def run(self, blocks, start=0, stop=None):
        """Consume KnotBlocks (covering knots start * substeps - MARGIN .. stop * substeps + MARGIN)
        and yield the IdealChunks of IMU epochs ``start`` .. ``stop`` (default the run's end)."""
        n_total, sub, M = self.sc.n_epochs if stop is None else stop, self.sub, MARGIN
        buf, buf_k0 = None, None
        i = start
        for blk in blocks:
            cols = np.column_stack([blk.qpos, blk.drive])      # the drive rides along, unsplined
            if buf is None:
                buf, buf_k0 = cols, blk.k0
            else:
                buf = np.concatenate([buf, cols])
            while i < n_total:
                n = min(self.chunk, n_total - i)
                lo, hi = i * sub - M, (i + n) * sub + M
                if buf_k0 + len(buf) - 1 < hi:
                    break
                yield self._chunk(i, n, buf[lo - buf_k0: hi - buf_k0 + 1])
                i += n
                keep = i * sub - M
                buf, buf_k0 = buf[keep - buf_k0:], keep
        if i < n_total:
            raise RuntimeError(f"knot stream ended at epoch {i} of {n_total}")

    def _chunk(self, i0, n, window):
        sub, dt, M = self.sub, self.dt, MARGIN
        drive, window = window[:, -1], window[:, :-1]
        spline = CubicSpline(np.arange(len(window)) * dt, window, axis=0, bc_type="not-a-knot")
        c = spline.c[:, M:M + n * sub]                     # (4, n*sub, nq): the chunk's steps
        u = (0.5 * (1.0 + _GL_X) * dt)[None, :, None]      # node offsets within a step
        c3, c2, c1, c0 = (ci[:, None, :] for ci in c)
        q = np.stack([((c3 * u + c2) * u + c1) * u + c0,
                      (3.0 * c3 * u + 2.0 * c2) * u + c1,
                      6.0 * c3 * u + 2.0 * c2]).reshape(3, -1, window.shape[1])
        R, p = self.imu_chain.pose(q)
        C_sw = np.swapaxes(R[0], -1, -2)
        w_ie = self.earth.omega_ie_w
        omega = body_rate(R) + C_sw @ w_ie
        f = (C_sw @ (p[2] + 2.0 * np.cross(w_ie, p[1]) - self.earth.gravity_w(p[0]))[..., None])[..., 0]
        w = (0.5 * dt * _GL_W)[None, :, None]
        dtheta = (omega.reshape(n, sub, 3, 3) * w[:, None]).sum(axis=(1, 2))
        dvel = (f.reshape(n, sub, 3, 3) * w[:, None]).sum(axis=(1, 2))

        first = 0 if i0 == 0 else 1                          # epoch 0 travels with chunk 0
        knots = M + np.arange(first, n + 1) * sub
        qk = np.stack([window[knots], spline(knots * dt, 1)])
        truth = self._truth(i0 + first, qk, drive[knots])
        return IdealChunk(Increments(i0, dtheta, dvel), truth)

    def _mount(self, qpos):
        if len(self.rig.qadr_mount) == 0:                    # rigid mount
            return np.zeros((len(qpos), 6))
        return qpos[:, self.rig.qadr_mount].copy()

    def _truth(self, i0, qk, drive):
        R, p = self.imu_chain.pose(qk, order=1)
        Rb, _ = self.vehicle_chain.pose(qk[:1], order=0)
        lat, lon, h = self.earth.lla(p[0])
        C_nw = self.earth.C_nw(lat, lon)
        return Truth(
            i0=i0,
            q_ns=dcm_to_quat(C_nw @ R[0]),
            q_nb=dcm_to_quat(C_nw @ Rb[0]),
            vel_enu=(C_nw @ p[1][..., None])[..., 0],
            lla=np.stack([lat, lon, h], axis=-1),
            turntable_angle=qk[0][:, self.rig.qadr_turntable].copy(),
            mount=self._mount(qk[0]),
            drive=drive,
        )
