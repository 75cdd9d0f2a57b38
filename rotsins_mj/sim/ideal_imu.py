"""Truth and ideal IMU increments from the MuJoCo knots, on the rotating Earth, on a still or a
moving base.

The true motion is defined as the C2 cubic spline through MuJoCo's joint positions at every
physics knot (MuJoCo's own motion between knots is piecewise-constant-velocity, which no IMU
could see; the spline differs from it by the integrator's O(dt^2) error only). The sensor site's
pose, velocity and acceleration along it come from :mod:`kinematics`, in MuJoCo's world, which
is the deck frame d of the ship (sim.route: its origin at the path point, z up along the
ellipsoid's normal, y along the heading psi, x starboard). The deck moves along the route's path,
whose motion (route.deck_motion, exact for the path's spline) the truth composes with MuJoCo's:
the deck's inertial rate w_id^d = C_dn (w_ie^n + w_en^n) + (0, 0, -psi'), its derivative al_id^d
and the path point's specific force f0^d = C_dn (dv_n/dt + (2 w_ie^n + w_en^n) x v_n - g_n(lat, h))
(the navigation equation, exact; g_n WGS-84 normal gravity, the same model the navigation uses).
The still base is the route that stays at the [site] with psi = 0: d is ENU there, w_id the Earth
rate, al_id = 0, f0 = (0, 0, g), and what follows is the still base's formula (its bytes changed
from that formula's at rounding only: 6e-17 m/s in dvel, 2e-16 rad and 4e-9 m in the position).

Ideal increments over each IMU interval, in the s-frame (the site frame), as an integrating RLG
IMU outputs them:
    dtheta = int w_is^s dt,   w_is^s = C_sd w_id^d + w_ds^s
    dvel   = int f^s dt,      f^s    = C_sd (f0 + a + 2 w_id x v + al_id x p + w_id x (w_id x p)
                                             - Gamma p - dg)
with p, v, a the site's position, velocity and acceleration in d (MuJoCo's), Gamma the gradient
of gravitation at the path point (normal gravity's, earth.LocalTangent.gravity_linear, plus
[w_ie x]^2: gravitation_gradient, in n once per chunk, the path's change of latitude over a chunk
changing it by 2e-5 of itself, 3e-10 m/s^2 at 6 m; turned into d by psi per step), linear in p
(the second order 7e-13 |p|^2 m/s^2, under 1e-8 m/s^2 within MAX_EXCURSION of the deck's origin),
and dg the truth's disturbance of gravity (sim.gravity_disturbance; the navigation keeps normal
gravity), evaluated at the path point's position and distance sailed at the epochs (the still
base: the site's, at distance 0, constant), per interval the mean of the values at its two end
epochs, which the truth records (Truth.gravity_disturbance); ENU at the path point, turned into
d by psi per step (n at the site differs by |p| / R, under 2e-5 rad within MAX_EXCURSION).
With w_id constant, al_id = 0 and f0 = -g0 this is the Earth-fixed world's f = a + 2 w_ie x v -
g0 - G p. The truth at the knots: the site's ECEF position r_e = r_e0 + C_ed p exactly (the
local level at the site differs from the path point's by |p| / R, 0.2 arcsec at 6 m), its
geodetic position by earth.geodetic_of, its ENU velocity from v_e = v_e0 + C_ed (v + w_ed x p),
and q_ns, q_nb with n the local level at the site.

The accelerometers are not at the site. Accelerometer i sits at r_i (row i of the true lever arms
(3, 3), m, fixed in s: the drawing's sim.model.Rig.lever_arms plus the unit's deviation,
sensors.unit), and its output dvel[:, i] is the i-th s-component of the specific force there. The
block is rigid: its point r_i is at p + C_ds r_i, so relative to inertial space (d turning at
w_id, the site's own rate w_is^s) its acceleration is the site's plus C_ds (dw/dt x r_i +
w x (w x r_i)), w = w_is^s and dw/dt its derivative taken in s (which is also the inertial
derivative resolved in s: d/dt (C_is w) = C_is (w x w + dw/dt)); gravitation there is the site's
plus Gamma C_ds r_i, Gamma = G + [w_ie x]^2 the gradient of gravitation (normal gravity's G
less the centrifugal part of it, g = gravitation - w_ie x (w_ie x p)). So

    f_i^s = f^s + dw/dt x r_i + w x (w x r_i) - C_sd Gamma C_ds r_i
    dw/dt = C_sd (al_ds + al_id - w_ds^d x w_id^d)     (as the end correction below; al_ds = d/dt w_ds^d)

the deck's rate inside (relative to the deck its terms are the Coriolis 2 w_id x (w_ds x r_i)
and the tangential (w_id x w_ds) x r_i of the turning rate, 2e-7 m/s^2 at 6 deg/s and 3 cm; its own
w_ie^2 r, 2e-10 m/s^2, cancels against Gamma's: kept, the model is the rigid block's). The component i is taken per accelerometer:
(a x r)_i by the cross product, (w x (w x r))_i = w_i (w . r) - r_i |w|^2. A model without the
accelerometer sites has r_i = 0: the site's own force, to the bit.

Quadrature: the midpoint rule on every physics step h, with the Euler-Maclaurin end correction
over each IMU interval [a, b]:
    int_a^b f dt = h sum_k f(t_k + h/2) + h^2/24 (f'(b) - f'(a)) + O(h^4)
The rate w_is^s is C1 along the spline (it holds the joint rates), so its h^2 terms telescope to
the interval's ends, where its derivative C_sd (al_ds + al_id - w_ds x w_id) comes from the
truth's own walk at the epoch knots (al_id from the path's second derivatives, continuous):
dtheta is exact to O(h^4). The specific force holds the joint
accelerations, whose derivative (the spline's third) jumps at every knot, so dvel keeps the
midpoint's h^2 error; it does not accumulate (on the spline's linear parts the midpoint is exact;
what is left are products of the slow rotation with the jerk, whose sum telescopes). docs/validation.md
gives both against a reference of 2-node Gauss-Legendre on each quarter step. One compiled
kernel per chunk walks the chain once per step and once per epoch; the epoch's walk also gives
the truth (the vehicle's attitude is kept at the walk's mark).

Streaming: the spline of each chunk is fitted over the chunk's knots plus MARGIN knots on each
side; the influence of a cubic spline's end conditions decays by (2 - sqrt 3) ~ 0.27 per knot, so
a margin of 64 makes windowed and global splines agree to rounding.
"""

