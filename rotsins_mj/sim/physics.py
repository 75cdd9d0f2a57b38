"""MuJoCo stepping in chunks: the servos follow the motion references, the truth is the knots.

The model is held at the references of t = 0 until it settles (``settle_s``), then stepped with
``mujoco.rollout`` in blocks of constant size, each block starting from the full physics state
the previous one ended in (bit-identical to one long rollout). Controls are computed from the
integer step index, ``t = k / physics_rate``, never from accumulated time.

MuJoCo 4.0 times every stage of every step for its profiler (``MjData.timer``), about 30 clock
reads a step: a fifth of this model's step (docs/performance.md). The stepping here runs with
those timers off (stage_timers_off); the physics is bit-identical, only ``timer[].duration``
reads 0 meanwhile.
"""

import ctypes
import threading
from contextlib import contextmanager

import mujoco
import numba
import numpy as np
from mujoco import rollout

from ..chunks import KnotBlock
from .route import deck_motion
from ..refusal import UserError

# rollout's control vector with the applied forces: ctrl, then xfrc_applied (the bits' order)
_XFRC_SPEC = int(mujoco.mjtState.mjSTATE_CTRL) | int(mujoco.mjtState.mjSTATE_XFRC_APPLIED)

# A mount that moves by more than this, or a non-finite state, means the integration diverged.
DIVERGED_SLIDE = 0.01     # m
DIVERGED_HINGE = 0.1      # rad


class DivergedError(UserError):
    """The simulation blew up (a model or step-size problem, reported to the user in one line)."""


_MUJOCO_WARNINGS = []


def _keep_warning(text):
    """MuJoCo's warnings (an unstable state, say) are kept for the one-line error, not printed."""
    _MUJOCO_WARNINGS.append(text.strip())


mujoco.set_mju_user_warning(_keep_warning)


@numba.cfunc("float64()", cache=True)
def _no_clock():
    """An mjcb_time that reads no clock (MuJoCo calls it natively, without the GIL)."""
    return 0.0


_NO_CLOCK = ctypes.CFUNCTYPE(ctypes.c_double)(_no_clock.address)
_TIMERS = threading.Lock()
_untimed = [0, None]            # how many are stepping untimed, and the mjcb_time they replaced


@contextmanager
def stage_timers_off():
    """MuJoCo's stage timers off inside (mjcb_time is process-wide: the first to enter sets it,
    the last to leave puts back what was there, so concurrent segments may nest)."""
    with _TIMERS:
        if _untimed[0] == 0:
            _untimed[1] = mujoco.get_mjcb_time()
            mujoco.set_mjcb_time(_NO_CLOCK)
        _untimed[0] += 1
    try:
        yield
    finally:
        with _TIMERS:
            _untimed[0] -= 1
            if _untimed[0] == 0:
                mujoco.set_mjcb_time(_untimed[1])


def controls(scenario, rig, k0, n, drive=None):
    """Servo commands for the physics steps k0 .. k0 + n - 1: ctrl (n, nu), and the drive's angle
    perturbation (n, k) that went into the k turntable axes' commands.

    Step k runs from knot k to knot k + 1 with the references of t_k = k / physics_rate, written
    by the profiles straight into ctrl's columns; ``drive`` (a TurntableDrive) adds the
    turntable's rate instability.
    """
    ctrl = np.zeros((n, rig.model.nu))
    for i, axis in enumerate(("azimuth", "pitch", "roll")):
        scenario.swing[axis].at_steps(k0, n, scenario.physics_rate, ctrl[:, rig.act_pos[i]], ctrl[:, rig.act_vel[i]])
    pos, vel = rig.act_pos[3:], rig.act_vel[3:]
    for j in range(len(pos)):
        scenario.turntable.axis(j).at_steps(k0, n, scenario.physics_rate, ctrl[:, pos[j]], ctrl[:, vel[j]])
    d_angle = np.zeros((n, len(pos)))
    if drive is not None:
        d_angle, d_rate = drive.perturb(k0, ctrl[:, vel])
        ctrl[:, pos] += d_angle
        ctrl[:, vel] += d_rate
    return ctrl, d_angle


