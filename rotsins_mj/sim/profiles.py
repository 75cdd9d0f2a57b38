"""Motion references as functions of absolute time: swing-table profiles and turntable schedules.

Every profile returns the reference angle (rad) and rate (rad/s) for an array of times (s); the
servos of the MJCF model track them. Being functions of time only (no state), they can be
evaluated for any chunk of the run in any order.
"""

import math
from dataclasses import dataclass

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def smoothstep(t, duration):
    """Quintic ramp 0 -> 1 over [0, duration] and its derivative (1/s) at time t (s): zero slope
    and curvature at both ends, so a profile multiplied by it starts without kicking the servos."""
    if duration <= 0.0:
        return 1.0, 0.0
    s = min(max(t / duration, 0.0), 1.0)
    return s**3 * (10.0 - 15.0 * s + 6.0 * s * s), 30.0 * s * s * (1.0 - s) ** 2 / duration


@dataclass(frozen=True)
class Sinusoid:
    """One component of a swing profile: amplitude (rad), period (s), phase (rad)."""

    amplitude: float
    period: float
    phase: float


@dataclass(frozen=True)
class SwingProfile:
    """Sum of sinusoids times a smooth start ramp, for one swing-table axis."""

    components: tuple[Sinusoid, ...] = ()
    ramp: float = 0.0

    def __post_init__(self):
        c = self.components
        object.__setattr__(self, "_table", np.array([[x.amplitude, 2.0 * np.pi / x.period, x.phase] for x in c],
                                                    dtype=float).reshape(len(c), 3))

    def __call__(self, t):
        """Reference (angle, rate) at times t (s)."""
        t = np.asarray(t, float)
        angle, rate = np.empty_like(t), np.empty_like(t)
        _swing(t.ravel(), self._table, self.ramp, angle.reshape(-1), rate.reshape(-1))
        return angle, rate

    def at_steps(self, k0, n, step_rate, angle, rate):
        """Reference (angle, rate) at t = k / step_rate for the steps k = k0 .. k0 + n - 1, into
        the arrays angle and rate (n,) (views into the physics' controls, say): each sine and
        cosine is evaluated at every ANCHOR-th step of the run and carried between by the exact
        rotation of one step (four products), so the values are a function of k alone; they
        differ from __call__'s by the recurrence's rounding over at most ANCHOR steps (1e-13 of
        the amplitude) and by the rounding of w t in __call__ itself (1e-11 rad at 24 h)."""
        _swing_steps(int(k0), n, float(step_rate), self._table, self.ramp, angle, rate)


@numba.njit(cache=True, inline="always")
def _value(table, sn, cs, t, ramp):
    """(angle, rate) at time t from each component's sin and cos of (w t + phase): the ramp
    times sum A sin, and its derivative; table rows (A, w, phase)."""
    s = ds = 0.0
    for c in range(table.shape[0]):
        s += table[c, 0] * sn[c]
        ds += table[c, 0] * table[c, 1] * cs[c]
    r, dr = smoothstep(t, ramp)
    return r * s, dr * s + r * ds


@numba.njit(cache=True, nogil=True)
def _swing(t, table, ramp, angle, rate):
    """_value at arbitrary times t, each sine and cosine evaluated directly."""
    m = table.shape[0]
    sn, cs = np.empty(m), np.empty(m)
    for i in range(t.shape[0]):
        for c in range(m):
            x = table[c, 1] * t[i] + table[c, 2]
            sn[c], cs[c] = math.sin(x), math.cos(x)
        angle[i], rate[i] = _value(table, sn, cs, t[i], ramp)


ANCHOR = 1000      # steps between exact evaluations in SwingProfile.at_steps


@numba.njit(cache=True, nogil=True)
def _swing_steps(k0, n, step_rate, table, ramp, angle, rate):
    """_swing at t = k / step_rate, k = k0 .. k0 + n - 1, by the anchored recurrence (at_steps):
    from the anchor at or before k0, (s, c) <- (s C + c S, c C - s S) with C, S = cos, sin(w / rate)."""
    m = table.shape[0]
    sn, cs, C, S = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    for c in range(m):
        C[c], S[c] = math.cos(table[c, 1] / step_rate), math.sin(table[c, 1] / step_rate)
    k = k0 - k0 % ANCHOR
    while True:
        if k % ANCHOR == 0:
            for c in range(m):
                x = table[c, 1] * (k / step_rate) + table[c, 2]
                sn[c], cs[c] = math.sin(x), math.cos(x)
        if k >= k0:
            i = k - k0
            angle[i], rate[i] = _value(table, sn, cs, k / step_rate, ramp)
            if i == n - 1:
                return
        for c in range(m):
            sn[c], cs[c] = sn[c] * C[c] + cs[c] * S[c], cs[c] * C[c] - sn[c] * S[c]
        k += 1


