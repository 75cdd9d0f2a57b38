"""Linear phi-angle error model of a SINS on a stationary or slowly moving base (ENU).

The error propagation of the paper's sections 3.2 and 4.2 (after Titterton & Weston, ch. 12), with
the vertical channel held (height fixed, as the navigation does):

    dphi/dt = -w_ie^n x phi + dw_in^n - eps^n
    ddv/dt  = f^n x phi + nabla^n - 2 w_ie^n x dv          (east, north)
    dL/dt   = dv_N / (R_M + h),    dlam/dt = dv_E / ((R_N + h) cos L)
    dw_in^n = (-dv_N / (R_M + h), -W sin L dL + dv_E / (R_N + h), W cos L dL + dv_E tan L / (R_N + h))

phi is the attitude error of C_est = (I - [phi x]) C_true, eps^n and nabla^n the gyro and
accelerometer errors (measured minus true) resolved in n through the attitude of the frame the
scheme integrates. The drivers of each scheme:

- improved: eps^n = C_ns eps^s, nabla^n = C_ns nabla^s (the IMU's own errors, modulated by the
  turntable), and the encoder error e_m = alpha_m - alpha only in the vehicle attitude output
  (heading).
- conventional-encoder (the encoder's angle both resolves and is removed): the frame it
  integrates is f = s Rz(-alpha_m), so the same sensor errors, resolved the same way; e_m offsets
  only its vehicle attitude, exactly (resolving with a wrong angle and removing that angle's
  rotation is navigation of another frame).
- conventional (the paper's: resolved with alpha_m, the commanded rotation alpha_c removed): the
  resolved gyro data are the rate of f plus dalpha_m/dt e_z, and removing dalpha_c/dt leaves the
  rate error dD/dt about the turntable axis, D = alpha_m - alpha_c = e_m + (alpha - alpha_c):

      dphi/dt = F(phi) - eps^n - dD/dt e_z^n,      F(phi) = -w_ie^n x phi + dw_in^n.

  That driver is stiff (the encoder's harmonics turn at the turntable's rate, the servo's lag
  spikes at every start and stop). With phi = phi' - D e_z^n, F(phi) = F(phi') + D w_ie^n x e_z^n
  and d(D e_z^n)/dt = dD/dt e_z^n + D de_z^n/dt, so

      dphi'/dt = F(phi') - eps',        eps'   = eps^n - D (w_ie^n x e_z^n + de_z^n/dt),
      ddv/dt   = f^n x phi' + nabla' .., nabla' = nabla^n - D (f^n x e_z^n),

  smooth drivers, from phi'(0) = phi(0) + D(0) e_z^n. D has two parts, and a model with the
  first alone misses the second: the encoder's error e_m (offset, harmonics, and the age of its
  reading, latency plus half a sample period on average, times the rate); and the turntable's
  true angle against the command, alpha - alpha_c, the servo's tracking lag and the rate
  instability's angle, which are in the truth and not in the encoder (a run records them:
  evaluation.track.TurntableLag). A constant D is only a heading offset that the start absorbs;
  what reaches velocity and position is D's variation: through w_ie^n x e_z^n (W cos L east on a
  level table) D's mean over the run acts as an east gyro drift, and D(0) against that mean sets
  a heading error, so a harmonic's phase at the start angle matters.

Several axes (C_bs = R_1(alpha_1) .. R_k(alpha_k), each axis j in s w_j(t) = rotations.axes_in_s,
in n a_j^n = C_ns w_j; one axis: w = e_z, a^n = e_z^n). The frame a scheme integrates by the
measured angles differs from the one by the commanded angles by the small rotation
delta^n = sum_j D_j a_j^n, and the rate error the commanded removal leaves is, in n,
C_ns d(delta^s)/dt, delta^s = sum_j D_j w_j (the difference of the chain's rates at two sets
of angles, w_bs(alpha_m) - w_bs(alpha_c) = d(delta^b)/dt + delta^b x w_bs^b, turned into n;
one axis: dD/dt e_z^n). With phi = phi' - delta^n, d(delta^n)/dt - C_ns d(delta^s)/dt =
w_ns^n x delta^n, so

      eps'   = eps^n - sum_j D_j (w_ie^n x a_j^n + (dC_ns/dt) w_j),   nabla' = nabla^n - f^n x delta^n,

from phi'(0) = phi(0) + delta^n(0) ((dC_ns/dt) w_j = w_ns^n x a_j^n: the axis carried by the IMU's
own turning; for the innermost axis de_j^n/dt). The vehicle attitude adds sum_j e_m,j a_j^n.
The lever arm's specific force, f^s = dw/dt x r + w x (w x r), w = w_bs^s = sum_j dalpha_j/dt
w_j, r the site's offset from where the axes meet (sim.model.lever_arm), is rectified by a
wrong angle like gravity. With several axes a turn moves gravity and the other axes in s, and the
drivers with them (one axis leaves its own axis, and on a level base gravity, in place): the model
steps at most TURN_STEP of a turn there (sampled every 10 s on a still base, the conventional
scheme's errors from an encoder offset came out 10 % short; docs/validation.md). Checked against
the physics on the dual-axis model by tests/test_linear.py (slow) and scripts/compare_linear.py
--dual-axis.

Damping (nav.damping; the scenario's [nav] modes): the network's filter state y (E, N) joins the
state, y' = (dv - y) / tau (y = dv for tau = 0), with an exact reference velocity, and

      ddv_EN/dt += -k_v y,   dphi/dt += w_en(k_t y) + (0, 0, k_a y_N / (R_M + h)),
      w_en(u) = (-u_N / (R_M + h), u_E / (R_N + h), u_E tan L / (R_N + h)),

each mode's gains on its stretch (k_a in azimuth damping only), y restarting from zero at a switch
(the time grid has a point at every switch). Checked against the damped strapdown by
tests/test_damping.py (and the physics, slow).

Integrated by RK4 on a fixed step within each mode's stretch (the drivers sampled at the step's
ends and middle).
"""

