"""Measurement errors: ideal stream -> measured stream, with every realized error term recorded.

Gyro and accelerometer triads (s-frame, increments x over one IMU interval T):

    y = M u + k_asym |u| + k2 (u / T)^2 T + b T + w,   then quantized with the residual carried
    M = I + diag(k) + N        k scale factor, N the off-diagonal non-orthogonality/misalignment
    b = b_fixed + b_GM(t) + b_RW(t)   b_fixed = constant + turn-on (drawn once per run)
    w = white increment noise, std N_w sqrt(T) (angle / velocity random walk)
    k2 the accelerometers' quadratic (g-squared) term per axis, s^2/m (the gyros' is zero)
    u[k] = (1 - a) x[k] + a x[k-1], a = tau / T: the accelerometers lag the gyros by tau
           (0 <= tau < T), the increment they give for interval k covering [t_k - tau,
           t_{k+1} - tau] (exact for a force linear in t; the run's first interval has none
           before it: its own, the block at rest before t = 0)

M, k_asym and k2 are the typed [errors] values plus the unit's draws (sensors.unit: one IMU as
built, drawn from its own seed); tau is the unit's. The accelerometers' increments x come from
the ideal IMU at each one's own point (sim.ideal_imu), the lever arms recorded with the rest.

Encoder (rotor angle): sampled at ``rate_hz`` (from ``sample_offset_ms``; by default at every IMU
epoch), measured = true(t_s - latency) + offset + sum_k A_k sin(k alpha + phi_k) + white noise
(one draw per sample), quantized to 2 pi / 2^bits. At each IMU epoch the schemes get the latest
sample (held): what a navigator has in real time, where interpolating to the epoch would need the
sample after it. A turntable of several axes has one encoder per axis, all of the one
``[errors.encoder]`` data sheet (the systematic terms of each axis's own angle), each drawing its
own noise (rotsins_mj.noise.axis_term: the outer axis the single-axis turntable's draws). Per-axis
tables are not offered: the encoders of a dual-axis table are one part, and a study of one
axis's encoder alone is a sweep of a model with the other axis parked; a sweep key per axis
would double the [errors] schema and its switches for a case no study needs yet.

Errors that enter the physics (turntable rate instability, axis wobble) are in
:mod:`rotsins_mj.sim.disturbances`. Every term draws from its own stream (:mod:`rotsins_mj.noise`), so a
term switched off leaves the others' realizations unchanged. The scenario's ``[errors]`` tables
are in engineering units; conversion is here, with :mod:`rotsins_mj.units`, once.
"""

import copy
import math
from dataclasses import dataclass, replace

import numba
import numpy as np

from .. import units
from ..chunks import Increments, MeasuredChunk
from ..noise import GaussMarkov, RandomWalk, RandomStream, axis_term
from ..keys import Axes, Key, ListOf
from .aiding import AidingSensors
from .unit import Unit, deviation_matrix

_MISALIGN = ListOf(item=Key(float, lo=-3600.0, hi=3600.0), default=[0.0] * 6, min_len=6, max_len=6,
                   doc="non-orthogonality and misalignment, off-diagonals xy, xz, yx, yz, zx, zy, arcsec")
_TAU = Key(float, 3600.0, lo=0.0, lo_open=True, hi=1e7, doc="bias instability correlation time, s")