def excitation(scenario, rig, k0, n):
    """The ship's motion on the physics over the steps k0 .. k0 + n - 1: xfrc_applied (n, nbody * 6),
    or None on the still base.

    MuJoCo's world is the deck frame d (sim.route), which moves with the path point: the
    fictitious force of its acceleration, -m_b (f0^d - (0, 0, g_model)) on every body b at its
    centre of mass (f0^d the path point's specific force, route.deck_motion, at the step's
    midpoint; g_model the model's own gravity, earth.gravity at the site), is a uniform field,
    the apparent gravity's change: the ship's acceleration, the centripetal of its turns (0.17
    m/s^2 at 10 m/s and 1 deg/s), the Coriolis of its speed (2 w_ie v, 1e-3 m/s^2 at 10 m/s)
    and normal gravity's change along the route (5e-4 m/s^2 per degree of latitude at 30 deg).
    The deck's rotation (heading rate psi', Earth and transport rate) is left out of the physics,
    as the Earth rate is on the still base: its centrifugal |w|^2 r (3e-4 m/s^2 at 1 deg/s and
    1 m from the deck's origin), its Euler term psi'' x r (1.7e-3 m/s^2 at 0.1 deg/s^2 and 1 m)
    and the Coriolis 2 psi' x v_rel of the swing's own motion (2e-3 m/s^2 at 0.07 m/s) depend
    on the state and would need a force computed inside the step. The truth is exact regardless
    (it is the composition); these set only how the mount deflects."""
    if scenario.route is None:
        return None
    m = rig.model
    f0 = deck_motion(scenario.route.track, (k0 + np.arange(n) + 0.5) / scenario.physics_rate).f0
    f0[:, 2] += m.opt.gravity[2]                          # less the model's own: (0, 0, -g_model)
    xfrc = np.zeros((n, m.nbody, 6))
    xfrc[:, :, :3] = -m.body_mass[None, :, None] * f0[:, None, :]
    return xfrc.reshape(n, m.nbody * 6)


def settle(rig, ctrl, seconds=3.0, posed=False, xfrc=None):
    """Hold the model at constant ``ctrl`` (and ``xfrc``, nbody * 6, the applied forces) for
    ``seconds``; returns MjData. From its reference
    pose, or (``posed``) with each servoed joint (the gimbals, then the turntable axes, the order
    of ``rig.act_pos``) first set to its position reference: a segment late in a run of continuous
    rotation starts tens of turns from the reference pose, an error its servos cannot take in one
    step."""
    m = rig.model
    data = mujoco.MjData(m)
    data.ctrl[:] = ctrl
    if xfrc is not None:
        data.xfrc_applied[:] = xfrc.reshape(m.nbody, 6)
    if posed:
        data.qpos[np.concatenate([rig.qadr_gimbal, rig.qadr_turntable])] = ctrl[rig.act_pos]
    with stage_timers_off():
        mujoco.mj_step(m, data, nstep=int(round(seconds / m.opt.timestep)))
    _check(rig, data.qpos[None], 0, m.opt.timestep)
    return data


def _check(rig, qpos, k0, dt):
    """Raise DivergedError at the first knot whose state is not finite or whose mount has left its
    plausible range; returns qpos, a contiguous copy of the (n, nq) rows (one pass over them)."""
    limit = np.full(qpos.shape[1], np.finfo(float).max)        # finite, for the other joints
    limit[rig.qadr_mount[:3]], limit[rig.qadr_mount[3:]] = DIVERGED_SLIDE, DIVERGED_HINGE   # empty if rigid
    out = np.empty(qpos.shape)
    j = _copy_within(qpos, limit, out)
    if j >= 0 or _MUJOCO_WARNINGS:
        said = f"; MuJoCo: {_MUJOCO_WARNINGS[0]}" if _MUJOCO_WARNINGS else ""
        _MUJOCO_WARNINGS.clear()
        raise DivergedError(
            f"{rig.path}: the simulation diverged by t = {(k0 + max(j, 0)) * dt:.3f} s (mount deflection "
            f"beyond {DIVERGED_SLIDE} m / {DIVERGED_HINGE} rad or a non-finite state{said}): "
            "check the model's stiffness, damping and gains against the physics rate")
    return out


@numba.njit(cache=True, nogil=True)
def _copy_within(qpos, limit, out):
    """Copy the rows of qpos (n, nq) into out, up to the first one with an entry not within
    +-limit (nq,), whose index it returns (-1 if none); a NaN or an infinity is never within.
    Branch-free in the row, so it vectorizes."""
    for k in range(qpos.shape[0]):
        ok = True
        for j in range(qpos.shape[1]):
            x = qpos[k, j]
            out[k, j] = x
            ok &= abs(x) <= limit[j]
        if not ok:
            return k
    return -1


WARMUP_S = 10.0     # a segment's warm-up: the start transient decays by e^-90 (measured: at rounding after 5 s)


