"""Aiding sensors: a speed log and a GNSS receiver, measured from the truth with their errors.

Both sample at IMU epochs: a sensor of rate r measures at every p-th epoch, p = imu_rate / r (a
whole number, checked with the scenario), from epoch 0 on; sample j is at epoch j p, and every
random draw of sample j is row j of the term's own stream (rotsins_mj.noise.RandomStream(seed,
"aiding.<sensor>.<term>")), so the draws do not depend on the chunking and leave the IMU's
streams (and bytes) as they are. They measure at the IMU sensor site, from the Truth chunk
(vel_enu, q_nb, lla): on a still base the log reads minus the current and GNSS the site.

Speed log (series "log", k = 2: forward, lateral = the b-frame's y and x, m/s): the water speed,
the site's velocity over ground less the sea current c (east, north; horizontal), resolved in the
b-frame, with a scale error, a bias and white noise:

    w_b = C_bn (v_enu - (c_e, c_n, 0)),   log = (1 + s) (w_b,y, w_b,x) + bias + noise
    c(t) = c0 + GM(t)   c0 constant, GM a first-order Gauss-Markov process per component

GNSS (series "gnss_pos", k = 3: latitude, longitude rad, ellipsoidal height m; "gnss_vel", k = 3:
ENU m/s), one receiver, the two series at the same epochs: position = truth + (white + slow)
error drawn in metres north, east, up (the slow error a Gauss-Markov process per axis) and
converted with the meridian and prime-vertical radii at the truth (earth.radii); velocity =
truth + white noise. During an outage (start, duration) of the run's time (t = epoch /
imu_rate, from t = 0, the self-alignment's included) both series are not valid, their value NaN.

Each series' ``sigma`` is the 1-sigma of its random error per column: the log's noise; GNSS's
position sqrt(white^2 + slow^2) in metres north, east, up (for the columns latitude, longitude,
height); its velocity's white noise east, north, up. The realized errors (measured less true, the
value's units; NaN where not valid) and the log's current are recorded per measurement.
"""

from dataclasses import dataclass

import numpy as np

from .. import earth, units
from ..chunks import AidingSeries
from ..keys import Key, ListOf, OptionalTable, fail
from ..noise import GaussMarkov, RandomStream
from ..rotations import quat_to_dcm

_RATE = Key(float, 1.0, lo=0.0, lo_open=True, hi=2000.0, doc="output rate, Hz: the IMU rate must be a whole multiple of it")
_TAU = dict(lo=0.0, lo_open=True, hi=1e7)

LOG = {
    "rate_hz": _RATE,
    "scale_ppm": Key(float, 0.0, lo=-1e5, hi=1e5, doc="scale-factor error of both axes, ppm (1 % = 10000 ppm)"),
    "bias_mps": ListOf(item=Key(float, lo=-10.0, hi=10.0), default=[0.0, 0.0], min_len=2, max_len=2,
                       doc="constant bias, forward and lateral, m/s"),
    "noise_mps": Key(float, 0.0, lo=0.0, hi=10.0, doc="white noise 1-sigma per measurement, each axis, m/s"),
    "current_mps": ListOf(item=Key(float, lo=-10.0, hi=10.0), default=[0.0, 0.0], min_len=2, max_len=2,
                          doc="constant sea current, east and north, m/s"),
    "current_variation_mps": Key(float, 0.0, lo=0.0, hi=10.0,
                                 doc="1-sigma Gauss-Markov variation of each current component about it, m/s"),
    "current_tau_s": Key(float, 3600.0, **_TAU, doc="its correlation time, s"),
}
GNSS = {
    "rate_hz": _RATE,
    "horizontal_noise_m": Key(float, 0.0, lo=0.0, hi=1000.0, doc="white position noise 1-sigma, north and east each, m"),
    "vertical_noise_m": Key(float, 0.0, lo=0.0, hi=1000.0, doc="white height noise 1-sigma, m"),
    "slow_horizontal_m": Key(float, 0.0, lo=0.0, hi=1000.0,
                             doc="1-sigma Gauss-Markov position error, north and east each, m"),
    "slow_vertical_m": Key(float, 0.0, lo=0.0, hi=1000.0, doc="1-sigma Gauss-Markov height error, m"),
    "slow_tau_s": Key(float, 600.0, **_TAU, doc="its correlation time, s"),
    "horizontal_velocity_noise_mps": Key(float, 0.0, lo=0.0, hi=100.0,
                                         doc="white velocity noise 1-sigma, east and north each, m/s"),
    "vertical_velocity_noise_mps": Key(float, 0.0, lo=0.0, hi=100.0, doc="white vertical velocity noise 1-sigma, m/s"),
    "outages": ListOf(table={"start_s": Key(float, lo=0.0, doc="start, s of the run's time"),
                             "duration_s": Key(float, lo=0.0, lo_open=True, doc="duration, s")},
                      default=[], max_len=256, doc="no fix from start_s for duration_s, each within the run"),
}
#: The scenario's [aiding] table: each sensor's table present when the scenario has that sensor.
SCHEMA = OptionalTable({"log": OptionalTable(LOG, doc="a speed log (absent: none)"),
                        "gnss": OptionalTable(GNSS, doc="a GNSS receiver (absent: none)")},
                       doc="aiding sensors (absent: none)")

