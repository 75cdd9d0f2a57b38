"""The forward kinematics walks MuJoCo's chain exactly, and its rates and accelerations are right."""

import mujoco
import numpy as np
import pytest

from rotsins_mj.sim.kinematics import Chain
from rotsins_mj.sim.model import DEFAULT_MODEL, load_rig


def _chain(rig):
    m = rig.model
    return Chain(m, m.site_bodyid[rig.site_imu], rig.site_imu, mark=rig.body_vehicle)


def test_pose_matches_mj_kinematics(rig):
    """The site's pose, and the vehicle's attitude kept at the walk's mark, against mj_kinematics."""
    m = rig.model
    d = mujoco.MjData(m)
    q = np.random.default_rng(1).normal(size=(20, m.nq)) * 0.5
    R, p, *_, R_vehicle = _chain(rig).motion(q)
    for i in range(len(q)):
        d.qpos[:] = q[i]
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(R[i], d.site_xmat[rig.site_imu].reshape(3, 3), atol=1e-14)
        np.testing.assert_allclose(p[i], d.site_xpos[rig.site_imu], atol=1e-14)
        np.testing.assert_allclose(R_vehicle[i], d.xmat[rig.body_vehicle].reshape(3, 3), atol=1e-14)


def test_a_mark_off_the_path_is_refused(rig):
    m = rig.model
    with pytest.raises(ValueError, match="not on the path"):
        Chain(m, rig.body_vehicle, mark=m.site_bodyid[rig.site_imu])


def test_velocity_matches_mujoco_and_acceleration_matches_difference(rig):
    """Velocities against MuJoCo's own (mj_objectVelocity, site frame) to rounding; accelerations
    against the central difference of the velocities along q(t) = a + b t + c t^2: truncation
    h^2 v'''/6 ~ 1e-10 at h = 1e-5, rounding 1e-16 / h ~ 1e-11; bound 1e-8."""
    m = rig.model
    d = mujoco.MjData(m)
    ch = _chain(rig)
    rng = np.random.default_rng(2)
    a, b, c = rng.normal(size=(3, m.nq)) * 0.5

    def state(t):
        t = np.atleast_1d(t)[:, None]
        return ch.motion(a + b * t + c * t * t, b + 2 * c * t, 2 * c + 0 * t)

    R, p, v, acc, w, al, _ = state(0.3)
    d.qpos[:], d.qvel[:] = a + b * 0.3 + c * 0.09, b + 2 * c * 0.3
    mujoco.mj_forward(m, d)
    vel = np.zeros(6)
    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, rig.site_imu, vel, 1)
    np.testing.assert_allclose(R[0].T @ w[0], vel[:3], atol=1e-13)
    np.testing.assert_allclose(R[0].T @ v[0], vel[3:], atol=1e-13)
    h = 1e-5
    _, _, vp, _, wp, _, _ = state(0.3 + h)
    _, _, vm, _, wm, _, _ = state(0.3 - h)
    np.testing.assert_allclose((vp - vm) / (2 * h), acc, atol=1e-8)
    np.testing.assert_allclose((wp - wm) / (2 * h), al, atol=1e-8)


def test_oblique_axes_and_anchors_match_mujoco():
    """The general path (an axis that is not a body axis, a hinge anchored off the body origin)
    against MuJoCo: poses by mj_kinematics, velocities by mj_objectVelocity, to rounding."""
    rig = load_rig(DEFAULT_MODEL)                      # its own copy: the model is changed here
    m = rig.model
    rng = np.random.default_rng(3)
    for j in range(m.njnt):
        axis = rng.normal(size=3)
        m.jnt_axis[j] = axis / np.linalg.norm(axis)
        m.jnt_pos[j] = rng.normal(size=3) * 0.05
    ch = _chain(rig)
    assert (ch.axis == -1).all()
    d = mujoco.MjData(m)
    q, qd = rng.normal(size=(2, 5, m.nq)) * 0.5
    R, p, v, _, w, _, _ = ch.motion(q, qd)
    for i in range(len(q)):
        d.qpos[:], d.qvel[:] = q[i], qd[i]
        mujoco.mj_forward(m, d)
        np.testing.assert_allclose(R[i], d.site_xmat[rig.site_imu].reshape(3, 3), atol=1e-14)
        np.testing.assert_allclose(p[i], d.site_xpos[rig.site_imu], atol=1e-14)
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, rig.site_imu, vel, 0)   # world frame
        np.testing.assert_allclose(w[i], vel[:3], atol=1e-13)
        np.testing.assert_allclose(v[i], vel[3:], atol=1e-13)


def test_the_kernel_cache_is_keyed_by_every_source(tmp_path):
    """numba keys a cached kernel by its own file only; the package's cache directory changes
    with the content of any of its sources (the IMU kernel inlines the chain walk of another
    module), and this process uses it."""
    import os
    import shutil

    import rotsins_mj
    src = tmp_path / "pkg"
    shutil.copytree(os.path.dirname(rotsins_mj.__file__), src, ignore=shutil.ignore_patterns("__pycache__"))
    before = rotsins_mj.numba_cache_dir(src)
    assert before == rotsins_mj.numba_cache_dir(src)
    (src / "sim" / "kinematics.py").write_text((src / "sim" / "kinematics.py").read_text() + "\n# changed\n")
    assert rotsins_mj.numba_cache_dir(src) != before
    assert os.environ["NUMBA_CACHE_DIR"] == str(rotsins_mj.numba_cache_dir())
