"""The shock absorber's modes: linearization of the model, and identification from free decay.

The design values (frequency in Hz, damping ratio) are stored in the MJCF file as the custom
numerics ``mount_mode_hz`` and ``mount_mode_zeta``, written by ``scripts/mount_modes.py`` from
:func:`linear_modes`, and checked against a nonlinear free-decay simulation with
:func:`identify_modes` (tests/test_mount.py).
"""

import mujoco
import numpy as np

from ..sim.model import MOUNT_JOINTS
from ..sim.physics import settle


def design_modes(model):
    """The documented mount modes of a model: (freq_hz, zeta), each shape (6,), ascending."""
    f = np.array(model.numeric("mount_mode_hz").data)
    z = np.array(model.numeric("mount_mode_zeta").data)
    return f, z


def _poles_to_modes(s):
    s = s[s.imag > 0]
    w = np.abs(s)
    return w / (2 * np.pi), -s.real / w


def linear_modes(rig):
    """Mount modes of the discrete-time linearization at the settled state, servos holding.

    Returns (freq_hz, zeta, participation), ascending in frequency, for the six modes whose
    position part lies most in the mount joints.
    """
    m = rig.model
    data = settle(rig, np.zeros(m.nu))
    n = m.nv
    A = np.zeros((2 * n, 2 * n))
    mujoco.mjd_transitionFD(m, data, 1e-7, True, A, None, None, None)
    z, V = np.linalg.eig(A)
    keep = z.imag > 1e-9
    z, V = z[keep], V[:, keep]
    s = np.log(z) / m.opt.timestep
    dof_mount = m.jnt_dofadr[[m.joint(j).id for j in MOUNT_JOINTS]]
    pos = np.abs(V[:n])
    part = np.linalg.norm(pos[dof_mount], axis=0) / np.linalg.norm(pos, axis=0)
    top = np.sort(np.argsort(part)[-6:])
    f, zeta = _poles_to_modes(s[top])
    o = np.argsort(f)
    return f[o], zeta[o], part[top][o]


def identify_modes(y, dt, order):
    """Continuous-time modes (freq_hz, zeta) of a multichannel free decay, by the matrix pencil.

    y : (n_samples, n_channels) response, dt : sample period (s), order : model order (twice the
    number of oscillatory modes expected, or more). Noise-free simulated data identifies poles to
    near machine precision; returns the oscillatory poles only, ascending in frequency.
    """
    y = np.asarray(y, float)
    ns, nc = y.shape
    L = ns // 2
    H = np.concatenate([np.stack([y[i:i + L + 1, c] for i in range(ns - L)], 0) for c in range(nc)], 0)
    _, sv, Vt = np.linalg.svd(H, full_matrices=False)
    V = Vt[:order].T
    V1, V2 = V[:-1], V[1:]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    s = np.log(z.astype(complex)) / dt
    f, zeta = _poles_to_modes(s)
    o = np.argsort(f)
    return f[o], zeta[o]