def knots(scenario, rig, margin, block, drive=None, start=0, stop=None, warmup_s=WARMUP_S):
    """Yield KnotBlocks covering knots -margin .. n_steps + margin, or a segment of them.

    Knots before 0 are the settled rest state (the model is static there); the run proper has
    ``n_steps = n_epochs * substeps`` steps. Blocks after the first hold ``block`` knots.

    A segment (``start`` > 0, a knot index) begins ``warmup_s`` early: the model is settled at
    the references of that time and stepped from there with the very controls of a run from 0
    (the turntable drive fast-forwarded to it). The servos (8-15 Hz, damped) and the mount
    (19-60 Hz, damping ratios 0.08-0.19, decay times under 0.11 s) forget the start, so the
    segment's knots from ``start - margin`` on are the run's to rounding (a test shows it). It
    yields knots from its warm-up's first step up to ``stop + margin`` (default the run's end).
    """
    m = rig.model
    dt = 1.0 / scenario.physics_rate
    m.opt.timestep = dt
    total = (scenario.n_epochs * scenario.substeps if stop is None else stop) + margin
    if start == 0:
        k = 0
        data = settle(rig, controls(scenario, rig, 0, 1)[0][0], scenario.settle)
        yield KnotBlock(-margin, np.repeat(data.qpos[None], margin + 1, axis=0),
                        np.zeros((margin + 1, len(rig.qadr_turntable))))
    else:
        k = warmup_start(scenario, start, warmup_s)
        if start - k <= margin:
            raise ValueError(f"a warm-up of {warmup_s} s does not reach the {margin} knots before the segment")
        if k < 0:
            raise ValueError(f"segment start {start} is within the warm-up of the run's start")
        if drive is not None:
            fast_forward(scenario, drive, k)
        xfrc = excitation(scenario, rig, k, 1)
        data = settle(rig, controls(scenario, rig, k, 1)[0][0], scenario.settle, posed=True,
                      xfrc=None if xfrc is None else xfrc[0])

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty((1, mujoco.mj_stateSize(m, spec)))
    mujoco.mj_getState(m, data, state[0], spec)
    q0 = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_TIME)
    with rollout.Rollout(nthread=0) as roller:
        while k < total:
            n = min(block, total - k)
            ctrl, d_angle = controls(scenario, rig, k, n, drive)
            out = _rolled(roller, m, data, state, ctrl, excitation(scenario, rig, k, n))
            qpos = _check(rig, out[0, :, q0:q0 + m.nq], k + 1, dt)
            # the command of step k sets the reference at knot k + 1
            yield KnotBlock(k + 1, qpos, d_angle)
            state = out[0, -1:]
            k += n


def _rolled(roller, m, data, state, ctrl, xfrc):
    """MuJoCo's rollout of len(ctrl) steps from ``state`` (1, nstate) under ``ctrl`` (n, nu) and
    the applied forces ``xfrc`` (n, nbody * 6, or None): the states (1, n, nstate). Its shapes
    are made here, so its checks and copies are skipped (skip_checks: a twentieth of the
    stepping's time in 20 s blocks)."""
    n = len(ctrl)
    if xfrc is None:
        control, control_spec = ctrl[None], int(mujoco.mjtState.mjSTATE_CTRL)
    else:
        control, control_spec = np.concatenate([ctrl, xfrc], axis=1)[None], _XFRC_SPEC
    out = np.empty((1, n, state.shape[1]))
    sensordata = np.empty((1, n, m.nsensordata))
    with stage_timers_off():
        roller.rollout([m], [data], np.ascontiguousarray(state), np.ascontiguousarray(control),
                       control_spec=control_spec, skip_checks=True, nstep=n, state=out, sensordata=sensordata)
    return out


def warmup_start(scenario, start, warmup_s=WARMUP_S):
    """The physics step a segment starting at knot ``start`` begins its warm-up on."""
    return start - round(warmup_s * scenario.physics_rate)


def fast_forward(scenario, drive, k, block=1 << 16):
    """Bring the turntable drive's noise to step k without physics: over the steps from where it
    is (drive.step) to k, or, for a k further out than the drive's memory (MEMORY time constants
    of its noise and angle leak), over the last memory_steps from rest; the state then differs
    from the full run's by e^-MEMORY of its size (4e-18: about 1e-23 rad for 0.0002 deg/s), and
    a segment late in a 24 h run does not iterate the noise of every step before it. In blocks of
    ``block`` steps, whose temporaries stay in cache (72 -> 50 ns a step against blocks of 2^20,
    measured)."""
    if not drive.active:
        return
    if k < drive.step:
        raise ValueError(f"the drive is at step {drive.step}, past {k}")
    start = max(drive.step, k - drive.memory_steps)
    if start > drive.step:
        drive.rest(start)
    for k0 in range(start, k, block):
        steps = np.arange(k0, min(k, k0 + block))
        drive.perturb(k0, scenario.turntable(steps / scenario.physics_rate)[1])     # (n, k) rates
