"""Initialisers: where every scheme's navigation starts.

An initialiser is given the measured chunks in order until ``imu_state(chunk)`` returns the IMU's
estimated state (epoch, attitude q_ns, velocity, position) at an epoch of that chunk, from which
each scheme sets itself up in the frame it integrates (Scheme.start) and navigates on; before,
it returns None. Its ``gyro_bias`` and ``accel_bias`` (s-frame, rad/s and m/s^2) are the drifts
and biases it estimated, which the navigation compensates (zero when it estimates none). The
self-alignment is one (rotsins_mj.alignment.initialiser.Aligned).
"""

import numpy as np

from ..rotations import quat_mul, rotvec_to_quat


class FromTruth:
    """The truth at epoch 0 with a fixed initial attitude error phi (n-frame, rad):
    C_est = (I - [phi x]) C_true; velocity and position exact. The seed's simulation starts so."""

    gyro_bias = accel_bias = np.zeros(3)

    def __init__(self, phi):
        self.phi = np.asarray(phi, float)

    def imu_state(self, chunk):
        """(epoch, q_ns, vel_enu, lla) estimated at the first epoch of ``chunk`` (a MeasuredChunk)."""
        truth = chunk.ideal.truth
        q = quat_mul(rotvec_to_quat(-self.phi), truth.q_ns[0])
        return truth.i0, q, truth.vel_enu[0], truth.lla[0]