#: The series each sensor gives: name -> (width k, value units, sigma units, column names), and
#: their realized terms: "<series>/<term>" -> (units, column names), as the dataset stores them
#: (io.dataset_format) and the exports name them.
SERIES = {"log": (2, "m/s (forward, lateral)", "m/s", ("forward", "lateral")),
          "gnss_pos": (3, "rad, rad, m", "m (north, east, up)", ("lat", "lon", "h")),
          "gnss_vel": (3, "m/s (E, N, U)", "m/s (E, N, U)", ("e", "n", "u"))}
TERMS = {"log/error": ("m/s", ("forward", "lateral")), "log/current": ("m/s (E, N)", ("e", "n")),
         "gnss_pos/error": ("rad, rad, m", ("lat", "lon", "h")), "gnss_vel/error": ("m/s", ("e", "n", "u"))}
_SENSOR_SERIES = {"log": ("log",), "gnss": ("gnss_pos", "gnss_vel")}


def check(src, tables, duration, imu_rate):
    """Refuse, in one line, what the schema alone cannot: a rate the IMU rate is no whole
    multiple of, an outage outside the run of ``duration`` s."""
    for sensor, t in tables.items():
        p = imu_rate / t["rate_hz"]
        if abs(p - round(p)) > 1e-9 * p or round(p) < 1:
            fail(src, f"aiding.{sensor}.rate_hz", f"= {t['rate_hz']:g}: allowed rates.imu_hz ({imu_rate}) divided by a "
                                                 "whole number (e.g. 1, 10, 20)")
    for i, o in enumerate(tables.get("gnss", {}).get("outages", [])):
        key = f"aiding.gnss.outages[{i}]"
        if o["start_s"] >= duration:
            fail(src, key + ".start_s", f"= {o['start_s']:g} is out of range: allowed [0, {duration:g}) (the run's time, s)")
        if o["start_s"] + o["duration_s"] > duration:
            fail(src, key + ".duration_s", f"= {o['duration_s']:g} is out of range: allowed (0, "
                                           f"{duration - o['start_s']:g}] (the outage ends within the run of {duration:g} s)")