GYRO = {
    "bias_dph": Axes(0.0, -100.0, 100.0, "constant drift, deg/h"),
    "turnon_dph": Key(float, 0.0, lo=0.0, hi=100.0, doc="1-sigma turn-on drift drawn per run, deg/h"),
    "instability_dph": Key(float, 0.0, lo=0.0, hi=100.0, doc="1-sigma Gauss-Markov bias instability, deg/h"),
    "instability_tau_s": _TAU,
    "rrw_dph_per_sqrth": Key(float, 0.0, lo=0.0, hi=100.0, doc="rate random walk, deg/h/sqrt(h)"),
    "arw_dpsh": Key(float, 0.0, lo=0.0, hi=10.0, doc="angle random walk, deg/sqrt(h)"),
    "scale_ppm": Axes(0.0, -1e5, 1e5, "scale-factor error, ppm"),
    "scale_asym_ppm": Axes(0.0, -1e5, 1e5, "asymmetric scale-factor error, ppm"),
    "misalignment_arcsec": _MISALIGN,
    "quantum_arcsec": Key(float, 0.0, lo=0.0, hi=100.0, doc="angle per output pulse (RLG 0.466), 0 = none"),
}
ACCEL = {
    "bias_ug": Axes(0.0, -1e5, 1e5, "constant bias, micro-g"),
    "turnon_ug": Key(float, 0.0, lo=0.0, hi=1e5, doc="1-sigma turn-on bias drawn per run, micro-g"),
    "instability_ug": Key(float, 0.0, lo=0.0, hi=1e5, doc="1-sigma Gauss-Markov bias instability, micro-g"),
    "instability_tau_s": _TAU,
    "random_walk_ug_per_sqrth": Key(float, 0.0, lo=0.0, hi=1e5, doc="acceleration random walk, micro-g/sqrt(h)"),
    "vrw_ug_per_sqrthz": Key(float, 0.0, lo=0.0, hi=1e5, doc="velocity random walk, micro-g/sqrt(Hz)"),
    "scale_ppm": Axes(0.0, -1e5, 1e5, "scale-factor error, ppm"),
    "scale_asym_ppm": Axes(0.0, -1e5, 1e5, "asymmetric scale-factor error, ppm"),
    "misalignment_arcsec": _MISALIGN,
    "quadratic_ug_per_g2": Axes(0.0, -1e5, 1e5, "quadratic (g-squared) term, micro-g/g^2"),
    "quantum_mmps": Key(float, 0.0, lo=0.0, hi=100.0, doc="velocity per output pulse, mm/s, 0 = none"),
}
ENCODER = {
    "offset_arcsec": Key(float, 0.0, lo=-3600.0, hi=3600.0, doc="constant offset, arcsec"),
    "harmonics": ListOf(table={"order": Key(int, lo=1, hi=64), "amplitude_arcsec": Key(float, lo=0.0, hi=3600.0),
                               "phase_deg": Key(float, 0.0, lo=-360.0, hi=360.0)}, default=[], max_len=8,
                        doc="harmonics A sin(k alpha + phase) of the rotor angle alpha: order k, amplitude arcsec, phase deg"),
    "noise_arcsec": Key(float, 0.0, lo=0.0, hi=3600.0, doc="white noise 1-sigma, arcsec"),
    "bits": Key(int, 0, lo=0, hi=32, doc="resolution in bits per revolution, 0 = none"),
    "latency_ms": Key(float, 0.0, lo=0.0, hi=100.0, doc="latency of the reading against the IMU epoch, ms"),
    "rate_hz": Key(float, math.inf, lo=0.0, lo_open=True,
                   doc="sampling rate of the angle, Hz, at most the IMU rate; inf = a reading at every IMU epoch"),
    "sample_offset_ms": Key(float, 0.0, lo=0.0, hi=1000.0, doc="time of the first sample after t = 0, ms, less than one sample period"),
    "fail_after_s": Key(float, -1.0, lo=-1.0, hi=1e7, doc="the encoder gives no reading after this time, s; -1 = never"),
}
TURNTABLE = {
    "rate_instability_dps": Key(float, 0.0, lo=0.0, hi=1.0, doc="1-sigma rate instability while rotating, deg/s"),
    "rate_instability_tau_s": Key(float, 10.0, lo=0.0, lo_open=True, hi=1e5, doc="its correlation time, s"),
    "hold_tau_s": Key(float, 100.0, lo=0.0, lo_open=True, hi=1e6, doc="position-loop time constant that bounds the angle wander, s"),
    "wobble_arcsec": Key(float, 0.0, lo=0.0, hi=3600.0, doc="axis wobble: tilt of the IMU on the rotor, arcsec"),
    "wobble_phase_deg": Key(float, 0.0, lo=-360.0, hi=360.0, doc="direction of that tilt in the rotor frame, deg"),
}

