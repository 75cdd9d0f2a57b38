"""The ship's route over the Earth: the moving base the deck-frame physics is composed with.

The MuJoCo world is the ship's deck frame d: its origin at the path point (on the ellipsoid at the
site's height), z up along the ellipsoid normal there, y forward along the ship's heading psi
(clockwise from north), x starboard. The swing table's motion is the ship's attitude motion
about d, unchanged; the route moves d over the Earth. The truth and the ideal IMU are the exact
composition of the two (sim.ideal_imu), and the ship's own acceleration acts on the physics as
a base excitation (sim.physics: ``excitation``).

Why composed, not MuJoCo's base following the path: the path covers thousands of kilometres, so
a MuJoCo world fixed to the Earth could not hold it (its gravity is one vector, the ideal IMU's
gravity model is linear within 100 m of the origin) and a base carried on a slide joint would
put kilometres into a float32-rendered, float64-integrated state next to millimetre mount
deflections; the composition keeps MuJoCo where it is exact (metres about the deck) and makes
the path analytic.

The route (scenario table ``[route]``): moored at the [site] with ``heading_deg`` until the
navigation starts (the alignment's end, Scenario.nav_start), then its legs in order, each either
a waypoint leg (``waypoint``: the geodesic to it, planned with geographiclib's
Geodesic.Inverse) or a course leg (``course``: the geodesic of that initial azimuth for
``duration_h``, great-circle sailing), at ``speed_kn``. Each leg begins with the speed change
(acceleration at most ``accel_mps2``) along the current geodesic, then the turn onto the leg
(heading rate at most ``turn_rate_dps``, reached at ``turn_accel_dps2``), then the sailing.
A waypoint leg's turn is found by iteration so that the ship leaves it on the geodesic to the
waypoint (the turn moves the ship by its radius, 0.5 km at 10 m/s and 1 deg/s). With
``repeat`` the legs are sailed again in order until the run ends; without it the ship holds the
last leg's speed along its geodesic to the end. The profiles are the smooth step
S(u) = u - sin(2 pi u) / (2 pi) (S' = 2 sin^2(pi u), C2 at its ends): the speed V and the turn
rate r are C2 in time, so the acceleration and the heading acceleration are C1 and the jerk
bounded.

The planned path is the ODE, in time, of the geodesic with the turn rate added:

    lat' = V cos(a) / M,  lon' = V sin(a) / (N cos(lat)),  a' = lon' sin(lat) + r

(on a geodesic of the ellipsoid da/ds = sin(a) tan(lat) / N, which is sin(lat) dlon/ds; the
heading psi is a, the ship has no drift angle; V is the speed over the ellipsoid, at the site's
height h the truth's speed is V (1 + h / R), 1.6e-6 V at 10 m), integrated by RK4 in steps that land on every
whole second, where the knots (lat, lon, psi) are kept (KNOT_S; lon and psi unwrapped). The
realized path, the truth, is the C2 cubic spline through those knots (sim.spline), fitted on a
window of SPLINE_MARGIN knots either side (as the physics knots are, agreeing with the whole
run's spline to rounding): positions, velocities v_E = lon' (N + h) cos(lat), v_N = lat' (M + h),
their derivatives and the transport rate w_en^n = (-lat', lon' cos(lat), lon' sin(lat)) come from
the spline's derivatives analytically, exact for the spline (:func:`deck_motion`). The plan
(RK4 of 1 s steps of 10 m on radii of 6.4e6 m) follows the geodesics to far below a millimetre;
tests/test_route.py checks the realized track against geographiclib's Direct and Inverse.

Validity: the route stays within |lat| <= 80 deg (beyond it the ENU mechanization's
1/cos(lat) and the pole: a leg that leaves it is refused, named); speeds 0 to 30 kn.
"""

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache

import numba
import numpy as np
from geographiclib.geodesic import Geodesic

from .. import earth, units
from ..keys import Key, ListOf, OptionalTable, fail
from ..rotations import wrap_angle
from . import spline

