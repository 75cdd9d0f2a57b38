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
VEHICLE_BODY = "case"
IMU_SITE = "imu"
ACCEL_SITES = ("accel_x", "accel_y", "accel_z")    # the accelerometers, in the IMU block


@dataclass(frozen=True)
class Rig:
    """A loaded model with the indices the pipeline needs.

    The turntable's axes are the model's own: the hinges on the chain from the vehicle body to
    the IMU site other than the mount's, outer to inner (:func:`turntable_joints`). Each is named
    by its axis in its own body ("x", "y" or "z"; the bodies of that chain are not rotated at zero
    angles, so C_bs = R_1(alpha_1) .. R_k(alpha_k), rotations.dcm_bs), is driven by a servo of
    actuators "<joint>_pos" and "<joint>_vel" like the gimbals, and read by a jointpos sensor (its
    encoder). Adding an axis is a change of the MJCF only.

    Attributes
    ----------
    model : the MjModel (gravity already set for the scenario's site).
    qadr_gimbal, qadr_mount : qpos addresses of those joints (qadr_mount is empty for a rigid mount).
    turntable_axes : the k axes' names, outer to inner, e.g. ("z",) or ("z", "x").
    jnt_turntable, qadr_turntable, sensor_encoder : (k,) their joint ids, qpos addresses and
        encoder sensor ids.
    act_pos, act_vel : (3 + k,) actuator ids of the position and rate loops, the gimbals in
        GIMBAL_JOINTS order, then the turntable axes.
    body_vehicle, site_imu : ids of the vehicle body (b-frame) and the IMU site (s-frame).
    lever_arms : (3, 3) m, the drawing's inner lever arms: row i the position of accelerometer i
        (site ACCEL_SITES[i]) relative to the IMU site, in s; all zero for a model without those
        sites (a point IMU). See :func:`accel_lever_arms`.
    """

    path: Path
    model: mujoco.MjModel
    qadr_gimbal: np.ndarray
    qadr_mount: np.ndarray
    turntable_axes: tuple
    jnt_turntable: np.ndarray
    qadr_turntable: np.ndarray
    sensor_encoder: np.ndarray
    act_pos: np.ndarray
    act_vel: np.ndarray
    body_vehicle: int
    site_imu: int
    lever_arms: np.ndarray


def _id(model, objtype, name, path):
    i = mujoco.mj_name2id(model, objtype, name)
    if i < 0:
        kind = mujoco.mjtObj(objtype).name.removeprefix("mjOBJ_").lower()
        raise UserError(f"{path}: the model has no {kind} named '{name}' (rotsins needs it)")
    return i


def load_rig(path=DEFAULT_MODEL, gravity=None):
    """Load and check an MJCF model; ``gravity`` (m/s^2, > 0) overrides the model's gravity.

    Raises UserError naming the file for a missing file, an MJCF that does not compile (MuJoCo's
    message whole), a non-positive timestep, mass or inertia (check_physical), a missing
    joint/actuator/body/site/encoder, a joint of the wrong type, or a turntable axis that is not
    one of its body's axes (turntable_joints). The mount joints are optional: a model without them
    has a rigid mount (the platform welded to the case).
    """
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: MJCF model file not found")
    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        whole = "; ".join(line.strip().rstrip(":") for line in str(exc).splitlines() if line.strip()) or "compile error"
        raise UserError(f"{path}: MJCF does not compile: {whole}") from None
    check_physical(model, path)
    J, A = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    rigid = all(mujoco.mj_name2id(model, J, n) < 0 for n in MOUNT_JOINTS)
    mount = () if rigid else MOUNT_JOINTS
    want_type = {n: mujoco.mjtJoint.mjJNT_HINGE for n in GIMBAL_JOINTS + mount[3:]}
    want_type.update({n: mujoco.mjtJoint.mjJNT_SLIDE for n in mount[:3]})
    for name, jtype in want_type.items():
        if model.jnt_type[_id(model, J, name, path)] != jtype:
            raise UserError(f"{path}: joint '{name}' must be of type {jtype.name.removeprefix('mjJNT_').lower()}")
    qadr = {n: int(model.jnt_qposadr[_id(model, J, n, path)]) for n in want_type}
    vehicle = _id(model, mujoco.mjtObj.mjOBJ_BODY, VEHICLE_BODY, path)
    site = _id(model, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE, path)
    axes, joints = turntable_joints(model, vehicle, site, path)
    servos = list(GIMBAL_JOINTS) + [model.joint(j).name for j in joints]
    if gravity is not None:
        model.opt.gravity[:] = (0.0, 0.0, -float(gravity))
    skip_empty_stages(model)
    return Rig(
        path=path,
        model=model,
        qadr_gimbal=np.array([qadr[n] for n in GIMBAL_JOINTS]),
        qadr_mount=np.array([qadr[n] for n in mount], dtype=int),
        turntable_axes=axes,
        jnt_turntable=np.array(joints),
        qadr_turntable=model.jnt_qposadr[joints].astype(int),
        sensor_encoder=np.array([_encoder(model, j, path) for j in joints]),
        act_pos=np.array([_id(model, A, f"{n}_pos", path) for n in servos]),
        act_vel=np.array([_id(model, A, f"{n}_vel", path) for n in servos]),
        body_vehicle=vehicle,
        site_imu=site,
        lever_arms=accel_lever_arms(model, site, path),
    )


