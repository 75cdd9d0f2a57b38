"""What a navigation scheme is, and the registry the rest of the package iterates.

A scheme is a class, one module of :mod:`rotsins_mj.nav.schemes` each, decorated with
:func:`register`. It declares

- ``name`` (the key of its outputs everywhere: summary, dataset, viewer), ``description`` (one
  sentence for the report), ``colour`` (its curves and its ghost in the viewer), ``order`` (its
  column among the others);
- ``outputs``: the SchemeOutput fields it fills (the dataset's /nav/<name>/ arrays);
- the frame x it integrates, through ``frame_of_imu(encoder, axes)``: its attitude q_sx against
  the IMU frame s at epochs with the measured angles ``encoder`` (n, k) rad of the turntable's
  axes ``axes`` (their names, outer to inner: the model's), C_nx = C_ns C_sx, or None for the IMU
  frame itself; ``integrated_frame(out, truth, encoder)`` then gives its own attitude of that
  frame and the frame's truth (the true IMU turned by q_sx) at the Truth's epochs: the
  navigation proper without what lies between that frame and the vehicle (the mount's
  deflection, the encoder's error); ``frame(axes)`` names it in words;
- ``reset(i0, encoder)`` where the stream begins (epoch, measured angles (k,)), then
  ``resolve(imu, encoder)``: the measured Increments (s) resolved into the frame it integrates,
  given the encoder angles (n, k) at the intervals' end epochs (stateful: called on every
  interval in order; shorter than ``imu`` from the first interval it cannot resolve);
- how it is started: ``start(i0, q_nx, vel_enu, lla, encoder)`` takes its frame's estimated state
  at epoch i0 from its initialiser (:mod:`rotsins_mj.nav.initial`; a self-alignment runs on the
  resolved increments, so in the frame the scheme integrates) and the encoder's angle there;
- ``step(inc, encoder, height, vel_up)``: its resolved Increments over intervals, the encoder
  angles (n, k) rad at their end epochs, and the vertical channel's height (m) and vertical velocity
  (m/s) there, and ``feedback``: the damping network of its navigation mode (nav.damping.Damper,
  passed on to its Strapdown.step; None: free inertial); returns a SchemeOutput of those epochs
  (NaN beyond ``inc``'s);
- ``failed_at``: the epoch from which it could not navigate (its outputs NaN), or None;
- ``removed_rotation``: which turntable rotation the scheme takes out of the gyro data,
  "encoder", "commanded" or None (the linear model's drivers depend on it).
"""

from dataclasses import dataclass

import numpy as np

from ..refusal import UserError
from ..rotations import quat_mul

#: The fields a SchemeOutput can carry, with their trailing shape and units (dataset /nav arrays).
FIELDS = {"q_nb": ((4,), "1 (w, x, y, z)"), "vel_enu": ((3,), "m/s"), "lla": ((3,), "rad, rad, m"),
          "q_ns": ((4,), "1 (w, x, y, z)")}


@dataclass
class SchemeOutput:
    """A scheme's results at epochs i0 .. i0 + n - 1.

    q_nb : (n, 4) vehicle attitude, NaN where unavailable.
    q_ns : (n, 4) IMU attitude (for a scheme that integrates the IMU frame), or None.
    vel_enu : (n, 3) m/s; lla : (n, 3) rad, rad, m (NaN where the scheme cannot navigate).
    """

    i0: int
    q_nb: np.ndarray
    q_ns: np.ndarray | None
    vel_enu: np.ndarray
    lla: np.ndarray

    def __len__(self):
        return len(self.q_nb)

    @classmethod
    def unavailable(cls, i0, n, outputs):
        """NaN results at epochs i0 .. i0 + n - 1 for a scheme of ``outputs`` (not navigating yet,
        or no longer)."""
        nan = lambda w: np.full((n, w), np.nan)
        return cls(i0, nan(4), nan(4) if "q_ns" in outputs else None, nan(3), nan(3))

    def join(self, later):
        """This output followed by ``later``'s epochs."""
        cat = lambda a, b: None if a is None else np.concatenate([a, b])
        return SchemeOutput(self.i0, cat(self.q_nb, later.q_nb), cat(self.q_ns, later.q_ns),
                            cat(self.vel_enu, later.vel_enu), cat(self.lla, later.lla))


class Scheme:
    """The base of every scheme (see the module docstring for what a scheme declares)."""

    name = ""
    description = ""
    colour = "#000000"
    order = 0
    outputs = ("q_nb", "vel_enu", "lla")
    removed_rotation = None
    failed_at = None                 # the epoch from which the scheme could not navigate, or None

    def __init__(self, scenario):
        self.sc = scenario
        self.axes = scenario.turntable.axes           # the turntable's axes, outer to inner

    @staticmethod
    def frame(axes):
        """The frame it integrates in words (frame_of_imu), for a turntable of ``axes``."""
        return "s (the IMU)"

    @staticmethod
    def frame_of_imu(encoder, axes):
        """q_sx (n, 4) at the measured angles ``encoder`` (n, k) of the turntable ``axes``, or None:
        the IMU frame itself."""
        return None

    @classmethod
    def integrated_frame(cls, out, truth, encoder):
        """(its attitude of the frame it integrates, that frame's truth), each (n, 4), at the
        Truth's epochs; ``encoder`` (n, k) the measured angles there (NaN where there was no
        reading) of the Truth's turntable axes."""
        q_sx = cls.frame_of_imu(np.asarray(encoder, float), truth.axes)
        if q_sx is None:
            return out.q_ns, truth.q_ns
        return out.q_nb, quat_mul(truth.q_ns, q_sx)

    def reset(self, i0, encoder):
        """The stream begins at epoch i0, the measured angles there ``encoder`` (k,) rad."""

    def resolve(self, imu, encoder):
        """The increments in the frame integrated: the IMU's own."""
        return imu

    def start(self, i0, q_nx, vel_enu, lla, encoder):
        raise NotImplementedError

    def step(self, imu, encoder, height, vel_up, feedback=None):
        raise NotImplementedError


_REGISTRY = {}


def register(cls):
    """Class decorator: add a Scheme subclass to the registry under its ``name``."""
    if not cls.name or cls.name in _REGISTRY:
        raise ValueError(f"scheme {cls.__name__}: its name {cls.name!r} is empty or taken")
    if set(cls.outputs) - set(FIELDS):
        raise ValueError(f"scheme {cls.name}: unknown outputs {sorted(set(cls.outputs) - set(FIELDS))}")
    _REGISTRY[cls.name] = cls
    return cls


def registered():
    """{name: Scheme class} of every registered scheme, in column order."""
    return dict(sorted(_REGISTRY.items(), key=lambda kv: (kv[1].order, kv[0])))


def check_names(names):
    """The names, each checked to be a registered scheme; an unknown one is a one-line UserError."""
    known = registered()
    for n in names:
        if n not in known:
            raise UserError(f"scheme {n!r}: not a navigation scheme (allowed: {', '.join(known)})")
    return tuple(names)
