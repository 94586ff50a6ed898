"""The shaft around the mechanism, placed for a machine: every scene height that parameters set.

``models/scene.xml`` holds the fixed geometry: plan positions and sizes of the landings, doors,
walls, pit floor and machine beam, the top of the shaft, materials, lights and cameras. What
depends on :class:`~hoisttwin.params.HoistParams` is placed here, in :func:`place_scene`, and
nowhere else; :func:`hoisttwin.plant.mujoco_twin.build_spec` calls it for ``scene=True``, so the
twin's scene and the rendered picture (:func:`hoisttwin.viz.render.scene_spec`) are one model.

The rope lengths fix the car floor level at the two landings: with the car at the top landing
(q4 = 0) its rope end hangs ``L0`` below the sheave axis, at the bottom landing ``L0 + L_tot``.
From these two levels follow the landing slabs, marks and doors, the pit floor
(:data:`PIT_DEPTH_M` below the bottom landing), the walls down to it, the labelled height marks
every :data:`MARK_SPACING_M` of travel and the framing of the whole-shaft cameras.

Two more pieces are added here because MJCF cannot add them from ``scene.xml``: they belong to
bodies of the included ``hoist.xml`` (an included body cannot be reopened). The ``car`` camera
rides on the car body, and the sheave's spoke ``sheave_spoke_a`` becomes a single index spoke
of one radius ``r``, so the drawn sheave has no four-fold symmetry: at 30 fps and 30 rad/s it
turns 1 rad per frame, more than the π/4 at which a symmetric cross appears to spin backwards;
one index spoke reads correctly up to π rad per frame (94 rad/s). All of it is visual (no
contact, no mass): the dynamics of the scene and of the bare mechanism are the same.

This module does not import ``mujoco`` at import time: the renderer reads its constants before
it has chosen the OpenGL backend, and MuJoCo fixes ``MUJOCO_GL`` when it is first imported.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import mujoco

    from hoisttwin.params import HoistParams

__all__ = ["place_scene", "PIT_DEPTH_M", "MARK_SPACING_M", "LABEL_GROUP", "PANEL_GROUP"]

#: Pit depth below the bottom landing, m (real pits: 1–2 m, with buffers). The car drawn with
#: exaggerated rope stretch sinks below the bottom landing (0.35–0.45 m at ×100) into it.
PIT_DEPTH_M = 1.5
#: Spacing of the labelled height marks on the back wall, m (its panels are 1 m squares).
MARK_SPACING_M = 5.0
#: Site group of the text labels (height marks, landings); nothing else is in it, so a viewer
#: can show exactly the labels.
LABEL_GROUP = 4
#: Geom group of the textured wall faces in ``models/scene.xml`` (``group="2"`` there): a viewer
#: hides them where their 1 m panels would alias (the small whole-shaft strip).
PANEL_GROUP = 2
#: Margins of the whole-shaft cameras: the orthographic ``shaft`` camera shows 2 % more than
#: the shaft's height, the perspective ``overview`` 8 % more.
_SHAFT_MARGIN, _OVERVIEW_MARGIN = 1.02, 1.08


def place_scene(spec: mujoco.MjSpec, params: HoistParams) -> None:
    """Place the scene of ``models/scene.xml`` for ``params`` (in place).

    Called by :func:`~hoisttwin.plant.mujoco_twin.build_spec` after it has set the mechanism
    from the parameters (the sheave spokes are already fitted to the radius).

    * landings (slab, floor-level mark, door) at the car floor level with q4 = 0 and with
      q4 = −L_tot, each with a label site naming its q4;
    * the pit floor :data:`PIT_DEPTH_M` below the bottom landing; the back wall and the wall
      faces from the top of the shaft (fixed in ``scene.xml``) down to it;
    * a level mark across the back wall every :data:`MARK_SPACING_M` of travel, labelled with
      the car position q4 at which the car floor is level with it (labels: sites in group
      :data:`LABEL_GROUP`, named by their text);
    * the ``shaft`` (orthographic strip), ``overview`` and ``follow_car`` cameras at
      mid-shaft, the first two framed on the whole shaft;
    * the ``car`` camera on the car body, aimed at the cabin;
    * the sheave's index spoke: ``sheave_spoke_a`` shortened to one radius and coloured.

    Parameters
    ----------
    spec : mujoco.MjSpec
        ``scene.xml`` loaded, with the mechanism set from ``params``.
    params : HoistParams
        Machine parameters: the rope lengths ``L0`` and ``L_tot`` and the sheave radius.
    """
    cabin = spec.geom("car_cabin")
    floor = float(cabin.pos[2] - cabin.size[2])  # car floor relative to its rope end (< 0)
    L0, Ltot = params.rope.length_beyond_travel_m, params.rope.travel_m
    top, bottom = -L0 + floor, -(L0 + Ltot) + floor
    for name, level in (("top", top), ("bottom", bottom)):
        _place_landing(spec, name, level)
    shaft_top, pit = _place_shaft(spec, bottom)
    _add_labels(spec, top, bottom)
    _frame_cameras(spec, shaft_top, pit)
    _add_car_camera(spec)
    _mark_index_spoke(spec, params.machine.sheave_radius_m)


def _place_landing(spec: mujoco.MjSpec, name: str, level: float) -> None:
    """Slab below, mark and door above the floor ``level`` (m) of landing ``name``."""
    slab = spec.geom(f"landing_{name}")
    slab.pos = [slab.pos[0], slab.pos[1], level - slab.size[2]]
    for part in ("mark", "door"):
        g = spec.geom(f"landing_{name}_{part}")
        g.pos = [g.pos[0], g.pos[1], level + g.size[2]]


def _place_shaft(spec: mujoco.MjSpec, bottom: float) -> tuple[float, float]:
    """Pit floor and walls for the bottom landing at ``bottom`` (m): (shaft top, pit floor)."""
    pit = spec.geom("pit_floor")
    pit_z = bottom - PIT_DEPTH_M
    pit.pos = [pit.pos[0], pit.pos[1], pit_z]
    wall = spec.geom("back_wall")
    shaft_top = float(wall.pos[2] + wall.size[2])  # fixed in scene.xml; the wall grows down
    half = 0.5 * (shaft_top - pit_z)
    wall.size = [wall.size[0], wall.size[1], half]
    wall.pos = [wall.pos[0], wall.pos[1], 0.5 * (shaft_top + pit_z)]
    # The faces are planes: half-extents along their local axes, local y (back face) or local
    # x (side faces) along world z.
    face = spec.geom("back_wall_face")
    face.pos = [face.pos[0], face.pos[1], wall.pos[2]]
    face.size = [face.size[0], half, face.size[2]]
    for name in ("wall_left", "wall_right"):
        g = spec.geom(name)
        g.pos = [g.pos[0], g.pos[1], wall.pos[2]]
        g.size = [half, g.size[1], g.size[2]]
    return shaft_top, pit_z


def _add_labels(spec: mujoco.MjSpec, top: float, bottom: float) -> None:
    """Height marks on the back wall and label sites for them and the two landings."""
    import mujoco  # not at module level: see the module docstring

    wall, face = spec.geom("back_wall"), spec.geom("back_wall_face")
    mark_y = float(face.pos[1]) - 0.003  # just in front of the panels
    label_x = float(wall.pos[0] - wall.size[0]) + 0.1  # at the landing side, left of the car
    for i in range(1, int(math.floor((top - bottom) / MARK_SPACING_M - 1e-9)) + 1):
        q4 = -i * MARK_SPACING_M
        spec.worldbody.add_geom(
            name=f"height_mark_{i:03d}", type=mujoco.mjtGeom.mjGEOM_BOX, group=1, contype=0,
            conaffinity=0, pos=[float(wall.pos[0]), mark_y, top + q4],
            size=[float(wall.size[0]), 0.002, 0.02], material="beam")
        spec.worldbody.add_site(name=f"{q4:g} m", group=LABEL_GROUP, size=[0.001, 0, 0],
                                pos=[label_x, mark_y, top + q4 + 0.1])
    for name, level, q4 in (("top", top, 0.0), ("bottom", bottom, bottom - top)):
        # At the front edge of the landing slab (y = -0.9), above its floor-level mark.
        spec.worldbody.add_site(name=f"{name} landing (q4 = {q4:g} m)", group=LABEL_GROUP,
                                size=[0.001, 0, 0], pos=[label_x, -0.9, level + 0.12])


def _frame_cameras(spec: mujoco.MjSpec, z_hi: float, z_lo: float) -> None:
    """Put the mid-shaft cameras at mid-height of the shaft from ``z_lo`` to ``z_hi`` (m)."""
    mid = 0.5 * (z_hi + z_lo)
    for name in ("shaft", "follow_car"):
        cam = spec.camera(name)
        cam.pos = [cam.pos[0], cam.pos[1], mid]
    # Orthographic: fovy is the visible height in metres.
    spec.camera("shaft").fovy = (z_hi - z_lo) * _SHAFT_MARGIN
    # The overview keeps its horizontal bearing from scene.xml and backs off until the whole
    # shaft fits its vertical field of view.
    over = spec.camera("overview")
    wall = spec.geom("back_wall")
    target = np.array([float(wall.pos[0]), 0.0, mid])
    direction = np.asarray(over.pos, float) - np.array([target[0], 0.0, over.pos[2]])
    direction /= np.linalg.norm(direction)
    dist = 0.5 * (z_hi - z_lo) * _OVERVIEW_MARGIN / math.tan(math.radians(over.fovy) / 2)
    eye = target + dist * direction
    over.pos = eye.tolist()
    _aim(over, eye, target)


def _add_car_camera(spec: mujoco.MjSpec) -> None:
    """The ``car`` camera on the car body: in front of the cabin, a little above and right."""
    # The car body frame is the rope end on the crosshead; aim at the cabin's centre.
    cabin = spec.geom("car_cabin")
    centre = np.array([float(cabin.pos[0]) + 0.4, 0.0, float(cabin.pos[2]) + 0.3])
    eye = centre + np.array([1.6, -9.5, 1.2])
    cam = spec.body("car").add_camera(name="car", pos=eye.tolist(), fovy=36.0)
    _aim(cam, eye, centre)


def _mark_index_spoke(spec: mujoco.MjSpec, r: float) -> None:
    """Shorten ``sheave_spoke_a`` to one radius ``r`` (m) from the axis, in the mark colour."""
    spoke = spec.geom("sheave_spoke_a")
    half = 0.5 * 0.95 * r  # the 0.95·r of the spokes build_spec fits to the sheave
    spoke.size = [half, spoke.size[1], spoke.size[2]]
    # 2 mm in front of the other spoke, so the two do not fight for the same pixels.
    spoke.pos = [half, spoke.pos[1] - 0.002, spoke.pos[2]]
    spoke.material = "mark"


def _aim(camera: mujoco.MjsCamera, eye: np.ndarray, target: np.ndarray) -> None:
    """Orient ``camera`` at ``eye`` to look at ``target`` with a level horizon (``xyaxes``)."""
    import mujoco  # not at module level: see the module docstring

    fwd = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    camera.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    camera.alt.xyaxes = [*right.tolist(), *up.tolist()]
