"""The stepping's own settings: MuJoCo's stage timers off, and its empty collision and
constraint stages skipped, change no bit of the physics."""

import threading
from contextlib import nullcontext

import mujoco
import numpy as np
from mujoco import rollout

from rotsins_mj.sim import physics
from rotsins_mj import scenario
from rotsins_mj.sim.model import skip_empty_stages
from rotsins_mj.sim.model import open_rig

D = mujoco.mjtDisableBit


def _settled(rig, timers_off):
    m = rig.model
    data = mujoco.MjData(m)
    data.ctrl[:] = 0.1
    with physics.stage_timers_off() if timers_off else nullcontext():
        mujoco.mj_step(m, data, nstep=500)
    return data


def test_stage_timers_off_leave_the_physics_and_restore_the_callback():
    rig = open_rig(scenario.load("swing-four-position", hours=0.01, alignment_hours=0))
    before = mujoco.get_mjcb_time()
    timed, untimed = _settled(rig, False), _settled(rig, True)
    assert mujoco.get_mjcb_time() is before
    assert np.array_equal(timed.qpos, untimed.qpos) and np.array_equal(timed.qvel, untimed.qvel)
    step = mujoco.mjtTimer.mjTIMER_STEP
    assert timed.timer[step].duration > 0 and untimed.timer[step].duration == 0
    assert timed.timer[step].number == untimed.timer[step].number == 500


def test_stage_timers_stay_off_until_the_last_concurrent_user_leaves():
    before = mujoco.get_mjcb_time()
    first_in, second_out = threading.Event(), threading.Event()
    seen = []

    def outer():
        with physics.stage_timers_off():
            first_in.set()
            second_out.wait(5)
            seen.append(mujoco.get_mjcb_time() is physics._NO_CLOCK)    # the inner one left: still off

    t = threading.Thread(target=outer)
    t.start()
    first_in.wait(5)
    with physics.stage_timers_off():
        pass
    second_out.set()
    t.join()
    assert seen == [True] and mujoco.get_mjcb_time() is before


def _rollout(rig, sc, k0, n):
    """n steps of the scenario's own commands from the settled state at step k0: (n, nstate)."""
    m = rig.model
    m.opt.timestep = 1.0 / sc.physics_rate
    data = physics.settle(rig, physics.controls(sc, rig, k0, 1)[0][0], 0.5)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state, spec)
    return rollout.rollout(m, data, state[None], physics.controls(sc, rig, k0, n)[0][None])[0][0]


def test_skipped_collision_and_constraint_stages_leave_the_physics():
    sc = scenario.load("swing-four-position", hours=0.1, alignment_hours=0)
    skipped, full = open_rig(sc), open_rig(sc)
    assert skipped.model.opt.disableflags & D.mjDSBL_CONTACT and skipped.model.opt.disableflags & D.mjDSBL_CONSTRAINT
    full.model.opt.disableflags &= ~(D.mjDSBL_CONTACT | D.mjDSBL_CONSTRAINT)
    k0 = round(61.0 * sc.physics_rate)          # the table swinging and the turntable turning
    a, b = _rollout(skipped, sc, k0, 3000), _rollout(full, sc, k0, 3000)
    assert np.abs(a[-1] - a[0]).max() > 1e-3    # it moved
    assert np.array_equal(a, b)


def _model(body):
    return mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{body}</worldbody></mujoco>")


def test_a_model_that_can_touch_or_constrain_keeps_those_stages():
    free = '<body><joint type="hinge"/><geom size="0.1" contype="0" conaffinity="0"/></body>'
    assert skip_empty_stages(_model(free)) == D.mjDSBL_CONTACT | D.mjDSBL_CONSTRAINT
    touching = free + '<body pos="1 0 0"><joint type="slide"/><geom size="0.1" contype="2" conaffinity="0"/></body>' \
                      '<geom size="0.1" contype="0" conaffinity="2"/>'
    assert skip_empty_stages(_model(touching)) == 0
    alone = '<body><joint type="hinge"/><geom size="0.1" contype="1" conaffinity="0"/></body>'     # meets no conaffinity
    assert skip_empty_stages(_model(alone)) == D.mjDSBL_CONTACT | D.mjDSBL_CONSTRAINT
    limited = '<body><joint type="hinge" range="-1 1"/><geom size="0.1" contype="0" conaffinity="0"/></body>'
    assert skip_empty_stages(_model(limited)) == D.mjDSBL_CONTACT
    rubbing = '<body><joint type="hinge" frictionloss="0.1"/><geom size="0.1" contype="0" conaffinity="0"/></body>'
    assert skip_empty_stages(_model(rubbing)) == D.mjDSBL_CONTACT