#: Term names that ``errors.off`` (and ``--off``) switch off, and the keys each one zeroes.
TERMS = {
    **{f"gyro.{t}": ("gyro", keys) for t, keys in {
        "bias": ["bias_dph"], "turnon": ["turnon_dph"], "instability": ["instability_dph"],
        "rrw": ["rrw_dph_per_sqrth"], "arw": ["arw_dpsh"], "scale": ["scale_ppm"],
        "scale_asym": ["scale_asym_ppm"], "misalignment": ["misalignment_arcsec"],
        "quantization": ["quantum_arcsec"]}.items()},
    **{f"accel.{t}": ("accel", keys) for t, keys in {
        "bias": ["bias_ug"], "turnon": ["turnon_ug"], "instability": ["instability_ug"],
        "random_walk": ["random_walk_ug_per_sqrth"], "vrw": ["vrw_ug_per_sqrthz"], "scale": ["scale_ppm"],
        "scale_asym": ["scale_asym_ppm"], "misalignment": ["misalignment_arcsec"],
        "quadratic": ["quadratic_ug_per_g2"], "quantization": ["quantum_mmps"]}.items()},
    **{f"encoder.{t}": ("encoder", keys) for t, keys in {
        "offset": ["offset_arcsec"], "harmonics": ["harmonics"], "noise": ["noise_arcsec"],
        "quantization": ["bits"], "latency": ["latency_ms"], "sampling": ["rate_hz", "sample_offset_ms"]}.items()},
    "turntable.rate_instability": ("turntable", ["rate_instability_dps"]),
    "turntable.wobble": ("turntable", ["wobble_arcsec"]),
}

#: The realized errors a run records, each named once with its SI unit per triad (gyro, accel):
#: SensorErrors.measure's ``realized`` holds "<triad>/<series>" (per interval) and ENCODER_ERROR
#: (per epoch, a column per turntable axis), SensorErrors.per_run "<triad>/<constant>" (per run:
#: CONSTANTS name -> (shape, units per triad), None for a triad without it: the accelerometers'
#: quadratic term, their true lever arms (3, 3) m, row i accelerometer i from the IMU site in s,
#: and their time skew). The dataset's errors/ group (io.dataset_format.LAYOUT), its writer,
#: reader and the exports are built from these.
TRIADS = ("gyro", "accel")
SERIES = {"bias": ("rad/s", "m/s^2"), "white": ("rad", "m/s"), "quantization": ("rad", "m/s")}
CONSTANTS = {"matrix": ((3, 3), ("1", "1")), "scale_asym": ((3,), ("1", "1")), "bias_fixed": ((3,), ("rad/s", "m/s^2")),
             "quadratic": ((3,), (None, "s^2/m")), "lever_arms": ((3, 3), (None, "m")), "time_skew": ((), (None, "s"))}
ENCODER_ERROR = "encoder/error"

SCHEMA = {"gyro": GYRO, "accel": ACCEL, "encoder": ENCODER, "turntable": TURNTABLE,
          "off": ListOf(item=Key(str, choices=tuple(TERMS)), default=[], max_len=len(TERMS),
                        doc="error terms switched off")}


def switched_off(resolved, off):
    """A copy of a resolved ``[errors]`` table with the named terms (or all, off="all") zeroed
    (the encoder's sampling: a reading at every IMU epoch)."""
    r = copy.deepcopy(resolved)
    names = TERMS if off == "all" else list(off) + list(r.get("off", []))
    for name in names:
        group, keys = TERMS[name]
        for k in keys:
            v = r[group][k]
            r[group][k] = ([] if k == "harmonics" else math.inf if k == "rate_hz" else
                           [0.0] * len(v) if isinstance(v, list) else type(v)(0))
    return r


def _matrix(scale, misalignment):
    """I + diag(scale) + off-diagonals [xy, xz, yx, yz, zx, zy] (element M[i, j] couples input j into axis i)."""
    return np.eye(3) + deviation_matrix(scale, misalignment)


