"""The 3-D scene, built from the MJCF model itself: every body a scene node, every geom a child of
it with the model's size, local pose and colour; the world body's plane is the ground grid.

Geom types: box, cylinder (axis z, both viser's and MuJoCo's), sphere, ellipsoid (a scaled
sphere), capsule (trimesh's capsule, the same parametrization), mesh (the compiled vertices and
faces). Height fields and SDF geoms are not drawn. Around the model: ENU axes beside the table
with north marked on the ground, the vehicle (b) and IMU (s) triads, and per navigation scheme a
"ghost" of the vehicle case at the estimated attitude, its error magnified, in a row west of the
true one (the side away from the GUI panel).

Frames: viser's world is the MuJoCo world, ENU at the table's foot; positions m, quaternions
w-first (viser's wxyz is MuJoCo's xquat).
"""

import mujoco
import numpy as np
import trimesh

from ..nav.schemes import SCHEMES
from .pose import magnified

G = mujoco.mjtGeom
# Shadow maps cost more than the rest of the scene in a software-rendered browser (swiftshader:
# each frame several times slower); the model reads well without them.
NO_SHADOWS = dict(cast_shadow=False, receive_shadow=False)
GHOST_SPACING = 0.8      # m: the ghosts stand in a row west of the vehicle, this far apart (the
                         # case is 0.44 m wide), on the side away from the GUI panel
GHOST_LABEL_Z = (0.3, 0.42)  # m above the case, alternating, so that long names do not overlap


def _name(model, objtype, i, prefix):
    n = mujoco.mj_id2name(model, objtype, i)
    return n if n else f"{prefix}{i}"


def geom_colour(model, g):
    """(rgb 0..255 tuple, opacity or None) of geom g: its material's colour if it has one."""
    rgba = model.mat_rgba[model.geom_matid[g]] if model.geom_matid[g] >= 0 else model.geom_rgba[g]
    rgb = tuple(int(round(255 * c)) for c in rgba[:3])
    return rgb, (float(rgba[3]) if rgba[3] < 1.0 else None)


def add_geom(scene, name, model, g, colour=None, opacity=None):
    """Add geom g of the model as scene node ``name`` at its pose in its body; ``colour`` and
    ``opacity`` override the model's. Returns the handle, or None for a geom type not drawn."""
    rgb, alpha = geom_colour(model, g)
    rgb, alpha = colour or rgb, opacity if opacity is not None else alpha
    size, kind = model.geom_size[g], model.geom_type[g]
    pose = dict(position=model.geom_pos[g].copy(), wxyz=model.geom_quat[g].copy(), **NO_SHADOWS)
    if kind == G.mjGEOM_BOX:
        return scene.add_box(name, color=rgb, dimensions=2 * size, opacity=alpha, **pose)
    if kind == G.mjGEOM_CYLINDER:
        return scene.add_cylinder(name, radius=size[0], height=2 * size[1], color=rgb, opacity=alpha, **pose)
    if kind == G.mjGEOM_SPHERE:
        return scene.add_icosphere(name, radius=size[0], color=rgb, opacity=alpha, **pose)
    if kind == G.mjGEOM_ELLIPSOID:
        return scene.add_icosphere(name, radius=1.0, scale=tuple(size), color=rgb, opacity=alpha, **pose)
    if kind == G.mjGEOM_CAPSULE:
        m = trimesh.creation.capsule(height=2 * size[1], radius=size[0], count=[16, 16])
        return scene.add_mesh_simple(name, m.vertices, m.faces, color=rgb, opacity=alpha, **pose)
    if kind == G.mjGEOM_MESH:
        k = model.geom_dataid[g]
        v0, nv = model.mesh_vertadr[k], model.mesh_vertnum[k]
        f0, nf = model.mesh_faceadr[k], model.mesh_facenum[k]
        return scene.add_mesh_simple(name, model.mesh_vert[v0:v0 + nv], model.mesh_face[f0:f0 + nf],
                                     color=rgb, opacity=alpha, **pose)
    return None