KNOT_S = 1.0                 # s between the realized path's knots
PAD_S = 256                  # knots kept before t = 0 and after the run's end (windows, warm-ups)
SPLINE_MARGIN = 64           # knots either side of a window: the end conditions' influence 0.27^64
MAX_LAT = 80.0 * units.DEG   # the route's validity
TURN_ITERATIONS = 30         # a waypoint leg's turn: iterations of the azimuth after the turn
TURN_TOLERANCE = 1e-12       # rad: that azimuth's agreement with the geodesic's to the waypoint
VERTEX_SAMPLES = 64          # points along a waypoint leg's geodesic checked for the validity

SCHEMA = OptionalTable({
    "heading_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="heading while moored (clockwise from north), deg"),
    "turn_rate_dps": Key(float, 1.0, lo=0.0, hi=5.0, lo_open=True, doc="the turns' heading rate at most, deg/s"),
    "turn_accel_dps2": Key(float, 0.1, lo=0.0, hi=2.0, lo_open=True,
                           doc="the turns' heading acceleration at most, deg/s^2"),
    "accel_mps2": Key(float, 0.05, lo=0.0, hi=1.0, lo_open=True, doc="the speed changes' acceleration at most, m/s^2"),
    "repeat": Key(bool, False, doc="sail the legs again in order until the run ends (false: hold the last leg's "
                                   "speed along its geodesic)"),
    "legs": ListOf(table={
        "speed_kn": Key(float, lo=0.0, hi=30.0, doc="the leg's speed through the water, kn"),
        "waypoint": OptionalTable({
            "latitude_deg": Key(float, lo=-80.0, hi=80.0, doc="geodetic latitude, deg"),
            "longitude_deg": Key(float, lo=-180.0, hi=180.0, doc="longitude, deg"),
        }, doc="a waypoint leg: the geodesic to this point"),
        "course": OptionalTable({
            "course_deg": Key(float, lo=-360.0, hi=360.0, doc="the geodesic's initial azimuth, deg"),
            "duration_h": Key(float, lo=0.0, hi=720.0, lo_open=True, doc="the leg's time, its speed change and turn "
                                                                          "included, h"),
        }, doc="a course leg: the geodesic of this initial azimuth for a time"),
    }, default=[], max_len=256, doc="the legs, in order, each with one of waypoint or course"),
}, doc="the ship's route from the [site] (absent: the still base at the site)")


@dataclass(frozen=True)
class Leg:
    """One leg: ``speed`` m/s, and either ``waypoint`` (lat, lon) rad or ``course`` rad (the
    geodesic's initial azimuth) with ``duration`` s."""

    speed: float
    waypoint: tuple | None = None
    course: float | None = None
    duration: float | None = None


@dataclass(frozen=True)
class Route:
    """A validated route from (latitude, longitude, height) (rad, rad, m), moored with ``heading``
    (rad) until ``depart`` (s), sailing its ``legs`` to ``end`` (s, the run's duration);
    ``turn_rate`` rad/s, ``turn_accel`` rad/s^2, ``accel`` m/s^2. ``track`` is the planned and
    realized path (planned on first use; not pickled)."""

    latitude: float
    longitude: float
    height: float
    heading: float
    legs: tuple
    turn_rate: float
    turn_accel: float
    accel: float
    repeat: bool
    depart: float
    end: float
    source: str = "<route>"

    @classmethod
    def from_table(cls, source, table, site, depart, end):
        """The Route of a resolved [route] table from ``site`` (lat, lon, h), or a one-line refusal."""
        if not table["legs"]:
            fail(source, "route.legs", "is empty: a route needs at least one leg (no [route]: the still base)")
        legs = []
        for i, leg in enumerate(table["legs"]):
            key = f"route.legs[{i}]"
            if ("waypoint" in leg) == ("course" in leg):
                fail(source, key, "must have exactly one of 'waypoint' and 'course'")
            speed = leg["speed_kn"] * units.KNOT
            if "waypoint" in leg:
                if speed == 0.0:
                    fail(source, f"{key}.speed_kn", "= 0: a waypoint leg must sail (allowed (0, 30])")
                w = leg["waypoint"]
                legs.append(Leg(speed, waypoint=(w["latitude_deg"] * units.DEG, w["longitude_deg"] * units.DEG)))
            else:
                c = leg["course"]
                legs.append(Leg(speed, course=c["course_deg"] * units.DEG, duration=c["duration_h"] * units.HOUR))
        route = cls(site[0], site[1], site[2], table["heading_deg"] * units.DEG, tuple(legs),
                    table["turn_rate_dps"] * units.DEG, table["turn_accel_dps2"] * units.DEG, table["accel_mps2"],
                    table["repeat"], float(depart), float(end), source)
        route.track                                 # planned now: a leg that leaves the validity is refused here
        return route

    @cached_property
    def track(self):
        return _plan_received(self) if self.__dict__.get(_RECEIVED) else _Planner(self).run()

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("track", None)
        return state

    def __setstate__(self, state):
        self.__dict__.update(state, **{_RECEIVED: True})