def series_of(tables, imu_rate, n):
    """The series the sensors of resolved [aiding] ``tables`` give over a run of n IMU intervals
    (epochs 0 .. n): name -> (rows m, width k)."""
    return {name: (n // int(round(imu_rate / t["rate_hz"])) + 1, SERIES[name][0])
            for sensor, t in tables.items() for name in _SENSOR_SERIES[sensor]}


class _Sampler:
    """The samples of one sensor (every p-th IMU epoch) that fall on a Truth chunk."""

    def __init__(self, p):
        self.p = p

    def rows(self, truth):
        """(sample indices j (m,), their rows in ``truth`` (m,))."""
        e0, p = truth.i0, self.p
        j = np.arange(-(-e0 // p), (e0 + len(truth) - 1) // p + 1)
        return j, j * p - e0


def _white(stream, sigma, j):
    """White noise (m, dim) of 1-sigma ``sigma`` (dim,) at samples j (consecutive), nothing drawn
    where sigma is zero."""
    sigma = np.asarray(sigma, float)
    if not len(j) or not sigma.any():
        return np.zeros((len(j), len(sigma)))
    return sigma * stream.normal(int(j[0]), len(j))


@dataclass(frozen=True)
class LogSpec:
    """A speed log in SI: rate (Hz), scale (1), bias (2,) m/s, noise m/s, current (2,) E, N m/s,
    its Gauss-Markov variation m/s and correlation time s."""

    rate: float
    scale: float
    bias: np.ndarray
    noise: float
    current: np.ndarray
    variation: float
    tau: float

    @classmethod
    def from_table(cls, t, exact=False):
        """The spec of a resolved [aiding.log]; ``exact``: every sensor error zero (the current stays: it is
        the sea's, not the log's)."""
        k = 0.0 if exact else 1.0
        return cls(t["rate_hz"], k * t["scale_ppm"] * units.PPM, k * np.array(t["bias_mps"], float), k * t["noise_mps"],
                   np.array(t["current_mps"], float), t["current_variation_mps"], t["current_tau_s"])


class SpeedLog:
    """The streaming speed log: ``measure(truth)`` at its samples on a Truth chunk (call with
    consecutive chunks)."""

    def __init__(self, spec, seed, imu_rate):
        self.spec, self.sampler = spec, _Sampler(int(round(imu_rate / spec.rate)))
        self.noise = RandomStream(seed, "aiding.log.noise", dim=2)
        self.current = GaussMarkov(RandomStream(seed, "aiding.log.current", dim=2), spec.variation, spec.tau,
                                   1.0 / spec.rate)

    def measure(self, truth):
        """{"log": AidingSeries}, {"log/error": (m, 2), "log/current": (m, 2)} at the chunk's samples."""
        s = self.spec
        j, rows = self.sampler.rows(truth)
        current = s.current + (self.current.next(int(j[0]), len(j)) if len(j) else np.zeros((0, 2)))
        water = truth.vel_enu[rows] - np.column_stack([current, np.zeros(len(j))])
        w_b = np.einsum("mji,mj->mi", quat_to_dcm(truth.q_nb[rows]), water)      # C_bn w = C_nb^T w
        true = w_b[:, [1, 0]]
        value = (1.0 + s.scale) * true + s.bias + _white(self.noise, [s.noise] * 2, j)
        series = AidingSeries(j * self.sampler.p, value, np.full(2, s.noise), np.ones(len(j), bool))
        return {"log": series}, {"log/error": value - true, "log/current": current}


@dataclass(frozen=True)
class GnssSpec:
    """A GNSS receiver in SI: rate (Hz); white position noise (3,) and slow error (3,) 1-sigma m
    north, east, up, its correlation time s; white velocity noise (3,) east, north, up m/s;
    outages ((start, duration), ...) s."""

    rate: float
    noise: np.ndarray
    slow: np.ndarray
    tau: float
    velocity_noise: np.ndarray
    outages: tuple

    @classmethod
    def from_table(cls, t, exact=False):
        """The spec of a resolved [aiding.gnss]; ``exact``: every error zero (the outages stay)."""
        k = 0.0 if exact else 1.0
        h, v = t["horizontal_noise_m"], t["vertical_noise_m"]
        sh, sv = t["slow_horizontal_m"], t["slow_vertical_m"]
        vh, vv = t["horizontal_velocity_noise_mps"], t["vertical_velocity_noise_mps"]
        return cls(t["rate_hz"], k * np.array([h, h, v]), k * np.array([sh, sh, sv]), t["slow_tau_s"],
                   k * np.array([vh, vh, vv]), tuple((o["start_s"], o["duration_s"]) for o in t["outages"]))

    def sigma(self):
        """1-sigma of gnss_pos (m north, east, up) and of gnss_vel (m/s east, north, up)."""
        return np.hypot(self.noise, self.slow), self.velocity_noise.copy()


class Gnss:
    """The streaming GNSS receiver: ``measure(truth)`` at its samples on a Truth chunk (call with
    consecutive chunks)."""

    def __init__(self, spec, seed, imu_rate):
        self.spec, self.imu_rate = spec, imu_rate
        self.sampler = _Sampler(int(round(imu_rate / spec.rate)))
        self.noise = RandomStream(seed, "aiding.gnss.position_noise")
        self.slow = GaussMarkov(RandomStream(seed, "aiding.gnss.slow"), spec.slow, spec.tau, 1.0 / spec.rate)
        self.velocity_noise = RandomStream(seed, "aiding.gnss.velocity_noise")

    def valid(self, epochs):
        """(m,) bool: no outage holds the epochs' times."""
        t = np.asarray(epochs) / self.imu_rate
        out = np.zeros(len(t), bool)
        for start, dur in self.spec.outages:
            out |= (t >= start) & (t < start + dur)
        return ~out

    def measure(self, truth):
        """{"gnss_pos", "gnss_vel": AidingSeries}, {"gnss_pos/error", "gnss_vel/error": (m, 3)}."""
        s = self.spec
        j, rows = self.sampler.rows(truth)
        slow = self.slow.next(int(j[0]), len(j)) if len(j) else np.zeros((0, 3))
        neu = _white(self.noise, s.noise, j) + slow
        lla = truth.lla[rows]
        r_m, r_n = earth.radii(lla[:, 0])
        d_pos = np.column_stack([neu[:, 0] / (r_m + lla[:, 2]), neu[:, 1] / ((r_n + lla[:, 2]) * np.cos(lla[:, 0])),
                                 neu[:, 2]])
        d_vel = _white(self.velocity_noise, s.velocity_noise, j)
        epochs = j * self.sampler.p
        valid = self.valid(epochs)
        d_pos[~valid], d_vel[~valid] = np.nan, np.nan
        pos_sigma, vel_sigma = s.sigma()
        series = {"gnss_pos": AidingSeries(epochs, lla + d_pos, pos_sigma, valid),
                  "gnss_vel": AidingSeries(epochs, truth.vel_enu[rows] + d_vel, vel_sigma, valid.copy())}
        return series, {"gnss_pos/error": d_pos, "gnss_vel/error": d_vel}


class AidingSensors:
    """A run's aiding sensors, from the scenario's resolved [aiding] tables (``tables``: sensor
    name -> table; empty: none), drawing from ``seed``; ``exact``: their errors zero."""

    def __init__(self, tables, seed, imu_rate, exact=False):
        self.tables = dict(tables)
        self.imu_rate = imu_rate
        self.sensors = {}
        if "log" in tables:
            self.sensors["log"] = SpeedLog(LogSpec.from_table(tables["log"], exact), seed, imu_rate)
        if "gnss" in tables:
            self.sensors["gnss"] = Gnss(GnssSpec.from_table(tables["gnss"], exact), seed, imu_rate)

    def series(self, n):
        """The series the sensors give over a run of n IMU intervals: name -> (rows m, width k)."""
        return series_of(self.tables, self.imu_rate, n)

    def sigmas(self):
        """Each series' sigma (k,), as its AidingSeries carry it."""
        out = {}
        if "log" in self.sensors:
            out["log"] = np.full(2, self.sensors["log"].spec.noise)
        if "gnss" in self.sensors:
            out["gnss_pos"], out["gnss_vel"] = self.sensors["gnss"].spec.sigma()
        return out

    def measure(self, truth):
        """({series name: AidingSeries}, {"aiding/<series>/<term>": (m, width)}) at a Truth chunk's
        epochs (consecutive chunks)."""
        series, realized = {}, {}
        for sensor in self.sensors.values():
            s, r = sensor.measure(truth)
            series.update(s)
            realized.update({f"aiding/{k}": v for k, v in r.items()})
        return series, realized
