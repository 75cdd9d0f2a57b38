"""The unit: one IMU as built, its manufacturing errors drawn once from the data sheet.

A navigation-grade IMU's scale factors, their asymmetry, its axes' misalignments, the
accelerometers' quadratic term, where each accelerometer really sits against the drawing, and
how far the accelerometers' sampling lags the gyros' differ from unit to unit. The data sheet
gives their 1-sigma (the scenario's ``[unit]`` table); a unit is one draw of them from its own
seed (``unit.seed``), separate from the run's noise seed: the same unit can be calibrated in one
run and navigated in another, each with its own noise.

The drawn deviations add to the typed ``[errors]`` values (sensors.error_models: the matrices
M = I + diag(scale) + off-diagonals of the typed values plus the unit's ``gyro_matrix``,
``accel_matrix``); the lever-arm deviation moves the accelerometers' true points (the ideal IMU
integrates each one's specific force there, sim.ideal_imu); the time skew delays the
accelerometers' sampling. Each term draws from its own stream ``noise.RandomStream(seed,
"unit.<term>")``, so a term of sigma 0 leaves the others' draws unchanged.
"""

from dataclasses import dataclass

import numpy as np

from .. import units
from ..keys import Key
from ..noise import RandomStream

_SIGMA = dict(lo=0.0, hi=1e5)

#: The scenario's [unit] table: the unit's seed and the data sheet's 1-sigma of each term.
SCHEMA = {
    "seed": Key(int, 0, lo=0, hi=2**63 - 1, doc="the unit's manufacturing draw, separate from the run's seed"),
    "gyro_scale_ppm": Key(float, 0.0, **_SIGMA, doc="1-sigma scale-factor error per gyro, ppm"),
    "gyro_scale_asym_ppm": Key(float, 0.0, **_SIGMA, doc="1-sigma asymmetric scale-factor error per gyro, ppm"),
    "gyro_misalignment_arcsec": Key(float, 0.0, lo=0.0, hi=3600.0, doc="1-sigma of each of the gyro triad's six "
                                                                        "off-diagonals, arcsec"),
    "accel_scale_ppm": Key(float, 0.0, **_SIGMA, doc="1-sigma scale-factor error per accelerometer, ppm"),
    "accel_scale_asym_ppm": Key(float, 0.0, **_SIGMA, doc="1-sigma asymmetric scale-factor error per "
                                                           "accelerometer, ppm"),
    "accel_misalignment_arcsec": Key(float, 0.0, lo=0.0, hi=3600.0, doc="1-sigma of each of the accelerometer "
                                                                         "triad's six off-diagonals, arcsec"),
    "accel_quadratic_ug_per_g2": Key(float, 0.0, **_SIGMA, doc="1-sigma quadratic term per accelerometer, "
                                                                "micro-g/g^2"),
    "lever_arm_mm": Key(float, 0.0, lo=0.0, hi=100.0, doc="1-sigma of each component of each accelerometer's "
                                                           "position against the drawing, mm"),
    "time_skew_ms": Key(float, 0.0, lo=0.0, hi=1000.0, doc="1-sigma of the accelerometers' sampling lag behind the "
                                                            "gyros (drawn as its magnitude, below one IMU period), ms"),
}


@dataclass(frozen=True)
class UnitSheet:
    """The data sheet in SI: 1-sigma of each term (scale factors 1, misalignments rad, the
    quadratic s^2/m, the lever arm m, the time skew s); the defaults a perfect unit's."""

    gyro_scale: float = 0.0
    gyro_scale_asym: float = 0.0
    gyro_misalignment: float = 0.0
    accel_scale: float = 0.0
    accel_scale_asym: float = 0.0
    accel_misalignment: float = 0.0
    accel_quadratic: float = 0.0
    lever_arm: float = 0.0
    time_skew: float = 0.0

    @classmethod
    def from_table(cls, t):
        """The sheet of a resolved [unit] table (engineering units)."""
        return cls(t["gyro_scale_ppm"] * units.PPM, t["gyro_scale_asym_ppm"] * units.PPM,
                   t["gyro_misalignment_arcsec"] * units.ARCSEC, t["accel_scale_ppm"] * units.PPM,
                   t["accel_scale_asym_ppm"] * units.PPM, t["accel_misalignment_arcsec"] * units.ARCSEC,
                   t["accel_quadratic_ug_per_g2"] * units.MICRO_G_PER_G2, t["lever_arm_mm"] * units.MM,
                   t["time_skew_ms"] * units.MS)


