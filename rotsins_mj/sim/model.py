"""The MJCF model: loading, validation, and the names the rest of the package relies on.

The physical parameters live in the MJCF file (``rotsins_mj/models/swing_table.xml``, linked from the
source tree's ``models/``); this module only knows
the names of the joints, actuators, bodies and sites that carry a meaning for navigation.
"""

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .. import earth
from ..refusal import UserError
from .disturbances import apply_wobble

# The MJCF ships inside the package (an installed wheel has it); the top-level models/ of the
# source tree links to this folder.
MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
DEFAULT_MODEL = MODELS_DIR / "swing_table.xml"

GIMBAL_JOINTS = ("azimuth", "pitch", "roll")           # outer -> inner, about z, x, y
MOUNT_JOINTS = ("mount_x", "mount_y", "mount_z", "mount_rx", "mount_ry", "mount_rz")
TURNTABLE_JOINT = "turntable"
SERVO_JOINTS = GIMBAL_JOINTS + (TURNTABLE_JOINT,)       # each has "<joint>_pos" and "<joint>_vel"
VEHICLE_BODY = "case"
IMU_SITE = "imu"
ENCODER_SENSOR = "encoder"


@dataclass(frozen=True)
class Rig:
    """A loaded model with the indices the pipeline needs.

    Attributes
    ----------
    model : the MjModel (gravity already set for the scenario's site).
    qadr_gimbal, qadr_mount, qadr_turntable : qpos addresses of those joints (qadr_mount is
        empty for a rigid mount).
    act_pos, act_vel : actuator ids of the position and rate loops, in SERVO_JOINTS order.
    body_vehicle, site_imu : ids of the vehicle body (b-frame) and the IMU site (s-frame).
    """

    path: Path
    model: mujoco.MjModel
    qadr_gimbal: np.ndarray
    qadr_mount: np.ndarray
    qadr_turntable: int
    act_pos: np.ndarray
    act_vel: np.ndarray
    body_vehicle: int
    site_imu: int


def _id(model, objtype, name, path):
    i = mujoco.mj_name2id(model, objtype, name)
    if i < 0:
        kind = mujoco.mjtObj(objtype).name.removeprefix("mjOBJ_").lower()
        raise UserError(f"{path}: the model has no {kind} named '{name}' (rotsins needs it)")
    return i


def load_rig(path=DEFAULT_MODEL, gravity=None):
    """Load and check an MJCF model; ``gravity`` (m/s^2, > 0) overrides the model's gravity.

    Raises UserError naming the file for a missing file, an MJCF that does not compile, a missing
    joint/actuator/body/site, or a joint of the wrong type. The mount joints are optional: a model
    without them has a rigid mount (the platform welded to the case).
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: MJCF model file not found")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else "compile error"
        raise UserError(f"{path}: MJCF does not compile: {first}") from None
    J, A = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    rigid = all(mujoco.mj_name2id(model, J, n) < 0 for n in MOUNT_JOINTS)
    mount = () if rigid else MOUNT_JOINTS
    want_type = {n: mujoco.mjtJoint.mjJNT_HINGE for n in SERVO_JOINTS + mount[3:]}
    want_type.update({n: mujoco.mjtJoint.mjJNT_SLIDE for n in mount[:3]})
    for name, jtype in want_type.items():
        if model.jnt_type[_id(model, J, name, path)] != jtype:
            raise UserError(f"{path}: joint '{name}' must be of type {jtype.name.removeprefix('mjJNT_').lower()}")
    qadr = {n: int(model.jnt_qposadr[_id(model, J, n, path)]) for n in want_type}
    if gravity is not None:
        model.opt.gravity[:] = (0.0, 0.0, -float(gravity))
    skip_empty_stages(model)
    return Rig(
        path=path,
        model=model,
        qadr_gimbal=np.array([qadr[n] for n in GIMBAL_JOINTS]),
        qadr_mount=np.array([qadr[n] for n in mount], dtype=int),
        qadr_turntable=qadr[TURNTABLE_JOINT],
        act_pos=np.array([_id(model, A, f"{n}_pos", path) for n in SERVO_JOINTS]),
        act_vel=np.array([_id(model, A, f"{n}_vel", path) for n in SERVO_JOINTS]),
        body_vehicle=_id(model, mujoco.mjtObj.mjOBJ_BODY, VEHICLE_BODY, path),
        site_imu=_id(model, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE, path),
    )


def skip_empty_stages(model):
    """Switch off MuJoCo's collision detection if no two geoms of ``model`` can touch, and its
    constraint stage too if the model has no constraint either; returns the mjtDisableBit set.

    MuJoCo runs its broadphase every step even when every geom has contype = conaffinity = 0
    (this model's are: it has no contacts by design), and assembles an empty constraint problem:
    together a fifth of this model's step (measured: 0.78 x the time). With nothing to detect or
    assemble, the physics is the same to the bit (tests/test_physics.py). A model that can make
    a contact (a geom whose contype meets another's conaffinity, an explicit pair, a flex) keeps
    them, and one with an equality, a joint or tendon limit or dry friction keeps its constraints.
    """
    D = mujoco.mjtDisableBit
    t, a = model.geom_contype, model.geom_conaffinity
    touch = (t[:, None] & a[None, :]) | (a[:, None] & t[None, :])
    np.fill_diagonal(touch, 0)
    skipped = 0
    if not touch.any() and model.npair == 0 and model.nflex == 0:
        skipped = D.mjDSBL_CONTACT
        if (model.neq == 0 and not model.jnt_limited.any() and not model.tendon_limited.any()
                and not model.dof_frictionloss.any() and not model.tendon_frictionloss.any()):
            skipped |= D.mjDSBL_CONSTRAINT
    model.opt.disableflags |= skipped
    return skipped


def lever_arm(rig):
    """The IMU site's offset from the turntable axis (m), in the rotor frame at zero angle (s axes),
    with its axial part removed: what circles the axis as the turntable turns."""
    m = rig.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, TURNTABLE_JOINT)
    rotor = m.jnt_bodyid[j]
    r = d.xmat[rotor].reshape(3, 3).T @ (d.site_xpos[rig.site_imu] - d.xanchor[j])
    u = m.jnt_axis[j]
    return r - (r @ u) * u


def pivot_arm(rig):
    """The IMU site's offset from the swing table's centre (where the gimbal axes meet, the roll
    hinge's anchor), m, in the s-frame with the model at rest: the still point a self-alignment
    measures. It is fixed in s, as its part off the turntable axis turns with the rotor (the
    mount's deflection aside)."""
    m = rig.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, GIMBAL_JOINTS[-1])    # load_rig checked it is there
    return d.site_xmat[rig.site_imu].reshape(3, 3).T @ (d.site_xpos[rig.site_imu] - d.xanchor[j])


def open_rig(scenario, errors=None):
    """The scenario's MJCF model with gravity set to WGS-84 normal gravity at its site, and the
    axis wobble of ``errors`` (a resolved [errors] table) built into it."""
    rig = load_rig(scenario.model_path, gravity=earth.gravity(scenario.latitude, scenario.height))
    if errors is not None:
        apply_wobble(rig, errors["turntable"])
    return rig
