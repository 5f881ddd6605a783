"""Hand-built tool geometries for the shape-layer tests (not reference tools: those
are the task YAMLs' reference_tool sections, hot_core.design.reference_design).

They follow the grammar's placement rules (a child's attach face lies on its
parent's face, parts touch but never overlap) with the library sizes of
config/assets.yaml.
"""
from __future__ import annotations

import numpy as np

from hot_core.design import Design
from hot_core.geometry import Body, Group, ToolGeometry

HANDLE_HALF = np.array([0.0045, 0.04, 0.0045])
CUBE_HALF = np.full(3, 0.0105)
PANEL_HALF_SIDE = np.array([0.001, 0.02, 0.02])  # panel thin along X when hung on a +X face


def _body(asset, center, half, parent, attach, group=None, leaf=False):
    return Body(asset=asset, center=np.asarray(center, float), half_extents=np.asarray(half, float),
                rotation=np.eye(3), parent=parent, group=group, is_leaf=leaf,
                attach_normal=None if attach is None else np.asarray(attach, float))


def handle() -> Body:
    return _body("handle", [0, 0, 0], HANDLE_HALF, -1, None)


def _link(asset, parent, face, dock, starts=False):
    return {"asset": asset, "parent": parent, "parent_face": face, "parent_dock": dock, "child_face": 0,
            "child_dock": 0, "facing": 0, "starts_group": starts}


def wrench() -> ToolGeometry:
    """A cube on the -Y end cap, two prongs on its far face at x = +-7 mm (body 2 at +x): a
    two-prong wrench (the bolt task's reference tool built on the cube's other two off-centre
    docks, so its prongs lie along handle x; the reference's lie along z)."""
    structure = {"rotation_mode": "roll",
                 "links": [_link("cube", 0, 5, 0, True), _link("small_cuboid", 1, 4, 4), _link("small_cuboid", 1, 4, 3)],
                 "groups": [{"label": "torque", "root": 1, "leaves": [2, 3]}]}
    return Design(task="holding", structure=structure).geometry()


def side_paddle() -> ToolGeometry:
    """Handle; a cube on the handle's +X side at the head end; a panel on the cube's +X face."""
    cube_c = [HANDLE_HALF[0] + CUBE_HALF[0], -HANDLE_HALF[1], 0]
    panel_c = [cube_c[0] + CUBE_HALF[0] + PANEL_HALF_SIDE[0], cube_c[1], 0]
    bodies = (
        handle(),
        _body("cube", cube_c, CUBE_HALF, 0, [-1, 0, 0], group=0),
        _body("panel", panel_c, PANEL_HALF_SIDE, 1, [-1, 0, 0], group=0, leaf=True),
    )
    marker = np.array(panel_c) + [PANEL_HALF_SIDE[0], 0, 0]
    return ToolGeometry("yaw", bodies, (Group("sweep", 1, (2,), marker),))


def touching_prongs(gap: float = 0.0) -> ToolGeometry:
    """The wrench with its prongs moved together until they are `gap` metres apart
    (siblings, not adjacent; with gap 0 they touch)."""
    g = wrench()
    b = list(g.bodies)
    axis = int(np.argmax(np.abs(b[2].center - b[3].center)))   # the axis that separates the prongs
    for i in (2, 3):
        old = b[i]
        c = old.center.copy()
        c[axis] = np.sign(old.center[axis]) * (old.half_extents[axis] + gap / 2)
        b[i] = Body(old.asset, c, old.half_extents.copy(), old.rotation, old.parent, old.group, old.is_leaf,
                    old.attach_normal)
    marker = np.mean([b[2].center, b[3].center], axis=0)
    return ToolGeometry(g.rotation_mode, tuple(b), (Group("torque", 1, (2, 3), marker),), g.handle_radius)
