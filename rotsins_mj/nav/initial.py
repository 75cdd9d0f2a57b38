"""Initialisers: where each scheme's navigation starts.

Every scheme has one. It is given, chunk by chunk in order, the measured chunk, the scheme's
increments resolved into the frame x it integrates (Scheme.resolve) and that frame's attitude
q_sx against the IMU frame at the chunk's truth epochs (Scheme.frame_of_imu; None for the IMU
frame itself), until ``state(chunk, inc, q_sx)`` returns the frame's estimated state (epoch,
attitude q_nx, velocity, position) at an epoch of that chunk, from which the scheme navigates on
(Scheme.start); before, it returns None. Its ``gyro_bias`` and ``accel_bias`` (frame x, rad/s and
m/s^2) are the drifts and biases it estimated, which the navigation compensates in that scheme's
increments (zero when it estimates none); its ``sigma``, once it has a state, the 1-sigma of
that state's errors and of those estimates (alignment.fine.STATES), or None where it has no
covariance: an aided filter that starts where it ends starts from it (nav.modes.Feedback). The
self-alignment is one (rotsins_mj.alignment.initialiser.Aligned).
"""

import numpy as np

from ..rotations import quat_mul, rotvec_to_quat


class FromTruth:
    """The truth at epoch 0 with a fixed initial attitude error phi (n-frame, rad):
    C_est = (I - [phi x]) C_true C_sx; velocity and position exact. The paper's simulation starts so."""

    gyro_bias = accel_bias = np.zeros(3)
    sigma = None

    def __init__(self, phi):
        self.phi = np.asarray(phi, float)

    def state(self, chunk, inc, q_sx):
        """(epoch, q_nx, vel_enu, lla) estimated at the first epoch of ``chunk`` (a MeasuredChunk)."""
        truth = chunk.ideal.truth
        q = quat_mul(rotvec_to_quat(-self.phi), truth.q_ns[0])
        if q_sx is not None:
            q = quat_mul(q, q_sx[0])
        return truth.i0, q, truth.vel_enu[0], truth.lla[0]