@dataclass(frozen=True)
class TriadSpec:
    """One sensor triad's error parameters in SI (rate units: rad/s for gyros, m/s^2 for accelerometers)."""

    bias: np.ndarray            # constant, (3,)
    turnon: float               # 1-sigma per run
    instability: float          # Gauss-Markov 1-sigma
    instability_tau: float      # s
    random_walk: float          # per sqrt(s)
    white: float                # increment noise density: rad/sqrt(s) or m/s/sqrt(s)
    matrix: np.ndarray          # (3, 3)
    scale_asym: np.ndarray      # (3,)
    quantum: float              # rad or m/s per pulse, 0 = none
    quadratic: np.ndarray       # (3,) s^2/m (s/rad for gyros: zero)

    @classmethod
    def gyro(cls, g):
        return cls(np.array(g["bias_dph"]) * units.DEG_PER_H, g["turnon_dph"] * units.DEG_PER_H,
                   g["instability_dph"] * units.DEG_PER_H, g["instability_tau_s"],
                   g["rrw_dph_per_sqrth"] * units.DEG_PER_H_PER_SQRT_H, g["arw_dpsh"] * units.DEG_PER_SQRT_H,
                   _matrix(np.array(g["scale_ppm"]) * units.PPM, np.array(g["misalignment_arcsec"]) * units.ARCSEC),
                   np.array(g["scale_asym_ppm"]) * units.PPM, g["quantum_arcsec"] * units.ARCSEC, np.zeros(3))

    @classmethod
    def accel(cls, a):
        return cls(np.array(a["bias_ug"]) * units.MICRO_G, a["turnon_ug"] * units.MICRO_G,
                   a["instability_ug"] * units.MICRO_G, a["instability_tau_s"],
                   a["random_walk_ug_per_sqrth"] * units.MICRO_G_PER_SQRT_H,
                   a["vrw_ug_per_sqrthz"] * units.MICRO_G_PER_SQRT_HZ,
                   _matrix(np.array(a["scale_ppm"]) * units.PPM, np.array(a["misalignment_arcsec"]) * units.ARCSEC),
                   np.array(a["scale_asym_ppm"]) * units.PPM, a["quantum_mmps"] * units.MM_PER_S,
                   np.array(a["quadratic_ug_per_g2"]) * units.MICRO_G_PER_G2)

    def with_unit(self, matrix, scale_asym, quadratic=None):
        """The spec with a unit's drawn deviations (sensors.unit.Unit) added: matrix (3, 3),
        scale_asym (3,), quadratic (3,) (None: none, the gyros')."""
        return replace(self, matrix=self.matrix + matrix, scale_asym=self.scale_asym + scale_asym,
                       quadratic=self.quadratic if quadratic is None else self.quadratic + quadratic)


class Triad:
    """A streaming error model of one triad; ``apply`` takes consecutive chunks of ideal increments."""

    def __init__(self, spec, name, seed, period, skew=0.0):
        """``skew`` (s, below ``period``): the triad lags the gyros by that much (the time skew)."""
        self.spec, self.T = spec, period
        self.a = skew / period
        self.last = None                             # (3,) the previous interval's ideal increment
        self.bias_fixed = spec.bias + spec.turnon * RandomStream(seed, f"{name}.turnon").normal(0, 1)[0]
        self.gm = GaussMarkov(RandomStream(seed, f"{name}.instability"), spec.instability, spec.instability_tau, period)
        self.rw = RandomWalk(RandomStream(seed, f"{name}.random_walk"), spec.random_walk, period)
        self.white = RandomStream(seed, f"{name}.white")
        self.residual = np.zeros(3)

    def apply(self, i0, x):
        """Measured increments for ideal ones x (n, 3) over intervals i0 .. (consecutive calls); and
        the realized terms: bias (n, 3) rate, white (n, 3) increment noise, quantization (n, 3)
        output minus unquantized."""
        s, n = self.spec, len(x)
        x = np.ascontiguousarray(x, float)
        if self.a:
            before = np.concatenate([[x[0] if self.last is None else self.last], x[:-1]])
            self.last = x[-1].copy()
            x = (1.0 - self.a) * x + self.a * before
        bias = self.bias_fixed + self.gm.next(i0, n) + self.rw.next(i0, n)
        white = s.white * np.sqrt(self.T) * self.white.normal(i0, n) if s.white else np.zeros((n, 3))
        y, q = np.empty((n, 3)), np.empty((n, 3))
        _sense(x, s.matrix, s.scale_asym, s.quadratic, bias, self.T, white, s.quantum, self.residual, y, q)
        return y, dict(zip(SERIES, (bias, white, q)))