_RECEIVED = "received"           # in an unpickled Route's __dict__ (not a field: equality and hash ignore it)


@lru_cache(maxsize=1)
def _plan_received(route):
    """The Track of an unpickled ``route``, kept for the next equal one this process receives:
    a cluster's worker unpickles its own copy of the run's route with every segment (the track
    is not pickled: 63 MB for 30 days), and planning it again was a twentieth of a segment's
    work. A route made in this process plans its own, kept with it alone."""
    return _Planner(route).run()


@dataclass(frozen=True)
class LegEnd:
    """Where a leg's sailing began and ended on the plan: ``leg`` its index in Route.legs,
    ``t_sail`` and ``t_end`` s, ``azimuth`` rad at t_sail, ``distance`` m sailed from t_sail
    (on the ellipsoid), ``waypoint`` (lat, lon) rad or None."""

    leg: int
    t_sail: float
    t_end: float
    azimuth: float
    distance: float
    waypoint: tuple | None


class Track:
    """The realized path: knots (L, 3) of lat, lon, psi (rad, unwrapped) at t = (j - PAD_S) KNOT_S,
    the height ``height`` m, and the ends on the plan of the legs the run completes (``legs``, LegEnd). ``Track.still``:
    the path that stays at one point with heading 0 (the still base)."""

    def __init__(self, knots, height, legs=()):
        self.knots = knots
        self.height = float(height)
        self.legs = tuple(legs)

    @classmethod
    def still(cls, lat, lon, h):
        return cls(np.array([[lat, lon, 0.0]]), h)

    def window(self, t_lo, t_hi):
        """(j0, y, m): the knots covering [t_lo, t_hi] s with SPLINE_MARGIN either side, from knot
        j0 (at t = j0 KNOT_S), and their spline's second derivatives."""
        j0 = math.floor(t_lo / KNOT_S) - SPLINE_MARGIN
        j1 = math.ceil(t_hi / KNOT_S) + SPLINE_MARGIN
        if len(self.knots) == 1:
            y = np.repeat(self.knots, j1 - j0 + 1, axis=0)
        else:
            a, b = j0 + PAD_S, j1 + PAD_S
            if a < 0 or b >= len(self.knots):
                raise ValueError(f"the track covers t in [{-PAD_S}, {len(self.knots) - 1 - PAD_S}] s, not [{t_lo}, {t_hi}]")
            y = self.knots[a:b + 1]
        return j0, y, spline.second_derivatives(y, KNOT_S)

    def distance(self, t):
        """The distance sailed (m) from t = 0 at times t (n,) s: the chords between the knots
        summed (short of the arcs in turns by s^3 / 24 r^2, 1e-4 m a knot at 16 kn and 1 deg/s;
        2e-6 of the distance over tests/test_route.py's hour of turns), and linear between them:
        the gravity disturbance's argument (sim.gravity_disturbance)."""
        t = np.asarray(t, float)
        if len(self.knots) == 1 or t.size == 0:
            return np.zeros(t.shape)
        x = t / KNOT_S + PAD_S
        # the knots around x only (the same intervals and arithmetic as the whole track's: a
        # chunk's 20 s, not 2.6 million knots converted for 30 days)
        a = min(max(math.floor(x.min()), 0), len(self.knots) - 1)
        b = min(max(math.floor(x.max()) + 2, a + 2), len(self.knots))
        return np.interp(x, np.arange(a, b, dtype=float), self._sailed[a:b]) - self._sailed[PAD_S]

    @cached_property
    def _sailed(self):
        lat, lon = self.knots[:, 0], self.knots[:, 1]
        mid = 0.5 * (lat[1:] + lat[:-1])
        r_m, r_n = earth.radii(mid)
        step = np.hypot(np.diff(lat) * (r_m + self.height), np.diff(lon) * (r_n + self.height) * np.cos(mid))
        return np.concatenate([[0.0], np.cumsum(step)])

    def at(self, t):
        """The path's (lat, lon, psi), their first and second derivatives at times t (n,) s:
        three (n, 3) arrays."""
        t = np.asarray(t, float)
        j0, y, m = self.window(t.min(), t.max())
        u = t / KNOT_S - j0
        k = np.minimum(np.floor(u).astype(np.int64), len(y) - 2)
        u = ((u - k) * KNOT_S)[:, None]
        h = KNOT_S
        mk, m1 = m[k], m[k + 1]
        dm = (m1 - mk) / h
        b = (y[k + 1] - y[k]) / h - h * (2.0 * mk + m1) / 6.0
        return y[k] + u * (b + u * (0.5 * mk + u * dm / 6.0)), b + u * (mk + 0.5 * u * dm), mk + u * dm