def accel_lever_arms(model, site, path):
    """(3, 3) m: row i the site ACCEL_SITES[i] relative to the IMU site ``site``, in s (both on
    the IMU body, oriented as it); zeros for a model with none of the three (a point IMU). A
    UserError naming ``path`` for some but not all three, one on another body, or one rotated
    against the IMU site (an accelerometer's input axis is the s-frame's)."""
    S = mujoco.mjtObj.mjOBJ_SITE
    ids = [mujoco.mj_name2id(model, S, n) for n in ACCEL_SITES]
    if all(i < 0 for i in ids):
        return np.zeros((3, 3))
    for name, i in zip(ACCEL_SITES, ids):
        if i < 0:
            raise UserError(f"{path}: the model has site(s) {', '.join(n for n, j in zip(ACCEL_SITES, ids) if j >= 0)} "
                            f"but no site named '{name}' (allowed: all three accelerometer sites or none)")
        if model.site_bodyid[i] != model.site_bodyid[site]:
            raise UserError(f"{path}: site '{name}' is not on the body of site '{IMU_SITE}' (allowed: the IMU block's)")
        if not np.array_equal(model.site_quat[i], model.site_quat[site]):
            raise UserError(f"{path}: site '{name}' is rotated against site '{IMU_SITE}' (allowed: oriented as it)")
    return np.array([model.site_pos[i] - model.site_pos[site] for i in ids])


def check_physical(model, path):
    """Refuse, naming ``path`` and the element, what MuJoCo compiles but cannot simulate: a
    timestep that is not positive, a body (but the world) whose mass or a principal moment of
    inertia is not positive (a negative mass compiles and runs, to nonsense)."""
    if not model.opt.timestep > 0.0:
        raise UserError(f"{path}: <option timestep=\"{model.opt.timestep:g}\">: allowed > 0 s")
    for b in range(1, model.nbody):
        mass, inertia = model.body_mass[b], model.body_inertia[b]
        if not (mass > 0.0 and (inertia > 0.0).all()):
            raise UserError(f"{path}: body '{model.body(b).name}' compiles to mass {mass:g} kg and principal inertia "
                            f"{' '.join(f'{i:g}' for i in inertia)} kg m^2: allowed > 0 each (MuJoCo makes a "
                            "negative mass 0)")


def turntable_joints(model, vehicle, site, path):
    """The turntable's axes of a model: (their names, their joint ids), outer to inner, the
    hinges on the chain from body ``vehicle`` to site ``site`` other than the mount's (see Rig);
    a UserError naming ``path`` if there is none, if one is not a hinge about its body's x, y or
    z, if two share a name, or if a body of that chain is rotated against the vehicle."""
    chain, b = [], model.site_bodyid[site]
    while b != vehicle:
        if b == 0:
            raise UserError(f"{path}: the site '{IMU_SITE}' is not carried by the body '{VEHICLE_BODY}'")
        chain.append(b)
        b = model.body_parentid[b]
    for b in chain:
        if not np.array_equal(model.body_quat[b], [1.0, 0.0, 0.0, 0.0]):
            raise UserError(f"{path}: body '{model.body(b).name}' is rotated against '{VEHICLE_BODY}' at zero angles "
                            "(allowed: no rotation from the case to the IMU, so that the turntable's axes are the case's)")
    if not np.array_equal(model.site_quat[site], [1.0, 0.0, 0.0, 0.0]):
        raise UserError(f"{path}: site '{IMU_SITE}' is rotated against its body (allowed: none, the s-frame is the IMU body's)")
    joints = [j for b in reversed(chain) for j in range(model.body_jntadr[b], model.body_jntadr[b] + model.body_jntnum[b])
              if model.joint(j).name not in MOUNT_JOINTS]
    if not joints:
        raise UserError(f"{path}: no turntable: no hinge between the body '{VEHICLE_BODY}' and the site '{IMU_SITE}' "
                        "but the mount's")
    axes = []
    for j in joints:
        name, u = model.joint(j).name, model.jnt_axis[j]
        hits = np.flatnonzero(u == 1.0)
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or len(hits) != 1 or np.count_nonzero(u) != 1:
            raise UserError(f"{path}: turntable joint '{name}' must be a hinge about its body's x, y or z axis "
                            f"(axis=\"1 0 0\", \"0 1 0\" or \"0 0 1\")")
        axes.append("xyz"[hits[0]])
    if len(set(axes)) < len(axes):
        raise UserError(f"{path}: turntable axes {', '.join(axes)}: two turn about the same axis name")
    return tuple(axes), joints