from dataclasses import dataclass

import numba
import numpy as np

from ..earth import OMEGA_IE, gravity, radii
from ..sim.model import lever_arm as model_lever_arm, load_rig
from ..sensors.error_models import EncoderSpec, held_sample
from ..rotations import axes_in_s, dcm_bs, dcm_to_quat, euler_errors, euler_to_dcm, quat_mul, rotvec_to_quat
from ..nav.damping import AZIMUTH, HORIZONTAL
from ..nav.modes import damped
from ..nav.schemes import SCHEMES

@dataclass
class LinearResult:
    """Error history at times t (s): phi (n, 3) rad, dv (n, 2) m/s E/N, dpos (n, 2) m N/E."""

    t: np.ndarray
    phi: np.ndarray
    dv: np.ndarray
    dpos: np.ndarray


@numba.njit(cache=True)
def _rhs(x, lat, h, eps_n, nabla_n, g, net):
    """dx/dt of the state x = (phi E N U, dv E N, dL, dlam, y E N) for drivers eps_n, nabla_n (3,)
    and the damping network net = (k_v, k_t, k_a, tau) (nav.damping; zeros: free inertial; tau 0:
    y = dv, no filter state)."""
    dv_e, dv_n, dL = x[3], x[4], x[5]
    r_m, r_n = radii(lat)
    sl, cl = np.sin(lat), np.cos(lat)
    w_n, w_u = OMEGA_IE * cl, OMEGA_IE * sl                  # w_ie^n = (0, w_n, w_u)
    k_v, k_t, k_a, tau = net[0], net[1], net[2], net[3]
    y_e, y_n = (dv_e, dv_n) if tau == 0.0 else (x[7], x[8])
    c_e, c_n = k_t * y_e / (r_n + h), -k_t * y_n / (r_m + h)    # the network's rate correction
    dw_in = (-dv_n / (r_m + h) + c_n, -w_u * dL + dv_e / (r_n + h) + c_e,
             w_n * dL + dv_e * np.tan(lat) / (r_n + h) + c_e * np.tan(lat) + k_a * y_n / (r_m + h))
    out = np.zeros(9)
    out[0] = -(w_n * x[2] - w_u * x[1]) + dw_in[0] - eps_n[0]      # -w_ie x phi + dw_in - eps
    out[1] = -(w_u * x[0]) + dw_in[1] - eps_n[1]
    out[2] = -(-w_n * x[0]) + dw_in[2] - eps_n[2]
    out[3] = -g * x[1] + nabla_n[0] - 2.0 * (-w_u * dv_n) - k_v * y_e     # f x phi + nabla - 2 w_ie x dv
    out[4] = g * x[0] + nabla_n[1] - 2.0 * (w_u * dv_e) - k_v * y_n
    out[5] = dv_n / (r_m + h)
    out[6] = dv_e / ((r_n + h) * cl)
    if tau != 0.0:
        out[7] = (dv_e - x[7]) / tau
        out[8] = (dv_n - x[8]) / tau
    return out


