"""Horizontal and azimuth damping of the strapdown with a reference velocity (marine practice).

A free-inertial navigation's horizontal errors ring at the Schuler period (84.4 min), modulated by
the Foucault frequency W sin L, and its azimuth and latitude errors at 24 h. A ship's INS damps
them with an external velocity (the log, GNSS; here also the truth): the horizontal velocity
difference dv = v_ins - v_ref is fed through a damping network into the velocity loop and into the
attitude loop (the transport rate), and, for azimuth damping, the north difference into the
azimuth rate as well.

The network (per horizontal axis; its state y starts from zero at every switch into a damped
mode, so the feedback ramps in: bumpless):

    y'       = (dv - y) / tau                    first-order filter of the difference (tau = 0: y = dv)
    v_EN'   += -k_v y                            velocity loop
    w_in^n  += w_en(k_t y) + (0, 0, k_a y_N / (R_M + h))
               w_en(u) = (-u_N / (R_M + h), u_E / (R_N + h), u_E tan L / (R_N + h))

i.e. the transport rate is computed from v + k_t y, and azimuth damping adds k_a y_N / (R_M + h)
about the vertical. Error dynamics (evaluation.linear, same phi-angle convention: an error in
w_in^n enters dphi/dt with a plus sign), with an exact reference (dv the INS's velocity error):

    dphi_E/dt += -k_t y_N / (R_M + h),   dphi_N/dt += k_t y_E / (R_N + h),
    dphi_U/dt += k_t y_E tan L / (R_N + h) + k_a y_N / (R_M + h),   ddv_EN/dt += -k_v y_EN.

Gains from the damping ratio: the north channel's Schuler loop, ddv_N/dt = g phi_E - k_v dv_N,
dphi_E/dt = -(1 + k_t) dv_N / R, has s^2 + k_v s + (1 + k_t) w_s^2 (w_s^2 = g / R, tau = 0), so
k_v = 2 xi w_s sqrt(1 + k_t) gives the damping ratio xi at the natural frequency
w_s sqrt(1 + k_t) (k_t = 0 keeps the Schuler frequency); the filter lags that loop by w_s tau
(0.07 rad for the default 60 s), which the linear model carries exactly. Azimuth: with the
horizontal loop settled (dphi_E/dt ~ 0), dv_N ~ -R W cos L phi_U / (1 + k_t), so the azimuth term
gives dphi_U/dt ~ -k_a W cos L phi_U / (1 + k_t): k_a = (1 + k_t) / (W cos L tau_a) decays the
azimuth error with the time constant tau_a (the gyrocompass effect; its price, as a gyrocompass's,
is the steady azimuth error -eps_E / (W cos L) of an east drift). The gains are taken at the
navigation's start (latitude, height); w_s is 2 pi / earth.schuler_period there.

Scenario keys ``[nav.damping]``: ratio (xi, default 0.5), transport_gain (k_t, default 0),
filter_s (tau, default 60 s), azimuth_time_constant_h (tau_a, default 4 h); ``[nav] modes``
switches between free, horizontal-damping and azimuth-damping (nav.modes). The kernel is the
strapdown's own interval (nav.strapdown.interval) with the network around it; a free-inertial
stretch runs nav.strapdown.integrate itself.
"""

from dataclasses import dataclass

import numba
import numpy as np

from .. import units
from ..earth import OMEGA_IE, radii, schuler_period
from ..rotations import rotate_of
from .strapdown import integrate, interval, load, store

#: the integer codes of the modes in the kernel's per-interval plan
FREE, HORIZONTAL, AZIMUTH = 0, 1, 2

#: the [nav.damping] keys: name -> (default, lo, hi, doc)
KEYS = {
    "ratio": (0.5, 0.05, 2.0, "damping ratio xi of the damped Schuler loop"),
    "transport_gain": (0.0, 0.0, 10.0, "k_t: the velocity difference's share in the transport rate (0: the Schuler "
                                       "frequency kept)"),
    "filter_s": (60.0, 0.0, 1800.0, "time constant of the network's filter of the velocity difference, s (0: none)"),
    "azimuth_time_constant_h": (4.0, 0.5, 240.0, "azimuth damping: the time constant of the azimuth error's decay, h"),
}


@dataclass(frozen=True)
class DampingGains:
    """The network's gains (SI): k_v (1/s) into the velocity, k_t (1) into the transport rate, k_a
    (1) into the azimuth rate, tau (s) the filter's time constant (module docstring)."""

    k_v: float
    k_t: float
    k_a: float
    tau: float

    @classmethod
    def from_table(cls, table, lat, h):
        """The gains of a resolved [nav.damping] table for a navigation starting at latitude
        ``lat`` (rad), height ``h`` (m)."""
        k_t = table["transport_gain"]
        w_s = 2.0 * np.pi / schuler_period(lat, h)
        tau_a = table["azimuth_time_constant_h"] * units.HOUR
        return cls(2.0 * table["ratio"] * w_s * np.sqrt(1.0 + k_t), k_t,
                   (1.0 + k_t) / (OMEGA_IE * np.cos(lat) * tau_a), table["filter_s"])

    def kernel_args(self, period):
        """(k_v, k_t, k_a, a) with a = 1 - exp(-T / tau), the filter's step over one interval T."""
        a = 1.0 if self.tau == 0 else -np.expm1(-period / self.tau)
        return np.array([self.k_v, self.k_t, self.k_a, a])


