"""Hand-built tool geometries for tests and demos of the shape layer.

They follow the grammar's placement rules (a child's attach face lies on its
parent's face, parts touch but never overlap) with the library sizes of
config/assets.yaml, so they stand in for designs until the grammar emits them.
"""
from __future__ import annotations

import numpy as np

from hot_core.geometry import Body, Group, ToolGeometry

HANDLE_HALF = np.array([0.0045, 0.04, 0.0045])
CUBE_HALF = np.full(3, 0.0105)
# a small cuboid hangs by its local +Z face; here local Z is the handle's Y
PRONG_HALF = np.array([0.003465, 0.007035, 0.003465])
PANEL_HALF_SIDE = np.array([0.001, 0.02, 0.02])  # panel thin along X when hung on a +X face


def _body(asset, center, half, parent, attach, group=None, leaf=False):
    return Body(asset=asset, center=np.asarray(center, float), half_extents=np.asarray(half, float),
                rotation=np.eye(3), parent=parent, group=group, is_leaf=leaf,
                attach_normal=None if attach is None else np.asarray(attach, float))


def handle() -> Body:
    return _body("handle", [0, 0, 0], HANDLE_HALF, -1, None)


def wrench() -> ToolGeometry:
    """Handle; a cube on the -Y end cap; two prongs on the cube's far face at x = +-7 mm."""
    cube_c = [0, -HANDLE_HALF[1] - CUBE_HALF[1], 0]
    prong_y = cube_c[1] - CUBE_HALF[1] - PRONG_HALF[1]
    bodies = (
        handle(),
        _body("cube", cube_c, CUBE_HALF, 0, [0, 1, 0], group=0),
        _body("small_cuboid", [0.007, prong_y, 0], PRONG_HALF, 1, [0, 1, 0], group=0, leaf=True),
        _body("small_cuboid", [-0.007, prong_y, 0], PRONG_HALF, 1, [0, 1, 0], group=0, leaf=True),
    )
    marker = np.mean([bodies[2].center, bodies[3].center], axis=0)
    return ToolGeometry("roll", bodies, (Group("torque", 1, (2, 3), marker),))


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
    """The wrench with its prongs moved together until they are `gap` metres apart at x = 0
    (siblings, not adjacent; with gap 0 they touch)."""
    g = wrench()
    b = list(g.bodies)
    for i, sx in ((2, 1), (3, -1)):
        old = b[i]
        b[i] = _body(old.asset, [sx * (PRONG_HALF[0] + gap / 2), old.center[1], 0], PRONG_HALF, 1, [0, 1, 0],
                     group=0, leaf=True)
    return ToolGeometry(g.rotation_mode, tuple(b), g.groups)