@dataclass
class DeckMotion:
    """The deck frame's motion at n time points: ``table`` (n, 19), whose columns are, in d unless
    said: 0-2 ``w_id`` its inertial rate, 3-5 ``al_id`` the rate's derivative (in d), 6-8 ``f0``
    the path point's specific force, 9, 10 ``cos_psi``, ``sin_psi``, 11-13 ``w_ed`` its rate
    relative to the Earth, 14-16 ``lat``, ``lon``, ``psi`` rad, 17, 18 the path point's east and
    north velocity, m/s (``vel_n`` (n, 3) with up 0). The names are views of the columns."""

    table: np.ndarray

    w_id = property(lambda self: self.table[:, 0:3])
    al_id = property(lambda self: self.table[:, 3:6])
    f0 = property(lambda self: self.table[:, 6:9])
    cos_psi = property(lambda self: self.table[:, 9])
    sin_psi = property(lambda self: self.table[:, 10])
    w_ed = property(lambda self: self.table[:, 11:14])
    lat = property(lambda self: self.table[:, 14])
    lon = property(lambda self: self.table[:, 15])
    psi = property(lambda self: self.table[:, 16])

    @property
    def vel_n(self):
        return np.column_stack([self.table[:, 17], self.table[:, 18], np.zeros(len(self.table))])


def deck_motion(track, t):
    """The DeckMotion at times t (n,) s, from the track's spline, exact for it (_deck_rows)."""
    t = np.ascontiguousarray(t, float)
    j0, y, m = track.window(t.min(), t.max())
    out = np.empty((len(t), 19))
    _deck_rows(y, m, float(j0), t, track.height, out)
    return DeckMotion(out)