class Damper:
    """One scheme's damping network across chunks, the feedback its Strapdown runs.

    ``plan(mode, v_ref, in_x)`` gives the next intervals' modes (n,) int (FREE, HORIZONTAL,
    AZIMUTH) and the reference velocity at their ends, v_ref (n, 3) m/s, each ENU (in_x (n,) bool
    False there) or in the frame x the scheme integrates (True: turned into n by the scheme's own
    attitude, a speed log's); ``integrate`` is then called by Strapdown.step in place of nav.strapdown.integrate.
    """

    def __init__(self, gains, period):
        self.gains = gains.kernel_args(period)
        self.net = np.zeros(3)                     # y_E, y_N (m/s), and the mode of the last interval
        self.mode = np.zeros(0, np.int8)
        self.v_ref = np.zeros((0, 3))
        self.in_x = np.zeros(0, np.bool_)

    def plan(self, mode, v_ref, in_x=None):
        self.mode = np.ascontiguousarray(mode, np.int8)
        self.v_ref = np.ascontiguousarray(v_ref, float)
        self.in_x = np.zeros(len(self.mode), np.bool_) if in_x is None else np.ascontiguousarray(in_x, np.bool_)
        return self

    def integrate(self, dtheta, dvel, h_ref, vu_ref, T, *arrays):
        """nav.strapdown.integrate's arguments; the first len(dtheta) intervals of the plan are used
        and dropped from it."""
        n = len(dtheta)
        mode, v_ref, in_x = self.mode[:n], self.v_ref[:n], self.in_x[:n]
        self.mode, self.v_ref, self.in_x = self.mode[n:], self.v_ref[n:], self.in_x[n:]
        if not mode.any():
            self.net[:] = 0.0
            integrate(dtheta, dvel, h_ref, vu_ref, T, *arrays)
        else:
            _damped(dtheta, dvel, h_ref, vu_ref, T, mode, v_ref, in_x, self.gains, self.net, *arrays)


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _damped(dtheta, dvel, h_ref, vu_ref, T, mode, v_ref, in_x, gains, net, q, vel, lla, dth_p, dv_p, vel_p, lla_p,
            out_q, out_v, out_lla):
    """nav.strapdown.integrate with the damping network (module docstring) around each interval.

    mode (n,) int8 : each interval's mode (FREE 0, HORIZONTAL 1, AZIMUTH 2); v_ref (n, 3) : the
    reference velocity at its end (m/s; ENU, or in x where in_x (n,) bool); gains (4,) : k_v, k_t, k_a and the
    filter's step a = 1 - exp(-T / tau); net (3,) : y_E, y_N and the last interval's mode, updated
    in place (a change of mode restarts y from zero). The rest: integrate's.

    Per interval: the rate correction from y at its start (the radii at the previous midpoint,
    or at the start's latitude for the first), the strapdown's interval, then at its end
    y += a (dv - y), dv = v_EN - v_ref_EN, and v_EN -= k_v y T (forward Euler of the network on
    the 5 ms interval; the continuous model's error is O(k_v T) = 1e-5 relative)."""
    k_v, k_t, k_a, a = gains[0], gains[1], gains[2], gains[3]
    y_e, y_n, last = net[0], net[1], int(net[2])
    qc, v, lat, lon, h, pv, plat, plon, ph, tp, up = load(q, vel, lla, dth_p, dv_p, vel_p, lla_p)
    r_m, r_n = radii(lat)
    tan_l = np.tan(lat)
    for k in range(dtheta.shape[0]):
        t = (dtheta[k, 0], dtheta[k, 1], dtheta[k, 2])
        u = (dvel[k, 0], dvel[k, 1], dvel[k, 2])
        m = int(mode[k])
        if m != last:
            y_e, y_n, last = 0.0, 0.0, m                     # bumpless: the network starts from zero
        w_fb = (0.0, 0.0, 0.0)
        if m != FREE:
            c_e, c_n = k_t * y_e / (r_n + h), -k_t * y_n / (r_m + h)
            w_fb = (c_n, c_e, c_e * tan_l + (k_a * y_n / (r_m + h) if m == AZIMUTH else 0.0))
        qc, v_new, lat_new, lon_new, r_m, r_n, tan_l = interval(qc, v, lat, lon, h, pv, plat, ph, t, u, tp, up, T,
                                                                vu_ref[k], w_fb)
        if m != FREE:
            re, rn = v_ref[k, 0], v_ref[k, 1]
            if in_x[k]:
                re, rn, _ = rotate_of(qc[0], qc[1], qc[2], qc[3], v_ref[k, 0], v_ref[k, 1], v_ref[k, 2])
            y_e += a * (v_new[0] - re - y_e)
            y_n += a * (v_new[1] - rn - y_n)
            v_new = (v_new[0] - k_v * y_e * T, v_new[1] - k_v * y_n * T, v_new[2])
        pv, plat, plon, ph = v, lat, lon, h
        v, lat, lon, h = v_new, lat_new, lon_new, h_ref[k]
        tp, up = t, u
        out_q[k, 0], out_q[k, 1], out_q[k, 2], out_q[k, 3] = qc
        out_v[k, 0], out_v[k, 1], out_v[k, 2] = v
        out_lla[k, 0], out_lla[k, 1], out_lla[k, 2] = lat, lon, h
    net[0], net[1], net[2] = y_e, y_n, last
    store(q, vel, lla, dth_p, dv_p, vel_p, lla_p, qc, v, lat, lon, h, pv, plat, plon, ph, tp, up)
