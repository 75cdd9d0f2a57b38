"""The stepping's own settings: MuJoCo's stage timers off changes no bit of the physics."""

import threading
from contextlib import nullcontext

import mujoco
import numpy as np

from rotsins_mj import physics, scenario
from rotsins_mj.pipeline import open_rig


def _settled(rig, timers_off):
    m = rig.model
    data = mujoco.MjData(m)
    data.ctrl[:] = 0.1
    with physics.stage_timers_off() if timers_off else nullcontext():
        mujoco.mj_step(m, data, nstep=500)
    return data


def test_stage_timers_off_leave_the_physics_and_restore_the_callback():
    rig = open_rig(scenario.load("swing-four-position", hours=0.01))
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