@numba.njit(cache=True, nogil=True)
def _deck_rows(y, m, j0, t, h, out):
    """Rows of DeckMotion.table at times t (s) from the path's spline (y, m) of knots from j0:

        v_E = lon' (N + h) cos(lat),  v_N = lat' (M + h),  v_U = 0, and their derivatives
        (dN/dlat = N e^2 sin cos / w^2, dM/dlat = 3 M e^2 sin cos / w^2, w^2 = 1 - e^2 sin^2)
        f0^n = dv_n/dt + (2 w_ie^n + w_en^n) x v_n - g_n(lat, h)      (the navigation equation)
        u = w_ie^n + w_en^n = (-lat', (W + lon') cos(lat), (W + lon') sin(lat))
        w_id^d = C_dn u + (0, 0, -psi'),   al_id^d = C_dn u' - w_nd^d x C_dn u + (0, 0, -psi'')
        w_ed^d = C_dn w_en^n + (0, 0, -psi')
    with C_dn the turn about up by -psi: (x, y) = (c E - s N, s E + c N), w_nd^d = (0, 0, -psi')."""
    q, qd, qdd = np.empty(3), np.empty(3), np.empty(3)
    W = earth.OMEGA_IE
    for r in range(t.shape[0]):
        x = t[r] / KNOT_S - j0
        k = min(int(math.floor(x)), y.shape[0] - 2)
        spline.evaluate(y, m, KNOT_S, k, (x - k) * KNOT_S, q, qd, qdd)
        lat, lon, psi = q[0], q[1], q[2]
        lat1, lon1, psi1 = qd[0], qd[1], qd[2]
        lat2, lon2, psi2 = qdd[0], qdd[1], qdd[2]
        sl, cl, c, s = math.sin(lat), math.cos(lat), math.cos(psi), math.sin(psi)
        r_m, r_n = earth.radii(lat)
        w2 = 1.0 - earth.E2 * sl * sl
        dn, dm = r_n * earth.E2 * sl * cl / w2, 3.0 * r_m * earth.E2 * sl * cl / w2
        v_e, v_n = lon1 * (r_n + h) * cl, lat1 * (r_m + h)
        a_e = lon2 * (r_n + h) * cl + lon1 * lat1 * (dn * cl - (r_n + h) * sl)
        a_n = lat2 * (r_m + h) + lat1 * lat1 * dm
        oy, oz = (2.0 * W + lon1) * cl, (2.0 * W + lon1) * sl        # 2 w_ie + w_en (its E is -lat')
        f_e, f_n, f_u = a_e - oz * v_n, a_n + oz * v_e, -lat1 * v_n - oy * v_e + earth.gravity(lat, h)
        u_e, u_n, u_u = -lat1, (W + lon1) * cl, (W + lon1) * sl
        du_e, du_n, du_u = -lat2, lon2 * cl - (W + lon1) * sl * lat1, lon2 * sl + (W + lon1) * cl * lat1
        wx, wy = c * u_e - s * u_n, s * u_e + c * u_n
        o = out[r]
        o[0], o[1], o[2] = wx, wy, u_u - psi1
        o[3], o[4], o[5] = c * du_e - s * du_n - psi1 * wy, s * du_e + c * du_n + psi1 * wx, du_u - psi2
        o[6], o[7], o[8] = c * f_e - s * f_n, s * f_e + c * f_n, f_u
        o[9], o[10] = c, s
        o[11], o[12], o[13] = -c * lat1 - s * lon1 * cl, -s * lat1 + c * lon1 * cl, lon1 * sl - psi1
        o[14], o[15], o[16], o[17], o[18] = lat, lon, psi, v_e, v_n


# -- planning ---------------------------------------------------------------------------------

HOLD, SPEED, TURN = 0, 1, 2           # a phase's profile: constant speed, a speed change, a turn


@numba.njit(cache=True, inline="always")
def _smooth_step(u):
    """S(u) = u - sin(2 pi u) / (2 pi) on [0, 1]: 0 to 1, S' = S'' = 0 at both ends."""
    return u - math.sin(2.0 * math.pi * u) / (2.0 * math.pi)


@numba.njit(cache=True, inline="always")
def _profile(kind, p, tau):
    """(V m/s, r rad/s) at tau s into a phase of ``kind`` with parameters p = (V0, dV, T, r_peak,
    T_ramp, T_hold): SPEED V0 + dV S(tau / T); TURN at V0 the rate r_peak S(tau / T_ramp), held
    for T_hold, then ramped down alike; HOLD V0."""
    if kind == SPEED:
        return p[0] + p[1] * _smooth_step(min(max(tau / p[2], 0.0), 1.0)), 0.0
    if kind == TURN:
        if tau < p[4]:
            return p[0], p[3] * _smooth_step(max(tau, 0.0) / p[4])
        if tau < p[4] + p[5]:
            return p[0], p[3]
        return p[0], p[3] * (1.0 - _smooth_step(min((tau - p[4] - p[5]) / p[4], 1.0)))
    return p[0], 0.0


@numba.njit(cache=True, inline="always")
def _rate(y, V, r):
    """d/dt (lat, lon, a) of the ship at y = (lat, lon, a) sailing at V over the ellipsoid with
    the turn rate r."""
    sl, cl = math.sin(y[0]), math.cos(y[0])
    w = math.sqrt(1.0 - earth.E2 * sl * sl)
    r_n = earth.A / w
    r_m = r_n * (1.0 - earth.E2) / (w * w)
    dlon = V * math.sin(y[2]) / (r_n * cl)
    return V * math.cos(y[2]) / r_m, dlon, dlon * sl + r