@numba.njit(cache=True, nogil=True)
def _sense(x, M, asym, quad, bias, T, white, quantum, residual, y, q):
    """One triad's output for ideal increments x (n, 3): M x + asym |x| + quad x^2 / T + bias T +
    white per row;
    with a quantum, whole pulses of it, the running sum's residual (3,) carried from call to call
    (updated in place); q gets the output minus the unquantized value."""
    total = np.zeros(3)                          # the running sum of this call's unquantized output
    pulses = np.zeros(3)
    for k in range(x.shape[0]):
        for i in range(3):
            v = (M[i, 0] * x[k, 0] + M[i, 1] * x[k, 1] + M[i, 2] * x[k, 2]) + asym[i] * abs(x[k, i]) \
                + quad[i] * (x[k, i] * x[k, i] / T) + bias[k, i] * T + white[k, i]
            if quantum > 0:
                total[i] += v
                p = np.rint((residual[i] + total[i]) / quantum)
                y[k, i] = (p - pulses[i]) * quantum
                pulses[i] = p
                q[k, i] = y[k, i] - v
            else:
                y[k, i], q[k, i] = v, 0.0
    if quantum > 0:
        for i in range(3):
            residual[i] = residual[i] + total[i] - pulses[i] * quantum


@dataclass(frozen=True)
class EncoderSpec:
    """An encoder's error parameters in SI: the [errors.encoder] table converted once.

    offset (rad); harmonics ((order k, amplitude rad, phase rad), ...) of A sin(k alpha + phase);
    noise (rad, white 1-sigma per sample); quantum (rad per count, 0 = none); latency (s);
    sample_period (s, None: a reading at every IMU epoch) and sample_offset (s, the first sample
    after t = 0); fail_after (s, None: never). The defaults are an encoder without error."""

    offset: float = 0.0
    harmonics: tuple = ()
    noise: float = 0.0
    quantum: float = 0.0
    latency: float = 0.0
    sample_period: float | None = None
    sample_offset: float = 0.0
    fail_after: float | None = None

    @classmethod
    def from_table(cls, e):
        """The spec of a resolved [errors.encoder] table (engineering units)."""
        return cls(e["offset_arcsec"] * units.ARCSEC,
                   tuple((h["order"], h["amplitude_arcsec"] * units.ARCSEC, h["phase_deg"] * units.DEG)
                         for h in e["harmonics"]),
                   e["noise_arcsec"] * units.ARCSEC, 2.0 * np.pi / 2 ** e["bits"] if e["bits"] else 0.0,
                   e["latency_ms"] * 1e-3, None if math.isinf(e["rate_hz"]) else 1.0 / e["rate_hz"],
                   e["sample_offset_ms"] * 1e-3, None if e["fail_after_s"] < 0 else e["fail_after_s"])


def held_sample(epochs, period, dt, first):
    """The latest encoder sample at IMU epochs (``period`` apart; samples every ``dt`` from
    ``first``, s): (its index j, -1 before the first sample; its age at the epoch, s)."""
    t = np.asarray(epochs) * period
    j = np.floor((t - first) / dt + 1e-9)
    return j, t - (first + j * dt)


class Encoder:
    """Streaming encoder model of one turntable axis: its rotor angle as read at each IMU epoch,
    for an EncoderSpec ``spec``; ``term`` names its noise stream."""

    def __init__(self, spec, seed, period, term="encoder.noise"):
        self.offset, self.harmonics, self.noise, self.quantum = spec.offset, spec.harmonics, spec.noise, spec.quantum
        self.lag = spec.latency / period                  # in IMU periods
        self.period = period
        self.sample = None if spec.sample_period is None else (spec.sample_period, spec.sample_offset)
        hold = 0.0 if self.sample is None else self.sample[0] / period
        self.keep = int(np.ceil(self.lag + hold)) + 4      # epochs of history the oldest reading needs
        self.stream = RandomStream(seed, term, dim=1)
        self.fail_epoch = None if spec.fail_after is None else int(np.ceil(spec.fail_after / period))
        self.history = None                               # angles of the last epochs, for the latency

    def read(self, i0, angle):
        """Measured angle (n,) rad at epochs i0 .. for true angles ``angle`` (n,) at those epochs;
        NaN where the encoder has failed."""
        n = len(angle)
        keep = self.keep
        if self.history is None:                           # before t = 0 the rotor is at rest
            self.history = np.full(keep, angle[0])
        a = np.concatenate([self.history, angle])
        self.history = a[-keep:]
        lag, draw = self.lag, np.arange(i0, i0 + n)        # draw: the index of each reading's noise
        if self.sample is not None:                        # the latest sample, taken `age` before the epoch
            j, age = held_sample(draw, self.period, *self.sample)
            lag = lag + age / self.period
            draw = (j + 1).astype(np.int64)                # j = -1: the rotor at rest before the first sample
        if np.any(lag > 0):
            # imported here, not at the top: 0.5 s of start-up for terms most runs leave off
            from scipy.interpolate import CubicSpline
            x = np.arange(len(a), dtype=float)
            lagged = CubicSpline(x, a)(x[keep:] - lag)
        else:
            lagged = angle
        m = lagged + self.offset
        if self.noise:                                     # switched off: nothing to draw
            m = m + self.noise * self.stream.normal(int(draw[0]), int(draw[-1] - draw[0]) + 1)[draw - draw[0], 0]
        for k, amp, ph in self.harmonics:
            m = m + amp * np.sin(k * lagged + ph)
        if self.quantum:
            m = np.round(m / self.quantum) * self.quantum
        if self.fail_epoch is not None:
            m[np.arange(i0, i0 + n) >= self.fail_epoch] = np.nan
        return m


