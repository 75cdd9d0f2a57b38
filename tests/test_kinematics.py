"""The jet forward kinematics walks MuJoCo's chain exactly, and its derivatives are right."""

import mujoco
import numpy as np

from rotsins_mj.kinematics import Chain, body_rate


def test_pose_matches_mj_kinematics(rig):
    m = rig.model
    d = mujoco.MjData(m)
    ch = Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu)
    q = np.random.default_rng(1).normal(size=(20, m.nq)) * 0.5
    R, p = ch.pose(q[None], order=0)
    for i in range(len(q)):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(R[0, i], d.site_xmat[rig.site_imu].reshape(3, 3), atol=1e-14)
        np.testing.assert_allclose(p[0, i], d.site_xpos[rig.site_imu], atol=1e-14)


def test_velocity_matches_mujoco_and_acceleration_matches_difference(rig):
    m = rig.model
    d = mujoco.MjData(m)
    ch = Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu)
    rng = np.random.default_rng(2)
    a, b, c = rng.normal(size=(3, m.nq)) * 0.5

    def jets(t):
        t = np.atleast_1d(t)[:, None]
        return np.stack([a + b * t + c * t * t, b + 2 * c * t, 2 * c + 0 * t])

    R, p = ch.pose(jets(0.3))
    d.qpos[:], d.qvel[:] = jets(0.3)[0, 0], jets(0.3)[1, 0]
    mujoco.mj_forward(m, d)
    v = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, rig.site_imu, v, 1)  # site frame
    np.testing.assert_allclose(body_rate(R)[0], v[:3], atol=1e-13)
    np.testing.assert_allclose(R[0, 0].T @ p[1, 0], v[3:], atol=1e-13)
    # second derivatives: central difference of the first, truncation h^2 q'''/6 ~ 1e-9 at h = 1e-5,
    # rounding 1e-16 / h ~ 1e-11
    h = 1e-5
    Rp, pp = ch.pose(jets(0.3 + h), order=1)
    Rm, pm = ch.pose(jets(0.3 - h), order=1)
    np.testing.assert_allclose((pp[1] - pm[1]) / (2 * h), p[2], atol=1e-8)
    np.testing.assert_allclose((Rp[1] - Rm[1]) / (2 * h), R[2], atol=1e-8)