import functools
import math

import numba
import numpy as np

from . import spline
from .. import earth
from ..earth import LocalTangent, enu_axes_of, omega_ie_n
from .kinematics import Chain, motion
from .route import Track, deck_motion
from ..rotations import quat_of_dcm
from ..chunks import IdealChunk, Increments, Truth
from ..refusal import UserError
from .gravity_disturbance import GravityField

MARGIN = 64
MAX_EXCURSION = 100.0                                     # m from the deck's origin (gravity model)


class IdealImu:
    """Turns a stream of KnotBlocks into IdealChunks of ``chunk`` IMU intervals.

    The first chunk's truth also carries epoch 0 (its ``truth.i0`` is 0; later chunks' truth
    starts at the epoch after their first interval).
    """

    def __init__(self, scenario, rig, chunk=2000, lever_arms=None, seed=0):
        """``lever_arms`` (3, 3) m: the accelerometers' true positions from the site, in s
        (default the unit's: the drawing's rig.lever_arms plus scenario.unit.lever_deviation, so
        that every segment of a run simulates the one unit). ``seed``: the run's, from which the
        scenario's gravity disturbance is drawn (sim.gravity_disturbance)."""
        arms = rig.lever_arms + scenario.unit.lever_deviation if lever_arms is None else lever_arms
        self.arms = np.ascontiguousarray(arms, float).reshape(3, 3)
        self.sc = scenario
        self.rig = rig
        self.chunk = int(chunk)
        self.dt = 1.0 / scenario.physics_rate
        self.sub = scenario.substeps
        self.track = track_of(scenario)
        self.gravity = GravityField(scenario.gravity, seed)
        m = rig.model
        self.chain = Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu, mark=rig.body_vehicle)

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
        drive's perturbation (knots, k) on them, MARGIN knots either side."""
        sub, dt, M = self.sub, self.dt, MARGIN
        m = spline.second_derivatives(y, dt)
        dtheta, dvel = np.empty((n, 3)), np.empty((n, 3))
        q_ns, q_nb, vel, lla = np.empty((n + 1, 4)), np.empty((n + 1, 4)), np.empty((n + 1, 3)), np.empty((n + 1, 3))
        k = i0 * sub
        mid = deck_motion(self.track, (k + np.arange(n * sub) + 0.5) * dt).table
        t_knots = (k + np.arange(n + 1) * sub) * dt
        at_knots = deck_motion(self.track, t_knots)
        Gamma = gravitation_gradient(float(at_knots.lat[n // 2]), self.track.height)
        dg_n = self._disturbance(t_knots, at_knots)
        dg = 0.5 * (dg_n[:-1] + dg_n[1:])            # per interval, ENU at the path point
        excursion = _kernel(y, m, dt, M, sub, *self.chain.table, mid, at_knots.table, self.track.height, Gamma, self.arms, dg,
                            dtheta, dvel, q_ns, q_nb, vel, lla)
        if excursion > MAX_EXCURSION:
            raise UserError(f"{self.rig.path}: the IMU site is {excursion:.0f} m from the world origin, "
                            f"beyond the {MAX_EXCURSION:g} m the ideal IMU's gravity model allows")
        first = 0 if i0 == 0 else 1                          # epoch 0 travels with chunk 0
        knots = M + np.arange(first, n + 1) * sub
        qk = y[knots]
        truth = Truth(i0=i0 + first, q_ns=q_ns[first:], q_nb=q_nb[first:], vel_enu=vel[first:], lla=lla[first:],
                      turntable_angle=qk[:, self.rig.qadr_turntable], mount=self._mount(qk),
                      drive=drive[knots], axes=self.rig.turntable_axes, gravity_disturbance=dg_n[first:])
        return IdealChunk(Increments(i0, dtheta, dvel), truth)

    def _disturbance(self, t, deck):
        """The gravity disturbance delta_g^n (n + 1, 3) m/s^2 ENU at a chunk's epochs t (s), at the
        path point (deck, route.DeckMotion there) and the distance sailed (read only by a field
        that varies along the track): on the still base the site's, at distance 0, the same at
        every epoch."""
        s = self.track.distance(t) if self.gravity.along_track else np.zeros(len(t))
        return self.gravity.vector(deck.lat, deck.lon, s, self.track.height)

    def _mount(self, qpos):
        if len(self.rig.qadr_mount) == 0:                    # rigid mount
            return np.zeros((len(qpos), 6))
        return qpos[:, self.rig.qadr_mount].copy()


def track_of(scenario):
    """The scenario's path: its route's track, or the still base at its site."""
    if scenario.route is not None:
        return scenario.route.track
    return Track.still(scenario.latitude, scenario.longitude, scenario.height)


@functools.lru_cache(maxsize=64)
def gravitation_gradient(lat, h):
    """Gamma^n (3, 3), 1/s^2: the gradient of gravitation in ENU at (lat, h), normal gravity's
    (earth.LocalTangent.gravity_linear) plus [w_ie x]^2, its centrifugal part taken out."""
    _, G = LocalTangent(lat, 0.0, h).gravity_linear()
    W = omega_ie_n(lat)
    return G + np.outer(W, W) - (W @ W) * np.eye(3)


@numba.njit(cache=True, inline="always")
def _gravitation(Gn, c, s, q0, q1, q2):
    """Gamma^d q for q (d): q turned into n (by psi: c, s), Gn (n) applied, turned back."""
    e, n, u = c * q0 + s * q1, c * q1 - s * q0, q2
    g0 = Gn[0, 0] * e + Gn[0, 1] * n + Gn[0, 2] * u
    g1 = Gn[1, 0] * e + Gn[1, 1] * n + Gn[1, 2] * u
    g2 = Gn[2, 0] * e + Gn[2, 1] * n + Gn[2, 2] * u
    return c * g0 - s * g1, s * g0 + c * g1, g2


@numba.njit(cache=True, nogil=True, fastmath={"contract"})         # fused multiply-adds: faster and rounded once
def _kernel(y, m, dt, k0, sub, kind, vec, rot, adr, ref, axis, mid, knot, h, Gn, arms, dg,
            dtheta, dvel, q_ns, q_nb, vel, lla):
    """Increments dtheta, dvel (n, 3) over the IMU intervals of ``sub`` steps from knot k0 of the
    spline (y, m), dvel[:, i] at the accelerometer arms[i] (3, 3, m, in s), and the truth (q_ns,
    q_nb, vel, lla: n + 1 rows) at their n + 1 end knots; see the module docstring. The deck's
    motion at the steps' midpoints ``mid`` (n sub, 19; route.DeckMotion.table) and at the knots
    ``knot`` (n + 1, 19), h the path's height (m), Gn (3, 3) the gradient of gravitation in n, dg
    (n, 3) the gravity
    disturbance per interval in n. Returns the largest distance (m) of the site from the deck
    origin."""
    nq = y.shape[1]
    q, qd, qdd = np.empty(nq), np.empty(nq), np.empty(nq)
    R, R_b, C, C2 = np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3))
    st = np.empty(15)                            # p, v, a, w, al
    n = dtheta.shape[0]
    far = 0.0
    c0 = c1 = c2 = 0.0                           # h^2/24 d/dt w_is^s at the interval's start
    sized = False                                # any accelerometer off the site
    for i in range(3):
        for j in range(3):
            sized = sized or arms[i, j] != 0.0
    ex = np.empty(3)                             # the size effect's sum over the interval, per axis (zeroed per interval)
    for i in range(n + 1):
        k = k0 + i * sub
        spline.evaluate(y, m, dt, k, 0.0, q, qd, qdd)
        motion(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, st, R_b)
        far = max(far, st[0] * st[0] + st[1] * st[1] + st[2] * st[2])
        kn = knot[i]
        _truth(R, R_b, st, kn, h, q_ns[i], q_nb[i], vel[i], lla[i], C, C2)
        # the end correction: d/dt (C_sd (w_ds + w_id)) = C_sd (al_ds + al_id - w_ds x w_id)
        b0 = st[12] + kn[3] - (st[10] * kn[2] - st[11] * kn[1])
        b1 = st[13] + kn[4] - (st[11] * kn[0] - st[9] * kn[2])
        b2 = st[14] + kn[5] - (st[9] * kn[1] - st[10] * kn[0])
        e0 = (R[0, 0] * b0 + R[1, 0] * b1 + R[2, 0] * b2) * dt * dt / 24.0
        e1 = (R[0, 1] * b0 + R[1, 1] * b1 + R[2, 1] * b2) * dt * dt / 24.0
        e2 = (R[0, 2] * b0 + R[1, 2] * b1 + R[2, 2] * b2) * dt * dt / 24.0
        if i > 0:
            dtheta[i - 1, 0] += e0 - c0
            dtheta[i - 1, 1] += e1 - c1
            dtheta[i - 1, 2] += e2 - c2
        c0, c1, c2 = e0, e1, e2
        if i == n:
            break
        th0 = th1 = th2 = dv0 = dv1 = dv2 = 0.0
        ex[0] = ex[1] = ex[2] = 0.0
        for s in range(sub):
            spline.evaluate(y, m, dt, k + s, 0.5 * dt, q, qd, qdd)
            motion(kind, vec, rot, adr, ref, axis, q, qd, qdd, R, st, R_b)
            p0, p1, p2, v0, v1, v2, a0, a1, a2, w0, w1, w2 = st[0], st[1], st[2], st[3], st[4], st[5], \
                st[6], st[7], st[8], st[9], st[10], st[11]
            far = max(far, p0 * p0 + p1 * p1 + p2 * p2)
            md = mid[i * sub + s]
            W0, W1, W2, L0, L1, L2, cp, sp = md[0], md[1], md[2], md[3], md[4], md[5], md[9], md[10]
            # w_is = w_ds + w_id, and f = f0 + a + 2 w_id x v + al_id x p + w_id x (w_id x p)
            # - Gamma p - dg, in d; then into s by R^T
            o0, o1, o2 = w0 + W0, w1 + W1, w2 + W2
            wp = W0 * p0 + W1 * p1 + W2 * p2
            WW = W0 * W0 + W1 * W1 + W2 * W2
            g0, g1, g2 = _gravitation(Gn, cp, sp, p0, p1, p2)
            x0, x1, x2 = dg[i, 0], dg[i, 1], dg[i, 2]
            f0 = (md[6] + a0 + 2.0 * (W1 * v2 - W2 * v1) + (L1 * p2 - L2 * p1) + W0 * wp - p0 * WW - g0
                  - (cp * x0 - sp * x1))
            f1 = (md[7] + a1 + 2.0 * (W2 * v0 - W0 * v2) + (L2 * p0 - L0 * p2) + W1 * wp - p1 * WW - g1
                  - (sp * x0 + cp * x1))
            f2 = md[8] + a2 + 2.0 * (W0 * v1 - W1 * v0) + (L0 * p1 - L1 * p0) + W2 * wp - p2 * WW - g2 - x2
            th0 += R[0, 0] * o0 + R[1, 0] * o1 + R[2, 0] * o2
            th1 += R[0, 1] * o0 + R[1, 1] * o1 + R[2, 1] * o2
            th2 += R[0, 2] * o0 + R[1, 2] * o1 + R[2, 2] * o2
            dv0 += R[0, 0] * f0 + R[1, 0] * f1 + R[2, 0] * f2
            dv1 += R[0, 1] * f0 + R[1, 1] * f1 + R[2, 1] * f2
            dv2 += R[0, 2] * f0 + R[1, 2] * f1 + R[2, 2] * f2
            if sized:
                _size_effect(R, o0, o1, o2, st, md, Gn, arms, ex)
        dtheta[i, 0], dtheta[i, 1], dtheta[i, 2] = th0 * dt, th1 * dt, th2 * dt
        dvel[i, 0], dvel[i, 1], dvel[i, 2] = (dv0 + ex[0]) * dt, (dv1 + ex[1]) * dt, (dv2 + ex[2]) * dt
    return np.sqrt(far)


@numba.njit(cache=True, inline="always")
def _size_effect(R, o0, o1, o2, st, md, Gn, arms, ex):
    """Add to ex (3,) what each accelerometer's own axis feels beyond the site at one time point:
    ex[i] += (dw/dt x r_i + w x (w x r_i) - C_sd Gamma C_ds r_i)_i (module docstring), from the
    walk's R = C_ds, w_is^d = (o0, o1, o2), the site's state st (w_ds^d, al_ds^d at 9..14), the
    deck's motion md (a row of route.DeckMotion.table: w_id, al_id at 0..5, cos and sin of psi at 9, 10) and
    Gn the gradient of gravitation in n."""
    W0, W1, W2, cp, sp = md[0], md[1], md[2], md[9], md[10]
    l0 = st[12] + md[3] - (st[10] * W2 - st[11] * W1)      # dw/dt in d: al_ds + al_id - w_ds x w_id
    l1 = st[13] + md[4] - (st[11] * W0 - st[9] * W2)
    l2 = st[14] + md[5] - (st[9] * W1 - st[10] * W0)
    w0 = R[0, 0] * o0 + R[1, 0] * o1 + R[2, 0] * o2  # w_is and dw/dt into s
    w1 = R[0, 1] * o0 + R[1, 1] * o1 + R[2, 1] * o2
    w2 = R[0, 2] * o0 + R[1, 2] * o1 + R[2, 2] * o2
    a0 = R[0, 0] * l0 + R[1, 0] * l1 + R[2, 0] * l2
    a1 = R[0, 1] * l0 + R[1, 1] * l1 + R[2, 1] * l2
    a2 = R[0, 2] * l0 + R[1, 2] * l1 + R[2, 2] * l2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    for i in range(3):
        r0, r1, r2 = arms[i, 0], arms[i, 1], arms[i, 2]
        wr = w0 * r0 + w1 * r1 + w2 * r2
        q0 = R[0, 0] * r0 + R[0, 1] * r1 + R[0, 2] * r2   # r in d, and the gravitation gradient on it
        q1 = R[1, 0] * r0 + R[1, 1] * r1 + R[1, 2] * r2
        q2 = R[2, 0] * r0 + R[2, 1] * r1 + R[2, 2] * r2
        g0, g1, g2 = _gravitation(Gn, cp, sp, q0, q1, q2)
        grad = R[0, i] * g0 + R[1, i] * g1 + R[2, i] * g2
        if i == 0:
            tangential, wi, ri = a1 * r2 - a2 * r1, w0, r0
        elif i == 1:
            tangential, wi, ri = a2 * r0 - a0 * r2, w1, r1
        else:
            tangential, wi, ri = a0 * r1 - a1 * r0, w2, r2
        ex[i] += tangential + wi * wr - ri * ww - grad


@numba.njit(cache=True, inline="always")
def _truth(R, R_b, st, kn, h, q_ns, q_nb, vel, lla, C, C2):
    """The truth at one knot from the walk's site rotation R = C_ds, the vehicle's R_b = C_db,
    the site's state st (p, v, ...) and the deck's motion kn (a row of route.DeckMotion.table; h
    the path's height): attitudes q_ns, q_nb (w-first), ENU velocity and geodetic position of
    the site, with n the local level at the site, exact: r_e = r_e0 + C_ed p,
    v_e = v_e0 + C_ed (v + w_ed x p), C_ed = C_en C_nd (columns c E - s N, s E + c N, U), r_e0
    and v_e0 the path point's ECEF position and velocity. C, C2 are (3, 3) scratch."""
    p0, p1, p2, v0, v1, v2 = st[0], st[1], st[2], st[3], st[4], st[5]
    lat0, lon0, c, s = kn[14], kn[15], kn[9], kn[10]
    sl, cl = math.sin(lat0), math.cos(lat0)
    E, N, U = enu_axes_of(sl, cl, math.sin(lon0), math.cos(lon0))
    _, r_n = earth.radii(lat0)
    for i in range(3):
        C[i, 0], C[i, 1], C[i, 2] = c * E[i] - s * N[i], s * E[i] + c * N[i], U[i]        # C_ed
    u0 = v0 + kn[12] * p2 - kn[13] * p1                       # v + w_ed x p
    u1 = v1 + kn[13] * p0 - kn[11] * p2
    u2 = v2 + kn[11] * p1 - kn[12] * p0
    r0 = (r_n + h) * U[0] + C[0, 0] * p0 + C[0, 1] * p1 + C[0, 2] * p2   # r_e0: earth.lla_to_ecef
    r1 = (r_n + h) * U[1] + C[1, 0] * p0 + C[1, 1] * p1 + C[1, 2] * p2
    r2 = (r_n * (1.0 - earth.E2) + h) * sl + C[2, 0] * p0 + C[2, 1] * p1 + C[2, 2] * p2
    w0 = kn[17] * E[0] + kn[18] * N[0] + C[0, 0] * u0 + C[0, 1] * u1 + C[0, 2] * u2
    w1 = kn[17] * E[1] + kn[18] * N[1] + C[1, 0] * u0 + C[1, 1] * u1 + C[1, 2] * u2
    w2 = kn[17] * E[2] + kn[18] * N[2] + C[2, 0] * u0 + C[2, 1] * u1 + C[2, 2] * u2
    lat, lon, ht = earth.geodetic_of(r0, r1, r2)
    lla[0], lla[1], lla[2] = lat, lon, ht
    east, north, up = enu_axes_of(math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon))
    for i, axis_e in enumerate((east, north, up)):       # C_nd = C_ne C_ed, the site's n
        vel[i] = axis_e[0] * w0 + axis_e[1] * w1 + axis_e[2] * w2
        for j in range(3):
            C2[i, j] = axis_e[0] * C[0, j] + axis_e[1] * C[1, j] + axis_e[2] * C[2, j]
    for out, Rx in ((q_ns, R), (q_nb, R_b)):
        for i in range(3):
            for j in range(3):
                C[i, j] = C2[i, 0] * Rx[0, j] + C2[i, 1] * Rx[1, j] + C2[i, 2] * Rx[2, j]
        out[0], out[1], out[2], out[3] = quat_of_dcm(C)