class SensorErrors:
    """All measurement errors of a run: gyro and accelerometer triads and an encoder on each of
    the turntable's ``axes`` (names, outer to inner), all of one EncoderSpec ``encoder``.

    ``resolved`` is the scenario's validated ``[errors]`` table (see :func:`switched_off`);
    ``unit`` (sensors.unit.Unit, default a perfect one) adds its drawn deviations and its time
    skew; ``lever_arms`` (3, 3) m, the accelerometers' true positions from the IMU site (the
    ideal IMU's, default zero: a point IMU), is recorded with the per-run errors; ``aiding`` (a
    sensors.aiding.AidingSensors, default none) measures the aiding sensors from the truth.
    """

    def __init__(self, resolved, seed, period, axes=("z",), unit=None, lever_arms=None, aiding=None):
        unit = Unit.perfect() if unit is None else unit
        if unit.time_skew >= period:
            raise ValueError(f"time skew {unit.time_skew:g} s: allowed below the IMU period {period:g} s")
        self.unit = unit
        self.lever_arms = np.zeros((3, 3)) if lever_arms is None else np.array(lever_arms, float).reshape(3, 3)
        self.gyro = Triad(TriadSpec.gyro(resolved["gyro"]).with_unit(unit.gyro_matrix, unit.gyro_scale_asym),
                          "gyro", seed, period)
        self.accel = Triad(TriadSpec.accel(resolved["accel"]).with_unit(unit.accel_matrix, unit.accel_scale_asym,
                                                                        unit.accel_quadratic),
                           "accel", seed, period, unit.time_skew)
        self.encoder = EncoderSpec.from_table(resolved["encoder"])
        self.encoders = [Encoder(self.encoder, seed, period, axis_term("encoder.noise", axes, j))
                         for j in range(len(axes))]
        self.aiding = AidingSensors({}, seed, 1.0 / period) if aiding is None else aiding

    def per_run(self):
        """The errors fixed for the whole run, for the dataset: "<triad>/<constant>" -> array (SI)."""
        values = {"matrix": lambda t: t.spec.matrix, "scale_asym": lambda t: t.spec.scale_asym,
                  "bias_fixed": lambda t: t.bias_fixed, "quadratic": lambda t: t.spec.quadratic,
                  "lever_arms": lambda t: self.lever_arms, "time_skew": lambda t: np.float64(self.unit.time_skew)}
        return {f"{name}/{k}": values[k](t) for i, (name, t) in enumerate(zip(TRIADS, (self.gyro, self.accel)))
                for k, (_, u) in CONSTANTS.items() if u[i] is not None}

    def measure(self, chunk):
        """One IdealChunk -> its MeasuredChunk, the realized terms recorded (the encoders' reading and
        error (n, k), a column per turntable axis; the aiding sensors' per measurement)."""
        dtheta, gyro = self.gyro.apply(chunk.imu.i0, chunk.imu.dtheta)
        dvel, accel = self.accel.apply(chunk.imu.i0, chunk.imu.dvel)
        angle = chunk.truth.turntable_angle
        encoder = np.stack([enc.read(chunk.truth.i0, angle[:, j]) for j, enc in enumerate(self.encoders)], -1)
        realized = {f"{name}/{k}": v for name, terms in zip(TRIADS, (gyro, accel)) for k, v in terms.items()}
        realized[ENCODER_ERROR] = encoder - chunk.truth.turntable_angle
        aiding, terms = self.aiding.measure(chunk.truth)
        realized.update(terms)
        return MeasuredChunk(chunk, Increments(chunk.imu.i0, dtheta, dvel), encoder, realized, aiding)