@numba.njit(cache=True, inline="always")
def _move_shape(distance, rate, accel):
    """Rest-to-rest move of ``distance`` (rad) at most ``rate`` (rad/s), peak acceleration
    ``accel`` (rad/s^2), with raised-cosine rate ramps (the acceleration continuous and bounded):
    its peak rate, ramp time and cruise time (s)."""
    d = abs(distance)
    peak = min(rate, math.sqrt(2.0 * accel * d / math.pi))
    ramp = math.pi * peak / (2.0 * accel)
    cruise = max(d / peak - ramp, 0.0) if peak > 0 else 0.0
    return peak, ramp, cruise


@numba.njit(cache=True, inline="always")
def _move_at(tau, peak, ramp, cruise):
    """Angle (rad) and rate (rad/s) of a positive move of that shape tau s after its start."""
    tau = min(max(tau, 0.0), 2.0 * ramp + cruise)
    if tau < ramp:                                      # accelerating
        x = math.pi * tau / ramp
        return 0.5 * peak * (tau - ramp / math.pi * math.sin(x)), 0.5 * peak * (1.0 - math.cos(x))
    if tau <= ramp + cruise:                            # cruising
        return 0.5 * peak * ramp + peak * (tau - ramp), peak
    x = math.pi * (2.0 * ramp + cruise - tau) / ramp    # decelerating: the ramp's mirror image
    left = 0.5 * peak * ((2.0 * ramp + cruise - tau) - ramp / math.pi * math.sin(x))
    return peak * (ramp + cruise) - left, 0.5 * peak * (1.0 - math.cos(x))


@numba.njit(cache=True, nogil=True)
def _schedule(t, segments, cycle, net, angle, rate):
    """TurntableSchedule at times t (s) into angle, rate; rows of ``segments`` (start, duration,
    angle at the start, distance, peak, ramp, cruise), a dwell having distance 0; each whole
    cycle before t adds the cycle's ``net`` rotation (rad)."""
    j = 0
    for i in range(t.shape[0]):
        tc = t[i] % cycle
        k = round((t[i] - tc) / cycle)                  # the whole cycles before t
        if not (segments[j, 0] <= tc < segments[j, 0] + segments[j, 1]):    # consecutive times: the same one mostly
            j = 0
            while j < segments.shape[0] - 1 and tc >= segments[j, 0] + segments[j, 1]:
                j += 1
        start, _, a, dist, peak, ramp, cruise = segments[j]
        a = a + k * net
        if dist == 0.0:
            angle[i], rate[i] = a, 0.0
        else:
            da, r = _move_at(tc - start, peak, ramp, cruise)
            sign = 1.0 if dist > 0 else -1.0
            angle[i], rate[i] = a + sign * da, sign * r


@dataclass(frozen=True)
class Step:
    """One step of a turntable schedule: a rest-to-rest turn of ``angle`` (rad, signed) about
    ``axis`` (a name of the model's turntable axes) at most ``rate`` (rad/s) with raised-cosine rate
    ramps of peak acceleration ``accel`` (rad/s^2), after a dwell of ``before`` and followed by one
    of ``after`` (s); the other axes hold meanwhile."""

    angle: float
    rate: float
    accel: float
    before: float = 0.0
    after: float = 0.0
    axis: str = "z"


class AxisSchedule:
    """One axis's part of a TurntableSchedule: its angle (rad) and rate (rad/s) against time,
    from its segments (rows of start, duration, angle at the start, distance, peak rate, ramp,
    cruise; a dwell has distance 0; none: parked at ``start``) in a cycle of ``cycle`` s whose
    ``net`` turn (rad) accumulates; ``rate`` is its fastest step's (0 parked)."""

    def __init__(self, start, segments, cycle, net, rate):
        self.start, self.cycle, self.net, self.rate = start, cycle, net, rate
        self._segments = np.array(segments, dtype=float).reshape(len(segments), 7)

    def __call__(self, t):
        """Reference (angle, rate) at times t (s), each of t's shape."""
        t = np.asarray(t, float)
        angle, rate = np.empty_like(t), np.empty_like(t)
        self._into(t.ravel(), angle.reshape(-1), rate.reshape(-1))
        return angle, rate

    def at_steps(self, k0, n, step_rate, angle, rate):
        """Reference (angle, rate) at t = k / step_rate for the steps k = k0 .. k0 + n - 1, into
        the arrays angle and rate (n,) (views into the physics' controls, say)."""
        self._into(np.arange(k0, k0 + n) / step_rate, angle, rate)

    def _into(self, t, angle, rate):
        if len(self._segments) == 0:
            angle[:], rate[:] = self.start, 0.0
        else:
            _schedule(t, self._segments, self.cycle, self.net, angle, rate)