@numba.njit(cache=True, nogil=True)
def _rk4(x, t, eps_n, nabla_n, lat, h, g, net, mode):
    """RK4 over the rows of x (n, 9) from x[0] at times t (n,), the drivers at the steps' ends and
    middles; net (n - 1, 5): each step's damping network (k_v, k_t, k_a, tau, mode), whose filter
    state restarts from zero where the mode changes (a switch: bumpless); ``mode`` the mode of the
    step before x[0] (NaN at the start: a restart)."""
    for k in range(x.shape[0] - 1):
        dt = t[k + 1] - t[k]
        e0, e1, e2 = eps_n[2 * k], eps_n[2 * k + 1], eps_n[2 * k + 2]
        a0, a1, a2 = nabla_n[2 * k], nabla_n[2 * k + 1], nabla_n[2 * k + 2]
        if net[k, 4] != (mode if k == 0 else net[k - 1, 4]):
            x[k, 7:] = 0.0
        xk, nk = x[k], net[k, :4]
        k1 = _rhs(xk, lat, h, e0, a0, g, nk)
        k2 = _rhs(_stage(xk, 0.5 * dt, k1), lat, h, e1, a1, g, nk)
        k3 = _rhs(_stage(xk, 0.5 * dt, k2), lat, h, e1, a1, g, nk)
        k4 = _rhs(_stage(xk, dt, k3), lat, h, e2, a2, g, nk)
        for i in range(x.shape[1]):             # loops, not array expressions: the same operations, compiled faster
            x[k + 1, i] = xk[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@numba.njit(cache=True)
def _stage(x, c, k):
    """x + c k (9,), elementwise: an RK4 stage's argument."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = x[i] + c * k[i]
    return out


def propagate(t, eps_n, nabla_n, lat, h, phi0=(0.0, 0.0, 0.0), net=None):
    """Propagate the error model over times t (s, increasing; uniform within each mode) with
    drivers eps_n, nabla_n (len(t), 3) sampled at t and at the midpoints: arrays of shape
    (2 len(t) - 1, 3), even rows at t. ``net`` (len(t) - 1, 5): each step's damping network
    (network_rows; None: free inertial throughout)."""
    net = np.zeros((max(len(t) - 1, 0), 5)) if net is None else net
    x = _propagated(t, eps_n, nabla_n, lat, h, net, phi0)
    return LinearResult(t, x[:, :3], x[:, 3:5], _position_m(x, lat, h))


def _position_m(x, lat, h):
    """The position error (n, 2) m north, east of the state rows x (n, 9)."""
    r_m, r_n = radii(lat)
    return np.stack([x[:, 5] * (r_m + h), x[:, 6] * (r_n + h) * np.cos(lat)], -1)


def _propagated(t, eps_n, nabla_n, lat, h, net, phi0=None, x0=None, mode=np.nan):
    """The state rows (len(t), 9) from phi0 (the start) or carried on from x0 (9,), the state at
    t[0], whose step before ran in ``mode``: propagate's (the network's net as it takes it)."""
    x = np.zeros((len(t), 9))
    if x0 is None:
        x[0, :3] = phi0
    else:
        x[0] = x0
    _rk4(x, np.asarray(t, float), np.ascontiguousarray(eps_n, dtype=float), np.ascontiguousarray(nabla_n, dtype=float),
         float(lat), float(h), float(gravity(lat, h)), np.ascontiguousarray(net, dtype=float), float(mode))
    return x


def network_rows(scenario, t):
    """(len(t) - 1, 5): the damping network (k_v, k_t, k_a, tau, mode code) of each step of the
    times ``t`` by the scenario's [nav] modes at the step's start (nav.modes; zeros where free;
    k_a only in azimuth damping). The reference is taken as exact (its errors are not modelled).
    The aided filter (nav.aided) is not in this model: its stretches are modelled free inertial
    (the network's gains zero)."""
    rows = np.zeros((max(len(t) - 1, 0), 5))
    g = scenario.damping
    for m in scenario.modes:
        sel = t[:-1] >= m.start - 1e-6
        code = m.code
        rows[sel] = (0.0, 0.0, 0.0, 0.0, code) if code not in (HORIZONTAL, AZIMUTH) else \
            (g.k_v, g.k_t, g.k_a if code == AZIMUTH else 0.0, g.tau, code)
    return rows


def grid(t0, t1, step, cuts=()):
    """Times from t0 to t1 (s) in uniform steps of at most ``step`` between the ``cuts`` (s, the
    mode switches, each a grid point), and their midpoints: (t (n + 1,), tm (2 n + 1,))."""
    t = _grid_points(t0, t1, step, cuts)
    return t, _with_midpoints(t)


def _grid_points(t0, t1, step, cuts=()):
    """grid's times t (n + 1,)."""
    edges = [t0] + sorted(c for c in cuts if t0 < c < t1) + [t1]
    parts = []
    for a, b in zip(edges[:-1], edges[1:]):
        n = max(1, int(np.ceil((b - a) / step - 1e-9)))
        parts.append(a + np.arange(n) * ((b - a) / n))
    return np.r_[np.concatenate(parts), t1]


def _with_midpoints(t):
    """Times t (n + 1,) and their midpoints, interleaved: (2 n + 1,)."""
    tm = np.empty(2 * len(t) - 1)
    tm[::2], tm[1::2] = t, 0.5 * (t[:-1] + t[1:])
    return tm


WINDOW_STEPS = 1 << 15                      # grid steps a window of drivers holds (predict: ~60 MB at most)
TURN_STEP = np.deg2rad(2.0)                 # rad an axis turns per step at most (midpoint rule: 1e-4 relative)


def predict(scenario, scheme, gyro_bias, accel_bias, gyro_scale=(0.0, 0.0, 0.0), encoder=None, lag=None,
            attitude=None, lever_arm=None, phi0=None, step=10.0, accel_scale=(0.0, 0.0, 0.0),
            gravity_disturbance=None):
    """The linear model's error history of a scenario, without physics.

    Nominal motion from the scenario's profiles (swing angles as attitude, turntable schedule;
    the base does not translate); sensor errors in the s-frame, SI: gyro_bias (rad/s),
    accel_bias (m/s^2), gyro_scale (1: the scale factors (3,), or the gyro triad's error matrix
    M - I (3, 3), scale factors on the diagonal and misalignments off it), accel_scale (the
    accelerometer triad's, alike: nabla^s = accel_bias + (Ka - I) f^s, f^s the specific force the
    site sees: gravity and the turntable's circling). ``encoder`` (a
    sensors.error_models.EncoderSpec, default the scenario's) gives the encoder's systematic error (encoder_error); its white noise and
    quantization are left out. ``lag`` (a function of time, rad) is the turntable's true angle
    minus the commanded one (the servo's tracking lag, the rate instability's angle) from a run's
    truth (evaluation.track.TurntableLag); by default zero. ``attitude`` (a function of time giving
    C_ns, (n, 3, 3)) replaces the nominal IMU attitude by a realized one: the mount's sag and the
    rotor imbalance tilt the frame, and a tilted frame turns a wrong angle into a horizontal
    specific-force error that a level one does not have. ``lever_arm`` (m, s-frame, default from
    the scenario's MJCF) is the accelerometers' offset from the turntable axis: its centripetal and
    tangential accelerations are part of the specific force the schemes resolve, and a wrong angle
    rectifies them (with several axes: from where they meet). ``phi0`` (rad, n-frame) is the attitude error at the navigation's start
    (scenario.nav_start: after a self-alignment, what it left; default the scenario's initial
    errors). ``gravity_disturbance`` (m/s^2, ENU: (3,), or a function of time giving (n, 3)) is
    the truth's disturbance of gravity delta_g^n, true minus normal (sim.gravity_disturbance), which the
    navigation's normal gravity lacks: an accelerometer error -delta_g^n = (g eta, g xi, anomaly)
    in n, which the IMU's rotation does not turn (the vertical part acts on the held channel
    only). Returns (result, vehicle attitude phi) from the navigation's start to the end: the result is the error of the frame
    the scheme integrates (improved: the IMU; conventional: s C_sb(alpha_m), one axis s Rz(-alpha_m));
    the vehicle attitude adds the encoder errors e_m about the turntable's axes. Every axis of the
    scenario's schedule drives C_ns(t); ``lag`` gives (n, k), one column per axis.
    """

    parts = list(_windows(scenario, scheme, gyro_bias, accel_bias, gyro_scale, encoder, lag, attitude, lever_arm,
                          phi0, step, accel_scale, gravity_disturbance))
    t, phi, dv, dpos, vehicle = (np.concatenate(a) for a in zip(*parts))
    return LinearResult(t, phi, dv, dpos), vehicle


def _windows(scenario, scheme, gyro_bias, accel_bias, gyro_scale, encoder, lag, attitude, lever_arm, phi0, step,
             accel_scale, gravity_disturbance, rows_every_s=None):
    """predict's history window by window of WINDOW_STEPS steps: (t, phi, dv, dpos, vehicle) of
    each, at every point of the grid, or with ``rows_every_s`` at the points whose index is a
    multiple of that time in the grid's (first) steps, and the last. The drivers of
    a window are computed on its points and midpoints with a point more on each side (the halo),
    so that their time derivatives (np.gradient: central differences) are the whole grid's; the
    state is carried from window to window, the damping network's filter too, so the result is
    the whole grid's at any length, in memory bounded by the window (not by the run: 30 days on
    the turntable's 0.22 s grid are 23 million midpoints, about 15 GB of drivers at once)."""
    periods = [c.period for prof in scenario.swing.values() for c in prof.components]
    if periods:                            # the drivers turn with the swing: sample it 20 times a period
        step = min(step, min(periods) / 10.0)
    if scenario.turntable_rate > 0:        # and with the turntable: a drift it turns (a misaligned gyro's
        step = min(step, TURN_STEP / scenario.turntable_rate)       # share of the rate, gravity in s) every 2 deg
    if damped(scenario.modes) and scenario.damping.tau > 0:
        step = min(step, scenario.damping.tau)                   # RK4 on the network's filter
    t = _grid_points(scenario.nav_start, scenario.duration, step, [m.start for m in scenario.modes])
    if lever_arm is None:
        lever_arm = model_lever_arm(load_rig(scenario.model_path))
    e = EncoderSpec.from_table(scenario.errors["encoder"]) if encoder is None else encoder
    phi0 = np.asarray(scenario.initial_error if phi0 is None else phi0, float)
    x, mode, n = None, np.nan, len(t) - 1
    every = 1 if rows_every_s is None or n == 0 else max(1, round(rows_every_s / (t[1] - t[0])))
    for s0 in range(0, max(n, 1), WINDOW_STEPS):
        s1 = min(n, s0 + WINDOW_STEPS)
        a, b = max(0, s0 - 1), min(n, s1 + 1)                      # the window's points and the halo's
        cut = slice(2 * (s0 - a), 2 * (s1 - a) + 1)
        eps_n, nab_n, delta, offset = _drivers(scenario, scheme, _with_midpoints(t[a:b + 1]), cut, gyro_bias,
                                               accel_bias, gyro_scale, e, lag, attitude, lever_arm, accel_scale,
                                               gravity_disturbance)
        tw = t[s0:s1 + 1]
        net = network_rows(scenario, tw)
        start = phi0 + delta[0] if x is None else None
        x = _propagated(tw, eps_n, nab_n, scenario.latitude, scenario.height, net, start, x, mode)
        mode = net[-1, 4] if len(net) else mode
        phi = x[:, :3] - delta[::2]
        keep = np.flatnonzero((np.arange(s0, s1 + 1) % every == 0) | (np.arange(s0, s1 + 1) == n))
        keep = keep[keep > 0] if s0 > 0 else keep                 # a window's first point is the last one's end
        dpos = _position_m(x[keep], scenario.latitude, scenario.height)
        yield tw[keep], phi[keep], x[keep, 3:5], dpos, (phi + offset[::2])[keep]
        x = x[-1]


def _drivers(scenario, scheme, tm, cut, gyro_bias, accel_bias, gyro_scale, e, lag, attitude, lever_arm,
             accel_scale, gravity_disturbance):
    """The drivers of one window of predict's grid: from its midpoint times ``tm`` (with the halo),
    on the rows ``cut`` of them: eps_n, nabla_n (m, 3) as propagate takes them, the rotation
    delta^n (m, 3) between the frame integrated and the one the drivers are resolved in (the
    commanded removal's; zeros otherwise), and the vehicle attitude's encoder offset (m, 3)."""
    lat, h = scenario.latitude, scenario.height
    sw = scenario.swing
    C_nb = euler_to_dcm(sw["roll"](tm)[0], sw["pitch"](tm)[0], sw["azimuth"](tm)[0])
    axes = scenario.turntable.axes
    alpha, alpha_rate = scenario.turntable(tm)                   # (m, k)
    C_nominal = C_nb @ dcm_bs(alpha, axes)
    C_ns = C_nominal if attitude is None else attitude(tm)
    w_ie_n = np.array([0.0, OMEGA_IE * np.cos(lat), OMEGA_IE * np.sin(lat)])
    w_s = axes_in_s(alpha, axes)                                  # (m, k, 3) each axis in s
    omega = _weighted(alpha_rate, w_s)                            # w_bs^s
    f_s = _circling(omega, np.gradient(omega, tm, axis=0), np.asarray(lever_arm, float))
    f_n = np.array([0.0, 0.0, gravity(lat, h)]) + (C_nominal @ f_s[..., None])[..., 0]
    w_is_s = np.swapaxes(C_ns, -1, -2) @ w_ie_n + omega
    M = np.asarray(gyro_scale, float)
    eps_s = np.asarray(gyro_bias) + (w_is_s @ M.T if M.ndim == 2 else M * w_is_s)
    e_m = encoder_error(e, alpha, alpha_rate, 1.0 / scenario.imu_rate)     # (m, k)
    eps_n = (C_ns @ eps_s[..., None])[..., 0]
    Ma = np.asarray(accel_scale, float)
    f_in = (np.swapaxes(C_ns, -1, -2) @ f_n[..., None])[..., 0]                 # f^s
    nab_s = np.asarray(accel_bias, float) + (f_in @ Ma.T if Ma.ndim == 2 else Ma * f_in)
    nab_n = (C_ns @ nab_s[..., None])[..., 0]
    dg = gravity_disturbance
    if dg is not None:                                            # in n: not modulated by the rotation
        nab_n = nab_n - (dg(tm) if callable(dg) else np.asarray(dg, float))
    a_n = np.einsum("mab,mjb->mja", C_ns, w_s)                    # (m, k, 3) each axis in n
    delta = np.zeros_like(eps_n)
    if SCHEMES[scheme].removed_rotation == "commanded":
        D = e_m if lag is None else e_m + lag(tm)                 # measured minus commanded angles
        carried = np.einsum("mab,mjb->mja", np.gradient(C_ns, tm, axis=0), w_s)   # (dC_ns/dt) w_j
        eps_n = eps_n - _weighted(D, np.cross(w_ie_n, a_n) + carried)
        delta = _weighted(D, a_n)                                 # delta^n
        nab_n = nab_n - _weighted(D, np.cross(f_n[:, None], a_n))  # f_n: gravity and the lever arm's circle
    return eps_n[cut], nab_n[cut], delta[cut], _weighted(e_m, a_n)[cut]


def _weighted(x, v):
    """sum_j x_j v_j over the turntable's axes: x (m, k), v (m, k, 3) -> (m, 3)."""
    out = x[:, 0, None] * v[:, 0]
    for j in range(1, x.shape[1]):
        out = out + x[:, j, None] * v[:, j]
    return out


def _circling(w, dw, r):
    """The specific force (m, 3) of a point at r (3,) fixed in s about the axes' meeting point
    as s turns at w (m, 3) with derivative dw (both in s): dw x r + w x (w x r), the second as
    w (w . r) - |w|^2 r (one axis: the centripetal -rate^2 r and the tangential accel e_z x r)."""
    return np.cross(dw, r) + w * (w @ r)[:, None] - (w * w).sum(-1)[:, None] * r


def hold_age(encoder, period):
    """The mean age (s) of the latest sample of EncoderSpec ``encoder`` held at the IMU epochs
    (``period`` apart): sensors.error_models.held_sample, as the encoder reads it; 0 for a reading
    at every epoch. Averaged over enough epochs to cover the two rates' common period."""
    dt = encoder.sample_period
    if dt is None:
        return 0.0
    epochs = np.arange(max(1000, int(np.ceil(100 * dt / period))))
    return float(np.mean(held_sample(epochs, period, dt, encoder.sample_offset)[1]))


def encoder_error(encoder, alpha, alpha_rate, period):
    """The encoder's systematic error e_m = alpha_m - alpha (rad) at true angles alpha and rates
    alpha_rate (rad, rad/s; arrays of one shape) for an EncoderSpec: offset, harmonics, and the
    reading's age (latency, plus the held sample's mean age at IMU epochs ``period`` apart,
    hold_age) times the rate."""
    age = encoder.latency + hold_age(encoder, period)
    e_m = encoder.offset - age * alpha_rate
    for k, amp, ph in encoder.harmonics:
        e_m = e_m + amp * np.sin(k * alpha + ph)
    return e_m


def error_budget(scenario, scheme, gyro_bias, accel_bias, gyro_scale=(0.0, 0.0, 0.0), phi0=None, step=10.0,
                 accel_scale=(0.0, 0.0, 0.0), frame=None, gravity_disturbance=None):
    """Which error causes what: {term: (K, 12) rows as predict_track's} with each term alone, the
    others zero: "initial" (the attitude error at the navigation's start: ``phi0``, what a
    self-alignment left, or the scenario's initial errors), "gyro x, y" (the drifts the turntable
    modulates), "gyro z" (the rotation axis's, which it cannot), "accel" (the biases), "gyro
    scale" and, for a gyro error matrix ``gyro_scale`` (3, 3) with off-diagonals, "gyro
    misalignment" (a horizontal gyro tilted toward the rotation axis sees the rotation rate);
    "accel scale" and "accel misalignment" likewise of the accelerometers' error matrix
    ``accel_scale`` (Ka - I, or its diagonal (3,)), where not zero. ``frame`` (rad, s, (3,)): the
    small rotation theta of the frame the navigation integrates from the site's axes, s' = (I -
    [theta x]) s (a calibration's frame convention, calibration.filter): started from the site's
    attitude, s' starts off by C_ns theta, the term "frame" (a self-alignment takes it out with the
    rest of the initial error). ``gravity_disturbance`` (3,) m/s^2 ENU, the truth's disturbance of
    gravity (see predict): the term "gravity", where not zero. SI inputs in the frame navigated (after an alignment whose
    estimates are compensated: what remains of the drifts and biases); no encoder error (it
    offsets the vehicle attitude only)."""
    zero = np.zeros(3)
    g = np.asarray(gyro_bias, float)
    M, Ma = np.asarray(gyro_scale, float), np.asarray(accel_scale, float)
    phi0 = scenario.initial_error if phi0 is None else phi0
    terms = {"initial": (phi0, zero, zero, zero, zero), "gyro x, y": (zero, g * [1, 1, 0], zero, zero, zero),
             "gyro z": (zero, g * [0, 0, 1], zero, zero, zero), "accel": (zero, zero, accel_bias, zero, zero),
             "gyro scale": (zero, zero, zero, np.diag(M) if M.ndim == 2 else M, zero)}
    if M.ndim == 2 and np.any(M - np.diag(np.diag(M))):
        terms["gyro misalignment"] = (zero, zero, zero, M - np.diag(np.diag(M)), zero)
    if np.any(Ma):
        terms["accel scale"] = (zero, zero, zero, zero, np.diag(Ma) if Ma.ndim == 2 else Ma)
    if Ma.ndim == 2 and np.any(Ma - np.diag(np.diag(Ma))):
        terms["accel misalignment"] = (zero, zero, zero, zero, Ma - np.diag(np.diag(Ma)))
    if frame is not None:
        terms["frame"] = (start_attitude(scenario) @ np.asarray(frame, float), zero, zero, zero, zero)
    rows = {name: errors_track(scenario, scheme, gb, ab, gs, EncoderSpec(), phi0=p0, step=step, accel_scale=asc)
            for name, (p0, gb, ab, gs, asc) in terms.items()}
    if gravity_disturbance is not None and np.any(gravity_disturbance):
        rows["gravity"] = errors_track(scenario, scheme, zero, zero, zero, EncoderSpec(), phi0=zero, step=step,
                                       gravity_disturbance=gravity_disturbance)
    return rows


def start_attitude(scenario):
    """C_ns (3, 3) at the navigation's start, nominal (the swing's angles, the turntable's)."""
    t = np.array([scenario.nav_start])
    sw = scenario.swing
    C_nb = euler_to_dcm(sw["roll"](t)[0], sw["pitch"](t)[0], sw["azimuth"](t)[0])
    return (C_nb @ dcm_bs(scenario.turntable(t)[0], scenario.turntable.axes))[0]


def predict_track(scenario, scheme, sensors, lag=None, phi0=None, compensated=None, step=10.0, known=None,
                  gravity_disturbance=None):
    """The linear model's errors as rows of an evaluation.track.Track: (K, 12), t_s then the
    vehicle's roll, pitch, heading (rad), v_E, v_N (m/s), d_N, d_E, d_H (m), and the integrated
    frame's phi (E, N, U, rad). ``sensors`` are the run's SensorErrors (their constant biases,
    the gyro triad's error matrix, scale factors and misalignments, and their EncoderSpec drive
    the model), ``lag`` the turntable's true minus commanded angle, ``phi0`` the
    attitude error at the start (see predict); ``compensated`` (gyro drift, accelerometer bias; s,
    SI) what the navigation takes out of the increments (a self-alignment's estimates, each
    scheme's own: in the IMU's axes, turned into the scheme's frame by the measured angle);
    ``known`` the Compensation the increments got before (a calibration's: what remains of the
    errors is :func:`residual_errors`'; the nominal one changes none of them); ``gravity_disturbance``
    the truth's disturbance of gravity (see predict)."""
    gyro_bias, accel_bias, gyro_matrix, accel_matrix = residual_errors(sensors, known)
    dg, da = (np.zeros(3), np.zeros(3)) if compensated is None else compensated
    return errors_track(scenario, scheme, gyro_bias - dg, accel_bias - da, gyro_matrix - np.eye(3), sensors.encoder,
                        lag, phi0, step, accel_matrix - np.eye(3), gravity_disturbance)


def residual_errors(sensors, known=None):
    """What remains of the run's constant errors (SensorErrors ``sensors``) once the increments
    are compensated with ``known`` (a sensors.compensation.Compensation; None: nothing known):
    the gyro bias Kc^-1 (b - bc) (3,) rad/s, the accelerometer bias Kac^-1 (ba - bac) (3,) m/s^2,
    the gyro matrix Kc^-1 M (3, 3), from dtheta_c = Kc^-1 (M dtheta + (b - bc) T), and the
    accelerometers' Kac^-1 Ka (3, 3) alike; exact for these linear terms, and the errors as they
    are for the nominal compensation (identity, zero). In the site's axes: a calibration that
    navigates a frame of its own (calibration.filter's convention) leaves a common rotation in
    both matrices, which that frame takes out."""
    g, a = sensors.gyro, sensors.accel
    if known is None:
        return g.bias_fixed, a.bias_fixed, g.spec.matrix, a.spec.matrix
    return (np.linalg.solve(known.gyro_matrix, g.bias_fixed - known.gyro_bias),
            np.linalg.solve(known.accel_matrix, a.bias_fixed - known.accel_bias),
            np.linalg.solve(known.gyro_matrix, g.spec.matrix), np.linalg.solve(known.accel_matrix, a.spec.matrix))


def errors_track(scenario, scheme, gyro_bias, accel_bias, gyro_scale, encoder, lag=None, phi0=None, step=10.0,
                 accel_scale=(0.0, 0.0, 0.0), gravity_disturbance=None):
    """The linear model's vehicle errors for the given errors (SI, s-frame; ``encoder`` an
    EncoderSpec; ``gravity_disturbance`` the truth's disturbance of gravity, see predict) as rows
    of an evaluation.track.Track (see predict_track)."""
    parts = list(_windows(scenario, scheme, gyro_bias, accel_bias, gyro_scale, encoder, lag, None, None, phi0, step,
                          accel_scale, gravity_disturbance, rows_every_s=step))   # rows every ``step`` (a swing's finer)
    t, phi, dv, dpos, vehicle = (np.concatenate(a) for a in zip(*parts))
    res = LinearResult(t, phi, dv, dpos)
    sw = scenario.swing
    q_true = dcm_to_quat(euler_to_dcm(sw["roll"](res.t)[0], sw["pitch"](res.t)[0], sw["azimuth"](res.t)[0]))
    q_est = quat_mul(rotvec_to_quat(-vehicle), q_true)        # C_est = (I - [phi x]) C_true
    return np.column_stack([res.t, euler_errors(q_est, q_true), res.dv, res.dpos, np.hypot(*res.dpos.T), res.phi])