def test_the_ship_s_motion_acts_on_the_physics_as_the_apparent_gravity_s_change():
    """On a route the applied forces are -m_b (f0 - (0, 0, g_model)) on every body at its centre of
    mass (physics.excitation): stepping with them equals stepping with the model's gravity set to
    -f0, the apparent gravity on the deck (to rounding: measured 3e-19), here in a turn at 16 kn
    (the centripetal 0.14 m/s^2 sideways), where their effect on the joints is tens of micrometres.
    Moored, and on the still base, there is none."""
    from rotsins_mj.sim.route import deck_motion
    from rotsins_mj.studies import VOYAGE
    sc = scenario.load("swing-four-position", hours=0.05, alignment_hours=0, changes=[VOYAGE])
    rig = open_rig(sc)
    m = rig.model
    m.opt.timestep = 1.0 / sc.physics_rate
    k, n = 100 * sc.physics_rate, 2000                          # 100 s: in the first turn
    f0 = deck_motion(sc.route.track, np.array([(k + 0.5) / sc.physics_rate])).f0[0]
    assert abs(f0[0]) > 0.1
    xfrc = physics.excitation(sc, rig, k, n)
    assert np.allclose(xfrc[0].reshape(m.nbody, 6)[:, :3], -m.body_mass[:, None] * (f0 + m.opt.gravity), atol=1e-12)
    xfrc[:] = xfrc[0]                                           # held, to compare with a constant gravity
    ctrl, _ = physics.controls(sc, rig, k, n)
    data = physics.settle(rig, ctrl[0], 2.0)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, data, state, spec)
    q0 = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
    forced, _ = rollout.rollout(m, data, state[None], np.hstack([ctrl, xfrc])[None], control_spec=physics._XFRC_SPEC)
    g = m.opt.gravity.copy()
    m.opt.gravity[:] = -f0
    tilted, _ = rollout.rollout(m, data, state[None], ctrl[None])
    m.opt.gravity[:] = g
    still, _ = rollout.rollout(m, data, state[None], ctrl[None])
    forced, tilted, still = (x[0, :, q0:q0 + m.nq] for x in (forced, tilted, still))
    assert np.abs(forced - tilted).max() < 1e-15
    assert np.abs(forced - still)[:, rig.qadr_mount].max() > 1e-6
    moored = scenario.load("swing-four-position", hours=0.05, alignment_hours=0.1, changes=[VOYAGE])
    assert not physics.excitation(moored, rig, 0, 1000).any()          # moored through the alignment
    assert physics.excitation(scenario.load("swing-four-position", hours=0.01, alignment_hours=0), rig, 0, 10) is None


def test_the_rollout_without_its_checks_is_the_rollout():
    """physics._rolled (MuJoCo's rollout given its shapes, its checks and copies skipped) gives
    the states of mujoco.rollout.rollout to the bit, with the ship's forces and without."""
    from rotsins_mj.studies import VOYAGE
    sc = scenario.load("swing-four-position", hours=0.05, alignment_hours=0, changes=[VOYAGE])
    rig = open_rig(sc)
    m = rig.model
    m.opt.timestep = 1.0 / sc.physics_rate
    k, n = 100 * sc.physics_rate, 500
    ctrl, _ = physics.controls(sc, rig, k, n)
    xfrc = physics.excitation(sc, rig, k, n)
    data = physics.settle(rig, ctrl[0], 0.5)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty((1, mujoco.mj_stateSize(m, spec)))
    mujoco.mj_getState(m, data, state[0], spec)
    with rollout.Rollout(nthread=0) as roller:
        forced = physics._rolled(roller, m, data, state, ctrl, xfrc)
        free = physics._rolled(roller, m, data, state, ctrl, None)
    assert np.array_equal(forced, rollout.rollout(m, data, state, np.hstack([ctrl, xfrc])[None],
                                                  control_spec=physics._XFRC_SPEC)[0])
    assert np.array_equal(free, rollout.rollout(m, data, state, ctrl[None])[0])
    assert not np.array_equal(forced, free)