class ModelScene:
    """The model's bodies as scene nodes under ``/model``; ``update(data)`` moves them to an
    MjData's body poses. Geoms of the world body (other than planes) are drawn where they are."""

    def __init__(self, scene, model):
        self.model = model
        self.bodies = {}
        for b in range(model.nbody):
            bname = _name(model, mujoco.mjtObj.mjOBJ_BODY, b, "body")
            root = "/model" if b == 0 else f"/model/{bname}"      # the world body is /model itself
            frame = scene.add_frame(root, show_axes=False)
            if b:
                self.bodies[b] = frame
            for g in range(model.body_geomadr[b], model.body_geomadr[b] + model.body_geomnum[b]):
                gname = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g, "geom")
                if model.geom_type[g] == G.mjGEOM_PLANE:
                    self._ground(scene, g)
                else:
                    add_geom(scene, f"{root}/{gname}", model, g)

    def _ground(self, scene, g):
        """A plane geom as the ground grid (0.25 m cells, 1 m sections) in the plane's colour."""
        rgb, _ = geom_colour(self.model, g)
        w, h = 2 * self.model.geom_size[g][:2]
        scene.add_grid("/ground", width=w, height=h, cell_size=0.25, section_size=1.0, plane_color=rgb,
                       plane_opacity=1.0, shadow_opacity=0.0, wxyz=self.model.geom_quat[g],
                       position=self.model.geom_pos[g] - [0, 0, 1e-3])     # just below, no z-fighting

    def update(self, data):
        for b, h in self.bodies.items():
            h.position, h.wxyz = data.xpos[b], data.xquat[b]


ENU_AT = (-1.2, -1.2, 0.0)   # m: where the ENU triad stands, clear of the pedestal at the origin


def add_enu_axes(scene, length=0.5):
    """The n-frame (ENU) triad, on the ground beside the table (at the origin the pedestal would
    hide it), with E, N, U labels, and north marked: an arrow along +y beyond the N axis (clear
    of the table, which would cover its label) and the label 'north'."""
    scene.add_frame("/n_frame", axes_length=length, axes_radius=0.008, position=ENU_AT)
    for axis, label in enumerate("ENU"):
        tip = np.zeros(3)
        tip[axis] = length * 1.08
        scene.add_label(f"/n_frame/{label}", f"n: {label}", position=tip)
    x, y0, y1, z = ENU_AT[0], ENU_AT[1] + length * 1.3, ENU_AT[1] + length * 2.3, 0.005
    arrow = np.array([[[x, y0, z], [x, y1, z]], [[x - 0.08, y1 - 0.12, z], [x, y1, z]],
                      [[x + 0.08, y1 - 0.12, z], [x, y1, z]]])
    scene.add_line_segments("/north", arrow, colors=(230, 40, 40), thickness=4.0, thickness_units="screen")
    scene.add_label("/north/label", "north", position=(x, y1 + 0.05, z))


class FrameAxes:
    """A labelled coordinate frame (x red, y green, z blue) that follows a pose."""

    def __init__(self, scene, name, label, length):
        self.frame = scene.add_frame(name, axes_length=length, axes_radius=0.006)
        scene.add_label(f"{name}/label", label, position=(0.0, 0.0, length * 1.1))

    def set(self, position, wxyz):
        self.frame.position, self.frame.wxyz = position, wxyz


class Ghost:
    """A scheme's estimated vehicle: the case's geoms in the scheme's colour, half transparent,
    with a b-frame triad and the scheme's name, the ``k``-th (0, 1, ..) in a row west of the true
    vehicle, at the magnified estimated attitude."""

    def __init__(self, scene, model, case_body, scheme, k):
        self.scheme = scheme
        self.offset = np.array([-(k + 1) * GHOST_SPACING, 0.0, 0.0])
        self.label_at = self.offset + [0.0, 0.0, GHOST_LABEL_Z[k % 2]]
        hexa = SCHEMES[scheme].colour if scheme in SCHEMES else "#c8c83c"
        colour = tuple(int(hexa[k:k + 2], 16) for k in (1, 3, 5))
        self.frame = scene.add_frame(f"/ghost/{scheme}", axes_length=0.3, axes_radius=0.006)
        for g in range(model.body_geomadr[case_body], model.body_geomadr[case_body] + model.body_geomnum[case_body]):
            add_geom(scene, f"/ghost/{scheme}/g{g}", model, g, colour=colour, opacity=0.55)
        self.label = scene.add_label(f"/ghost_label/{scheme}", scheme, position=self.offset)

    def set(self, case_pos, q_true, q_est, gain, shown=True):
        """Place the ghost; ``shown`` False or a NaN estimate (no navigation yet) hides it and its
        label. Returns whether it is drawn."""
        ok = bool(np.isfinite(q_est).all()) and shown
        self.frame.visible = self.label.visible = ok
        if ok:
            self.frame.position = case_pos + self.offset
            self.frame.wxyz = magnified(q_est, q_true, gain)
            self.label.position = case_pos + self.label_at
        return ok