def deviation_matrix(scale, misalignment):
    """diag(scale) + off-diagonals [xy, xz, yx, yz, zx, zy] (3, 3): element [i, j] couples input j
    into axis i; the triad's matrix is I plus the sum of such deviations."""
    M = np.diag(np.asarray(scale, float))
    for (i, j), v in zip(((0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)), misalignment):
        M[i, j] = v
    return M


@dataclass(frozen=True)
class Unit:
    """One unit's drawn deviations from the drawing and the typed values, SI, s-frame.

    seed : its draw's seed; sheet : the UnitSheet drawn from.
    gyro_matrix, accel_matrix : (3, 3) deviations (diagonal: scale factor; off-diagonals:
        misalignment, as error_models' matrices), added to the typed matrices.
    gyro_scale_asym, accel_scale_asym : (3,) added to the typed asymmetries.
    accel_quadratic : (3,) s^2/m, added to the typed quadratic term.
    lever_deviation : (3, 3) m, row i: accelerometer i's true position less the drawing's, in s.
    time_skew : s, the accelerometers' sampling lag behind the gyros (>= 0).
    """

    seed: int
    sheet: UnitSheet
    gyro_matrix: np.ndarray
    gyro_scale_asym: np.ndarray
    accel_matrix: np.ndarray
    accel_scale_asym: np.ndarray
    accel_quadratic: np.ndarray
    lever_deviation: np.ndarray
    time_skew: float

    @classmethod
    def draw(cls, sheet, seed):
        """The unit of ``seed`` from ``sheet``: each term one draw of its own stream "unit.<term>"
        (a term of sigma 0 is zero, drawing nothing)."""

        def normal(term, sigma, dim=3):
            return sigma * RandomStream(seed, f"unit.{term}", dim=dim).first() if sigma else np.zeros(dim)

        s = sheet
        return cls(int(seed), s,
                   deviation_matrix(normal("gyro_scale", s.gyro_scale), normal("gyro_misalignment", s.gyro_misalignment, 6)),
                   normal("gyro_scale_asym", s.gyro_scale_asym),
                   deviation_matrix(normal("accel_scale", s.accel_scale),
                                    normal("accel_misalignment", s.accel_misalignment, 6)),
                   normal("accel_scale_asym", s.accel_scale_asym), normal("accel_quadratic", s.accel_quadratic),
                   normal("lever_arm", s.lever_arm, 9).reshape(3, 3), float(abs(normal("time_skew", s.time_skew, 1)[0])))

    @classmethod
    def from_table(cls, t):
        """The unit of a resolved [unit] table: its sheet drawn with its seed."""
        return cls.draw(UnitSheet.from_table(t), t["seed"])

    @classmethod
    def perfect(cls):
        """A unit as drawn and as typed: every deviation zero."""
        return cls.draw(UnitSheet(), 0)

    def __eq__(self, other):                 # element by element: the fields are arrays
        return isinstance(other, Unit) and self.seed == other.seed and self.sheet == other.sheet and all(
            np.array_equal(getattr(self, k), getattr(other, k)) for k in DRAWS)

    __hash__ = None

    def geometry(self):
        """The unit with no sensor error, its accelerometers where it has them (the lever-arm
        deviation kept): what an ideal run of it measures (every [errors] term off)."""
        z = Unit.perfect()
        return Unit(self.seed, self.sheet, z.gyro_matrix, z.gyro_scale_asym, z.accel_matrix, z.accel_scale_asym,
                    z.accel_quadratic, self.lever_deviation, 0.0)

    def draws(self):
        """The drawn deviations by name (SI), for the dataset's unit/ group: name -> array."""
        return {k: np.asarray(getattr(self, k), float) for k in DRAWS}


#: The Unit's drawn fields, their shapes and SI units, as the dataset's unit/ group stores them.
DRAWS = {"gyro_matrix": ((3, 3), "1"), "gyro_scale_asym": ((3,), "1"), "accel_matrix": ((3, 3), "1"),
         "accel_scale_asym": ((3,), "1"), "accel_quadratic": ((3,), "s^2/m"), "lever_deviation": ((3, 3), "m"),
         "time_skew": ((), "s")}