@dataclass(frozen=True)
class TurntableSchedule:
    """A periodic turntable schedule: its steps in order from the ``start`` angle (rad) of the
    first axis (the others start at 0), repeated for the run (like PSINS's rotation tables), for a
    turntable of ``axes`` (names, outer to inner: the model's, sim.model.Rig.turntable_axes). A
    step turns its axis while the others hold. Each axis's net rotation over a cycle (the sum of
    its steps' angles) accumulates: a single step of 360 deg with no dwell is a unidirectional
    rotation that stops once a turn (a continuous one would be a cruise that never ends). No
    steps: parked at ``start``. :meth:`visiting` builds the shorthands of the scenario file
    (parked, reversal, positions) as steps about z; ``axis(j)`` is axis j's AxisSchedule.
    """

    start: float
    steps: tuple[Step, ...] = ()
    axes: tuple[str, ...] = ("z",)

    @classmethod
    def visiting(cls, angles, rate=0.0, accel=0.0, dwell=0.0, axes=("z",)):
        """Dwell at each of ``angles`` (rad) of the z axis in turn, then move to the next, the last
        returning to the first: moves by the plain difference of consecutive angles, so [0, 180,
        270, 90] deg moves +180, +90, -180, -90 and a cycle has no net rotation. One angle is
        parked there; the reversal is [0, span] with no dwell. ``axes`` the turntable's (the first
        z: the shorthands' axis starts at angles[0])."""
        n = len(angles)
        steps = tuple(Step(angles[(i + 1) % n] - angles[i], rate, accel, before=dwell) for i in range(n if n > 1 else 0))
        return cls(angles[0], steps, axes)

    @property
    def rate(self):
        """The fastest step's rate (rad/s; 0 parked): the schedule's rotation rate."""
        return max((st.rate for st in self.steps), default=0.0)

    def __post_init__(self):
        unknown = [st.axis for st in self.steps if st.axis not in self.axes]
        if unknown:
            raise ValueError(f"a step about axis {unknown[0]!r}: the turntable's axes are {self.axes}")
        object.__setattr__(self, "_axes", tuple(self._axis(a, self.start if j == 0 else 0.0)
                                                for j, a in enumerate(self.axes)))
        object.__setattr__(self, "cycle", self._axes[0].cycle)
        object.__setattr__(self, "net", np.array([ax.net for ax in self._axes]))       # (k,) rad per cycle

    def _axis(self, name, start):
        """The AxisSchedule of axis ``name`` from ``start``: each step a dwell, a move and a dwell
        if it turns this axis, one dwell of its whole time if it turns another."""
        segs, t, a = [], 0.0, start
        for st in self.steps:
            peak, ramp, cruise = _move_shape(st.angle, st.rate, st.accel)
            if st.axis != name:                         # the slot's end summed as the moving axis sums it
                end = t + st.before if st.before > 0 else t
                end = end + 2.0 * ramp + cruise
                end = end + st.after if st.after > 0 else end
                segs.append((t, end - t, a, 0.0, 0.0, 0.0, 0.0))
                t = end
                continue
            if st.before > 0:
                segs.append((t, st.before, a, 0.0, 0.0, 0.0, 0.0))
                t += st.before
            segs.append((t, 2.0 * ramp + cruise, a, st.angle, peak, ramp, cruise))
            t, a = t + 2.0 * ramp + cruise, a + st.angle
            if st.after > 0:
                segs.append((t, st.after, a, 0.0, 0.0, 0.0, 0.0))
                t += st.after
        mine = [st.rate for st in self.steps if st.axis == name]
        return AxisSchedule(start, segs if mine else [], t, a - start, max(mine, default=0.0))

    def axis(self, j):
        """Axis j's AxisSchedule (j in the order of ``axes``)."""
        return self._axes[j]

    def __call__(self, t):
        """Reference (angle, rate) at times t (s), each of shape t.shape + (k,): axis j in column j."""
        refs = [ax(t) for ax in self._axes]
        return np.stack([r[0] for r in refs], -1), np.stack([r[1] for r in refs], -1)
