"""Initialisers: where every scheme's navigation starts.

An initialiser gives the IMU's estimated state (attitude q_ns, velocity, position) at an epoch of
the first chunk it is given, from which each scheme sets itself up in the frame it integrates
(Scheme.start) and navigates on.
"""

import numpy as np

from ..rotations import quat_mul, rotvec_to_quat


class FromTruth:
    """The truth at epoch 0 with a fixed initial attitude error phi (n-frame, rad):
    C_est = (I - [phi x]) C_true; velocity and position exact. The seed's simulation starts so."""

    def __init__(self, phi):
        self.phi = np.asarray(phi, float)

    def imu_state(self, truth):
        """(epoch, q_ns, vel_enu, lla) estimated at the first row of ``truth`` (a Truth)."""
        q = quat_mul(rotvec_to_quat(-self.phi), truth.q_ns[0])
        return truth.i0, q, truth.vel_enu[0], truth.lla[0]