@numba.njit(cache=True, nogil=True)
def _integrate(y, t_a, t_b, kind, p, knots, j_first, lat_max):
    """Integrate y = (lat, lon, a) (3,) in place from t_a to t_b (s) through a phase of ``kind``
    (p its parameters, tau = t - t_a; _profile), RK4 in steps that land on every whole KNOT_S,
    writing y at knot j (t = j KNOT_S) into knots[j - j_first] when that row exists (knots of no
    rows: a trial). Returns the largest |lat| reached (stops once beyond lat_max)."""
    t = t_a
    top = abs(y[0])
    k1, k2, k3, k4, z = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    while t < t_b:
        j = math.floor(t / KNOT_S) + 1                # the next knot after t
        t1 = min(j * KNOT_S, t_b)
        dt = t1 - t
        for stage in range(4):
            if stage == 0:
                tau, src, f = t - t_a, y, k1
            elif stage == 1:
                tau, f = t + 0.5 * dt - t_a, k2
                for i in range(3):
                    z[i] = y[i] + 0.5 * dt * k1[i]
                src = z
            elif stage == 2:
                tau, f = t + 0.5 * dt - t_a, k3
                for i in range(3):
                    z[i] = y[i] + 0.5 * dt * k2[i]
                src = z
            else:
                tau, f = t1 - t_a, k4
                for i in range(3):
                    z[i] = y[i] + dt * k3[i]
                src = z
            V, r = _profile(kind, p, tau)
            f[0], f[1], f[2] = _rate(src, V, r)
        for i in range(3):
            y[i] += dt * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0
        t = t1
        top = max(top, abs(y[0]))
        if top > lat_max:
            return top
        if t1 == j * KNOT_S and 0 <= j - j_first < knots.shape[0]:
            for i in range(3):
                knots[j - j_first, i] = y[i]
    return top


