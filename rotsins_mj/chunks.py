"""The typed chunks that pass between the stages of the pipeline.

Indices, not times: physics knot k is at t = k / physics_rate, IMU epoch i at t = i / imu_rate.
An increment chunk covers the IMU intervals [i0, i0 + n), interval i being [t_i, t_{i+1}]; the
truth that travels with it is at the epochs i0 + 1 .. i0 + n (the end of each interval). Epoch 0
travels alone, as the initial truth.
"""

from dataclasses import dataclass, field

import numpy as np

CHUNK_EPOCHS = 4000          # IMU intervals per chunk: 20 s at 200 Hz, about 30 MB of work arrays


@dataclass
class KnotBlock:
    """MuJoCo joint positions at consecutive physics knots k0 .. k0 + n - 1: qpos (n, nq), and the
    turntable drive's commanded angle perturbation (rate instability) of each of the k turntable
    axes at the same knots, drive (n, k)."""

    k0: int
    qpos: np.ndarray
    drive: np.ndarray


@dataclass
class Truth:
    """Truth at consecutive IMU epochs i0 .. i0 + n - 1, all at the IMU sensor site.

    q_ns, q_nb : (n, 4) w-first, IMU (s) and vehicle (b) attitude to the local-level ENU frame
        at the IMU's position.
    vel_enu : (n, 3) m/s, velocity relative to the Earth in ENU.
    lla : (n, 3) latitude (rad), longitude (rad), ellipsoidal height (m).
    turntable_angle : (n, k) rad, the joint angle of each of the k turntable axes ``axes`` (each
        rotor relative to the frame carrying it; k = 1 for the single-axis model).
    mount : (n, 6) shock-absorber deflection, 3 slides (m) then 3 hinges (rad), in the case frame.
    drive : (n, k) rad, each turntable drive's commanded angle perturbation (rate instability).
    axes : the k turntable axes' names, outer to inner (sim.model.Rig.turntable_axes), e.g. ("z", "x").
    gravity_disturbance : (n, 3) m/s^2 ENU, true gravity minus normal gravity at the site
        (sim.gravity_disturbance); None: zero.
    """

    i0: int
    q_ns: np.ndarray
    q_nb: np.ndarray
    vel_enu: np.ndarray
    lla: np.ndarray
    turntable_angle: np.ndarray
    mount: np.ndarray
    drive: np.ndarray
    axes: tuple
    gravity_disturbance: np.ndarray | None = None

    def __len__(self):
        return len(self.q_ns)


@dataclass
class Increments:
    """IMU increments over intervals i0 .. i0 + n - 1, in the s-frame (or, resolved by a
    navigation scheme, in the frame it integrates).

    dtheta : (n, 3) rad, integral of the angular rate of s relative to inertial space.
    dvel : (n, 3) m/s, integral of the specific force (an integrating accelerometer's output).
    """

    i0: int
    dtheta: np.ndarray
    dvel: np.ndarray

    def __len__(self):
        return len(self.dtheta)

    def since(self, i):
        """The intervals from epoch ``i`` on."""
        return Increments(i, self.dtheta[i - self.i0:], self.dvel[i - self.i0:])


@dataclass
class IdealChunk:
    """Ideal increments over intervals i0 .. i0 + n - 1 and the truth at epochs i0 + 1 .. i0 + n
    (the first chunk's truth also holds epoch 0: ``truth.i0`` says where its rows start)."""

    imu: Increments
    truth: Truth


@dataclass(frozen=True)
class AidingSeries:
    """One aiding sensor's measurements within a chunk (sensors.aiding), m of them.

    epoch : (m,) int, the IMU epoch of each measurement (at t = epoch / imu_rate).
    value : (m, k) float SI; NaN where not valid.
    sigma : (k,) float, 1-sigma of the measurement's random error, per column (sensors.aiding
        says each series' units: for "gnss_pos" metres north, east, up).
    valid : (m,) bool, False during an outage.
    """

    epoch: np.ndarray
    value: np.ndarray
    sigma: np.ndarray
    valid: np.ndarray

    def __len__(self):
        return len(self.epoch)


@dataclass
class MeasuredChunk:
    """An IdealChunk with its measurements: the measured increments, the encoder angles (n, k) rad
    at the truth's epochs (one column per turntable axis, as Truth.turntable_angle), the
    realized error terms (name -> array, per interval or per epoch; the aiding sensors' per
    measurement, "aiding/<series>/<term>"), and the aiding sensors' measurements at the truth's
    epochs (series name -> AidingSeries; empty without aiding sensors)."""

    ideal: IdealChunk
    imu: Increments
    encoder: np.ndarray
    realized: dict
    aiding: dict = field(default_factory=dict)
