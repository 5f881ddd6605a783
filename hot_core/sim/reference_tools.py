"""The paper's four reference tools as ToolGeometry, used when hot_core.design
(the grammar's Design and reference_design) is not available.

Placements follow hot_facts section 4 in the handle frame (metres): the handle
is centred at the origin along Y, heads hang at the -Y end (y = -0.04).
"""
from __future__ import annotations

import numpy as np

from hot_core.geometry import Body, Group, ToolGeometry

HANDLE_HALF = np.array([0.0045, 0.04, 0.0045])
CUBE = 0.0105
SMALL = (0.003465, 0.007035)   # half cross-section, half length
PANEL = (0.02, 0.001)          # half width, half thickness


def _handle() -> Body:
    return Body("handle", np.zeros(3), HANDLE_HALF.copy(), np.eye(3), -1, None, False)


def _box(asset, c, h, parent, group, leaf, n=None) -> Body:
    return Body(asset, np.asarray(c, float), np.asarray(h, float), np.eye(3), parent, group, leaf,
                None if n is None else np.asarray(n, float))


def torque_wrench(mode: str = "roll") -> ToolGeometry:
    """Cube on the end cap, two small cuboids on its far face at +-7 mm: a two-prong jaw."""
    yc = -0.04 - CUBE
    yl = yc - CUBE - SMALL[1]
    hs = (SMALL[0], SMALL[1], SMALL[0])
    bodies = (_handle(),
              _box("cube", (0, yc, 0), (CUBE,) * 3, 0, 0, False, (0, 1, 0)),
              _box("small_cuboid", (0.007, yl, 0), hs, 1, 0, True, (0, 1, 0)),
              _box("small_cuboid", (-0.007, yl, 0), hs, 1, 0, True, (0, 1, 0)))
    return ToolGeometry(mode, bodies, (Group("torque", 1, (2, 3), np.array([0.0, yl, 0.0])),))


def sweep_panel(mode: str = "pitch") -> ToolGeometry:
    """One panel on the end cap, its broad faces normal to the sweep direction (handle x)."""
    yc = -0.04 - PANEL[0]
    bodies = (_handle(), _box("panel", (0, yc, 0), (PANEL[1], PANEL[0], PANEL[0]), 0, 0, True, (0, 1, 0)))
    return ToolGeometry(mode, bodies, (Group("sweep", 1, (1,), np.array([0.0, yc - PANEL[0], 0.0])),))


def scoop_box(mode: str = "pitch") -> ToolGeometry:
    """Four panels: a back wall on the end cap, two side walls and a floor folded toward -x."""
    w, t = PANEL
    yc = -0.04 - w
    xs = -t - w
    back = _box("panel", (0, yc, 0), (t, w, w), 0, 0, False, (0, 1, 0))
    side_a = _box("panel", (xs, yc, w - t), (w, w, t), 1, 0, True, (1, 0, 0))
    side_b = _box("panel", (xs, yc, -(w - t)), (w, w, t), 1, 0, True, (1, 0, 0))
    floor = _box("panel", (xs, -0.08 + t, 0), (w, t, w - 2 * t), 1, 0, True, (1, 0, 0))
    marker = np.mean([side_a.center, side_b.center, floor.center], axis=0)
    return ToolGeometry(mode, (_handle(), back, side_a, side_b, floor), (Group("scoop", 1, (2, 3, 4), marker),))


def claw_hammer(mode: str = "roll") -> ToolGeometry:
    """A cube on handle face 3 (-x side) as the hammer, a cube on face 1 (+x) with two prongs as the claw."""
    y = -0.04
    hammer = _box("cube", (-0.0045 - CUBE, y, 0), (CUBE,) * 3, 0, 0, True, (-1, 0, 0))
    claw = _box("cube", (0.0045 + CUBE, y, 0), (CUBE,) * 3, 0, 1, False, (1, 0, 0))
    xl = 0.0045 + 2 * CUBE + SMALL[1]
    hs = (SMALL[1], SMALL[0], SMALL[0])
    p1 = _box("small_cuboid", (xl, y + 0.007, 0), hs, 2, 1, True, (1, 0, 0))
    p2 = _box("small_cuboid", (xl, y - 0.007, 0), hs, 2, 1, True, (1, 0, 0))
    groups = (Group("hammer", 1, (1,), np.array([-0.0045 - 2 * CUBE, y, 0.0])),
              Group("extract", 2, (3, 4), np.array([xl, y, 0.0])))
    return ToolGeometry(mode, (_handle(), hammer, claw, p1, p2), groups)


REFERENCE_TOOLS = {
    "torque_bolt": torque_wrench,
    "sweep_balls": sweep_panel,
    "scoop_balls": scoop_box,
    "hammer_extract_nail": claw_hammer,
}


def reference_geometry(task: str) -> ToolGeometry:
    """The reference tool's geometry, from hot_core.design when the grammar provides it."""
    try:
        from hot_core.design import reference_design  # provided by the grammar
        return reference_design(task).geometry()
    except ImportError:
        pass
    if task not in REFERENCE_TOOLS:
        raise KeyError(f"no reference tool for task {task!r}")
    return REFERENCE_TOOLS[task]()
