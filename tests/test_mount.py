"""Free decay of the shock absorber shows the documented modes.

On each shipped model (single-axis and dual-axis turntable), the design values are the custom
numerics of its MJCF file (from the linearization, scripts/mount_modes.py). Here the full
nonlinear model, servos holding the swing table, is released from a small mount deflection and
its response identified by the matrix pencil method. Tolerance: 5 %. Budget: the deflection
(tens of micrometres, sub-milliradian) keeps the geometric nonlinearity below 1e-3 relative, and
the identification of noise-free data is exact to far below that, so a miss means the model and
its documentation disagree.
"""

import mujoco
import numpy as np
import pytest

from rotsins_mj import earth
from rotsins_mj.sim.model import MODELS_DIR, load_rig
from rotsins_mj.sim.physics import settle
from rotsins_mj.studies.mount_modes import design_modes, identify_modes, linear_modes


@pytest.fixture(scope="module", params=["swing_table", "dual_axis"])
def rig(request):
    """Each shipped model (the single-axis turntable, the dual-axis one) at 30 deg latitude."""
    return load_rig(MODELS_DIR / f"{request.param}.xml", gravity=earth.gravity(np.deg2rad(30.0), 0.0))


def _free_decay(rig, deflection, seconds=0.4):
    m = rig.model
    data = settle(rig, np.zeros(m.nu))
    rest = data.qpos.copy()
    data.qpos[rig.qadr_mount] += deflection
    data.qvel[:] = 0.0
    n = int(round(seconds / m.opt.timestep))
    y = np.empty((n, m.nq))
    for k in range(n):
        mujoco.mj_step(m, data)
        y[k] = data.qpos - rest
    return y


def test_design_modes_are_in_the_marine_isolator_band(rig):
    """Each model's six documented modes: 10-100 Hz, damped 0.05-0.2 of critical. The modes that
    move a turntable's servo take part of their damping from it (servo damping ratio 0.8): on the
    dual-axis model the twist mixes with the rocking about the inner axis, and its isolator's twist
    damper is sized for that (the MJCF header), leaving the top mode at 0.186 as on the single-axis
    model. That the stored values are the model's is the linearization test below."""
    f, zeta = design_modes(rig.model)
    assert len(f) == 6 and np.all((f > 10) & (f < 100)), f
    assert np.all((zeta > 0.05) & (zeta < 0.2)), zeta


def test_free_decay_shows_documented_modes(rig):
    f_doc, z_doc = design_modes(rig.model)
    y = _free_decay(rig, np.array([3e-5, -2e-5, 1.5e-5, 3e-4, -4e-4, 3.5e-4]))
    f_id, z_id = identify_modes(y[:, rig.qadr_mount], rig.model.opt.timestep, order=20)
    for fd, zd in zip(f_doc, z_doc):
        j = np.argmin(np.abs(f_id - fd))
        assert abs(f_id[j] - fd) / fd < 0.05, (fd, f_id)
        assert abs(z_id[j] - zd) / zd < 0.05, (fd, zd, z_id[j])


def test_documented_modes_match_the_linearization(rig):
    f_doc, z_doc = design_modes(rig.model)
    f, zeta, part = linear_modes(rig)
    np.testing.assert_allclose(f, f_doc, rtol=1e-3)
    np.testing.assert_allclose(zeta, z_doc, rtol=1e-2)
    assert np.all(part > 0.7)


def test_translation_and_rotation_couple(rig):
    """The payload's centre of mass is off the elastic centre: a pure x translation excites the
    y rotation (pitching about the isolator), as a real offset mount does."""
    y = _free_decay(rig, np.array([3e-5, 0, 0, 0, 0, 0]), seconds=0.1)
    ry = np.abs(y[:, rig.qadr_mount[4]]).max()
    assert ry > 1e-5, ry


def _energy_mismatch(rig, dt, seconds=0.3):
    """Relative mismatch between the change of mechanical energy (gravity, mount springs, kinetic)
    and the work of the joint dampers and the servos over a free decay at step dt."""
    m = rig.model
    saved = m.opt.timestep, m.opt.enableflags
    m.opt.timestep = dt
    m.opt.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    try:
        data = settle(rig, np.zeros(m.nu))
        data.qpos[rig.qadr_mount] += [3e-5, -2e-5, 1.5e-5, 3e-4, -4e-4, 3.5e-4]
        data.qvel[:] = 0.0
        mujoco.mj_forward(m, data)

        def power():
            return -(m.dof_damping * data.qvel ** 2).sum() + (data.actuator_force * data.actuator_velocity).sum()

        e0, p0, work = data.energy.sum(), power(), 0.0
        for _ in range(int(round(seconds / dt))):
            mujoco.mj_step(m, data)
            mujoco.mj_forward(m, data)
            p1 = power()
            work += 0.5 * (p0 + p1) * dt
            p0 = p1
        de = data.energy.sum() - e0
        return (de - work) / abs(de)
    finally:
        m.opt.timestep, m.opt.enableflags = saved


def test_energy_lost_is_the_work_of_dampers_and_servos(rig):
    """The springs are conservative and the damping is what the file says: the energy balance
    closes, with a residual that is the integrator's and falls with the step (about as dt^2:
    3 % at 1 ms where w dt = 0.38 for the 60 Hz mode, 0.07 % at 0.1 ms)."""
    coarse, fine = _energy_mismatch(rig, 1e-3), _energy_mismatch(rig, 1e-4)
    assert abs(fine) < 2e-3, fine
    assert abs(coarse) > 10 * abs(fine), (coarse, fine)