def _encoder(model, joint, path):
    """The id of the jointpos sensor reading ``joint`` (its encoder)."""
    for i in range(model.nsensor):
        if model.sensor_type[i] == mujoco.mjtSensor.mjSENS_JOINTPOS and model.sensor_objid[i] == joint:
            return i
    raise UserError(f"{path}: no jointpos sensor on turntable joint '{model.joint(joint).name}' (its encoder; "
                    "rotsins needs it)")


def skip_empty_stages(model):
    """Switch off MuJoCo's collision detection if no two geoms of ``model`` can touch, and its
    constraint stage too if the model has no constraint either; returns the mjtDisableBit set.

    MuJoCo runs its broadphase every step even when every geom has contype = conaffinity = 0
    (this model's are: it has no contacts by design), and assembles an empty constraint problem:
    together a fifth of this model's step (docs/performance.md). With nothing to detect or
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


def _at_rest(rig):
    """The model's MjData at its reference pose (every joint at zero)."""
    d = mujoco.MjData(rig.model)
    mujoco.mj_kinematics(rig.model, d)
    return d


def _centre(rig, d):
    """Where the turntable's axes meet (world, at rest ``d``): the innermost axis's point nearest
    the one outside it; with one axis, None."""
    if len(rig.jnt_turntable) == 1:
        return None
    j, o = rig.jnt_turntable[-1], rig.jnt_turntable[-2]
    u, w, dp = d.xaxis[j], d.xaxis[o], d.xanchor[o] - d.xanchor[j]
    return d.xanchor[j] + u * (dp @ u - (dp @ w) * (w @ u)) / (1.0 - (w @ u) ** 2)


def lever_arm(rig):
    """The IMU site's offset (m) from the turntable's centre, in the innermost rotor's frame at
    zero angles (the s axes), what turns about the axes: with one axis, from that axis with its
    axial part removed (what circles it); with more, from where the axes meet (the point of the
    innermost axis nearest the one outside it, the point the chain turns the site about)."""
    m, d = rig.model, _at_rest(rig)
    j = rig.jnt_turntable[-1]
    R = d.xmat[m.jnt_bodyid[j]].reshape(3, 3)
    centre = _centre(rig, d)
    if centre is None:
        r = R.T @ (d.site_xpos[rig.site_imu] - d.xanchor[j])
        u = m.jnt_axis[j]
        return r - (r @ u) * u
    return R.T @ (d.site_xpos[rig.site_imu] - centre)


def pivot_arm(rig):
    """The IMU site's offset from the swing table's centre (where the gimbal axes meet, the roll
    hinge's anchor), m, in the s-frame with the model at rest: the still point a self-alignment
    measures. With one axis through the table's centre it is fixed in s, as its part off the axis
    turns with the rotor (the mount's deflection aside); the part that turns with inner axes is
    pivot_turning's."""
    m, d = rig.model, _at_rest(rig)
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, GIMBAL_JOINTS[-1])    # load_rig checked it is there
    return d.site_xmat[rig.site_imu].reshape(3, 3).T @ (d.site_xpos[rig.site_imu] - d.xanchor[j])


def pivot_turning(rig):
    """c_b (3,), m, in the vehicle's axes: where the turntable's axes meet, from the outer axis's
    point nearest the swing table's centre. The pivot arm (pivot_arm) at the turntable's angles
    alpha is then r_s = pivot_arm + C_sb(alpha) c_b - c_b: c_b lies along the outer axis and
    turns in s with the inner ones only; with one axis it is zero (the arm fixed in s)."""
    m, d = rig.model, _at_rest(rig)
    centre = _centre(rig, d)
    if centre is None:
        return np.zeros(3)
    j1 = rig.jnt_turntable[0]
    u, a = d.xaxis[j1], d.xanchor[j1]
    pivot = d.xanchor[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, GIMBAL_JOINTS[-1])]
    foot = a + ((pivot - a) @ u) * u
    return d.xmat[rig.body_vehicle].reshape(3, 3).T @ (centre - foot)


def open_rig(scenario, errors=None):
    """The scenario's MJCF model with gravity set to WGS-84 normal gravity at its site, and the
    axis wobble of ``errors`` (a resolved [errors] table) built into it."""
    rig = load_rig(scenario.model_path, gravity=earth.gravity(scenario.latitude, scenario.height))
    if errors is not None:
        apply_wobble(rig, errors["turntable"])
    return rig
