"""Truth epoch -> joint positions -> world pose of every body of the MJCF model.

The truth records the vehicle attitude q_nb, the turntable angles and the mount deflection; the
model's joints are the three gimbals (C_nb = Rz(azimuth) Rx(pitch) Ry(roll), the chain of
models/swing_table.xml), the six mount joints and the turntable's hinges (one per axis, each
rotor shown turning). Setting qpos and calling ``mujoco.mj_kinematics`` poses every body and site
exactly as the physics had them.

The viewer draws in the MuJoCo world frame, the local-level ENU frame at the world origin; q_nb is
recorded against ENU at the IMU, which is a few metres away at most (1e-6 rad: invisible).
"""

import tomllib

import mujoco
import numpy as np

from .. import scenario as scenario_mod
from ..sim.disturbances import apply_wobble
from ..sim.model import open_rig
from ..rotations import attitude_error, dcm_to_euler, quat_mul, quat_to_dcm, rotvec_to_quat
from ..refusal import UserError


def rig_of(info, source):
    """The run's own model (the scenario's MJCF with its turntable wobble) from a RunInfo."""
    try:
        table = tomllib.loads(info.scenario_toml)
        errors = tomllib.loads(info.errors_toml) if info.errors_toml else {}
    except tomllib.TOMLDecodeError as exc:
        raise UserError(f"{source}: the recorded scenario_toml/errors_toml does not parse ({exc})") from None
    sc = scenario_mod.from_dict(table, source=f"{source} (scenario_toml)")
    rig = open_rig(sc)
    if "turntable" in errors:
        apply_wobble(rig, errors["turntable"])
    return rig


class Poser:
    """Poses a Rig's model from truth epochs. The mount moves micrometres and arcseconds about a
    static sag of a quarter millimetre: ``mount_gain`` multiplies its deflection from ``mount_ref``
    (the recording's first epoch), so that the motion can be seen and the sag does not swamp it."""

    def __init__(self, rig):
        self.rig = rig
        self.model = rig.model
        self.data = mujoco.MjData(rig.model)

    def qpos(self, q_nb, turntable, mount, mount_gain=1.0, mount_ref=0.0):
        """Joint positions (nq,) for vehicle attitude q_nb (4,), turntable angles (k,) rad, mount
        (6,) m and rad, drawn at mount_ref + mount_gain (mount - mount_ref)."""
        roll, pitch, yaw = dcm_to_euler(quat_to_dcm(np.asarray(q_nb, float)))
        q = self.model.qpos0.copy()
        q[self.rig.qadr_gimbal] = (yaw, pitch, roll)
        q[self.rig.qadr_turntable] = turntable
        if len(self.rig.qadr_mount):
            ref = np.asarray(mount_ref, float)
            q[self.rig.qadr_mount] = ref + mount_gain * (np.asarray(mount, float) - ref)
        return q

    def pose(self, epoch, mount_gain=1.0, mount_ref=0.0):
        """Pose the model at a source.Epoch; returns the MjData (xpos, xquat, site_xpos, ... set)."""
        self.data.qpos[:] = self.qpos(epoch.q_nb, epoch.turntable, epoch.mount, mount_gain, mount_ref)
        mujoco.mj_kinematics(self.model, self.data)
        return self.data


def magnified(q_est, q_true, gain):
    """The attitude whose error against q_true is ``gain`` times that of q_est (both w-first, b->n):
    with C_est = (I - [phi x]) C_true, returns q(-gain phi) * q_true."""
    phi = attitude_error(np.asarray(q_est, float), np.asarray(q_true, float))
    return quat_mul(rotvec_to_quat(-gain * phi), q_true)