class _Planner:
    """Plans a Route's path (the module docstring) into a Track."""

    def __init__(self, route):
        self.r = route
        self.stop = route.end + PAD_S * KNOT_S               # plan until here
        self.knots = np.empty((int(round(self.stop / KNOT_S)) + PAD_S + 1, 3))
        self.y = np.array([route.latitude, route.longitude, route.heading])
        self.knots[0] = self.y
        self.t = -PAD_S * KNOT_S
        self.V = 0.0
        self.leg = None                                      # the leg being planned, for a refusal
        self.ends = []

    def run(self):
        self._phase(HOLD, (0.0, 0.0, 1.0, 0.0, 1.0, 0.0), self.r.depart - self.t)
        i = 0
        while self.t < self.stop:
            if i == len(self.r.legs) and not self.r.repeat:
                self._phase(HOLD, (self.V, 0.0, 1.0, 0.0, 1.0, 0.0), self.stop - self.t)
                break
            self.leg = i % len(self.r.legs)
            self._sail_leg(self.r.legs[self.leg])
            i += 1
        return Track(self.knots, self.r.height, self.ends)

    def _phase(self, kind, p, duration, trial=False):
        """Integrate a phase of ``duration`` s from the current state (kept unless ``trial``);
        returns the state after it (3,)."""
        y = self.y.copy()
        end = self.t + duration if trial else min(self.t + duration, self.stop)
        knots = np.empty((0, 3)) if trial else self.knots
        top = _integrate(y, self.t, end, kind, np.array(p, float), knots, -PAD_S, MAX_LAT)
        if top > MAX_LAT:
            self._refuse(f"reaches latitude {math.copysign(top, y[0]) / units.DEG:.1f} deg: the route must stay within "
                         f"+-{MAX_LAT / units.DEG:g} deg (the model's validity; a pole cannot be crossed)")
        if not trial:
            self.y, self.t = y, end
        return y

    def _refuse(self, msg, sub=None):
        key = "route" if self.leg is None else f"route.legs[{self.leg}]"
        fail(self.r.source, key if sub is None else f"{key}.{sub}", msg)

    def _speed_change(self, speed):
        if speed != self.V:
            dv = speed - self.V
            self._phase(SPEED, (self.V, dv, 2.0 * abs(dv) / self.r.accel, 0.0, 1.0, 0.0), 2.0 * abs(dv) / self.r.accel)
            self.V = speed

    def _turn(self, angle, trial=False):
        """Turn by ``angle`` rad (signed, clockwise positive); returns the state after it."""
        ramp = 2.0 * self.r.turn_rate / self.r.turn_accel        # S' peaks at 2: the heading acceleration's peak
        peak = self.r.turn_rate if abs(angle) >= self.r.turn_rate * ramp else abs(angle) / ramp
        if angle == 0.0:
            return self.y.copy()
        hold = max(abs(angle) / peak - ramp, 0.0)
        return self._phase(TURN, (self.V, 0.0, 1.0, math.copysign(peak, angle), ramp, hold), 2.0 * ramp + hold, trial)

    def _sail_leg(self, leg):
        t_start = self.t
        self._speed_change(leg.speed)
        if leg.waypoint is None:
            self._turn(self._aim_course(leg.course))
            sail = leg.duration - (self.t - t_start)
            if sail < 0.0:
                self._refuse(f"= {leg.duration / units.HOUR:g} is shorter than the leg's speed change and turn "
                             f"({(self.t - t_start) / units.HOUR:.3g} h)", "course.duration_h")
            self._sail(sail, None)
            return
        target = self._aim(leg.waypoint)
        self._turn(target)
        inv = self._inverse(leg.waypoint)
        self._within(leg.waypoint)
        self._sail(inv["s12"] / leg.speed, leg.waypoint)

    def _sail(self, duration, waypoint):
        t_sail, azimuth = self.t, self.y[2]
        self._phase(HOLD, (self.V, 0.0, 1.0, 0.0, 1.0, 0.0), duration)
        if t_sail + duration <= self.r.end:                  # the legs the run completes
            self.ends.append(LegEnd(self.leg, t_sail, t_sail + duration, float(azimuth), self.V * duration, waypoint))

    def _within(self, waypoint):
        """Refuse a geodesic to ``waypoint`` that leaves the validity, wherever the run ends: its
        largest |lat| from VERTEX_SAMPLES points along it (between them the latitude is within
        (s / 2 VERTEX_SAMPLES)^2 / 2 R of its peak, 0.002 deg over 6000 km)."""
        line = Geodesic.WGS84.InverseLine(self.y[0] / units.DEG, self.y[1] / units.DEG,
                                          waypoint[0] / units.DEG, waypoint[1] / units.DEG)
        top = max(abs(line.Position(line.s13 * i / VERTEX_SAMPLES)["lat2"]) for i in range(VERTEX_SAMPLES + 1))
        if top > MAX_LAT / units.DEG:
            self._refuse(f"its geodesic reaches latitude {top:.1f} deg: the route must stay within "
                         f"+-{MAX_LAT / units.DEG:g} deg (the model's validity; a pole cannot be crossed)", "waypoint")

    def _inverse(self, waypoint):
        return Geodesic.WGS84.Inverse(self.y[0] / units.DEG, self.y[1] / units.DEG,
                                      waypoint[0] / units.DEG, waypoint[1] / units.DEG)

    def _aim_course(self, course):
        """The turn (rad) after which the ship heads at the azimuth ``course``: the geodesic's
        own turning during the turn (sin(lat) dlon/dt) taken out by iteration."""
        angle = wrap_angle(course - self.y[2])
        for _ in range(TURN_ITERATIONS):
            after = self._turn(angle, trial=True)
            miss = wrap_angle(course - after[2])
            if abs(miss) < TURN_TOLERANCE:
                return angle
            angle += miss
        self._refuse("cannot be turned to: the turn onto it does not converge", "course")

    def _aim(self, waypoint):
        """The turn (rad) after which the ship heads along the geodesic to ``waypoint``: the
        azimuth from where the turn ends, iterated (the turn moves the ship)."""
        start = self.y.copy()
        angle = wrap_angle(self._inverse(waypoint)["azi1"] * units.DEG - start[2])
        for _ in range(TURN_ITERATIONS):
            after = self._turn(angle, trial=True)
            saved, self.y = self.y, after
            inv = self._inverse(waypoint)
            self.y = saved
            miss = wrap_angle(inv["azi1"] * units.DEG - after[2])
            if inv["s12"] < 2.0 * self.V / self.r.turn_rate:          # two turn radii
                self._refuse(f"is {inv['s12']:.0f} m from where the turn onto it ends: too close to turn to", "waypoint")
            if abs(miss) < TURN_TOLERANCE:
                return angle
            angle += miss
        self._refuse("cannot be turned to: the turn onto its geodesic does not converge (too close)", "waypoint")
