"""Validity filters: what may not reach the simulator."""
import dataclasses

import numpy as np
import pytest

from hot_core.geometry import ToolGeometry
from hot_core.shape import ToolShape
import tool_fixtures
from hot_core.cage import face_corners
from hot_core.shape.config import load_shape_settings
from hot_core.shape.validity import SceneBox, check_shape, is_valid


def kinds(violations):
    return {v.kind for v in violations}


def move(shape, body, corners, delta):
    o = {b: v.copy() for b, v in shape.offsets.items()}
    o[body][corners] += delta
    return shape.with_offsets(o).projected()


@pytest.mark.parametrize("geometry", [tool_fixtures.wrench(), tool_fixtures.side_paddle(), tool_fixtures.touching_prongs()])
def test_rest_tools_are_valid(geometry):
    assert check_shape(ToolShape(geometry)) == []


def test_inverted_part_is_rejected():
    s0 = ToolShape(tool_fixtures.side_paddle())
    panel = s0.cage(2)
    far = face_corners(0, 1).ravel()                   # the panel's outer broad face (+X), 2 mm thick
    s = move(s0, 2, far, [-0.003, 0, 0])               # 3 mm inward: 0.075 of 40 mm, under the 0.125 cap
    assert s.max_normalized_displacement() <= 0.125
    assert "inverted" in kinds(check_shape(s))
    assert panel.body == 2


def test_too_large_displacement_is_rejected():
    s0 = ToolShape(tool_fixtures.wrench())
    s = move(s0, 1, face_corners(1, -1).ravel(), [0, -0.003, 0])   # 3 mm on a 21 mm cube = 0.143
    assert kinds(check_shape(s)) == {"displacement"}


def test_scene_penetration_is_rejected():
    s0 = ToolShape(tool_fixtures.wrench())
    # a wall touching the cube's -X face: legal at rest, crossed once that face bulges out
    wall = SceneBox(center=np.array([-0.0105 - 0.005, -0.0505, 0.0]), half_extents=np.array([0.005, 0.02, 0.02]))
    assert check_shape(s0, [wall]) == []
    free_minus_x = [k for k in face_corners(0, -1).ravel() if k in s0.cages[0].free]
    s = move(s0, 1, free_minus_x, [-0.0005, 0, 0])
    assert kinds(check_shape(s, [wall])) == {"scene_penetration"}
    assert check_shape(s) == []                          # the shape itself is fine
    # the same wall seen from a world pose: shift both by 1 m
    shifted = SceneBox(wall.center + [1.0, 0, 0], wall.half_extents)
    assert not is_valid(s, [shifted], poses=[(np.eye(3), np.array([1.0, 0, 0]))])
    assert is_valid(s, [shifted], poses=[(np.eye(3), np.array([1.002, 0, 0]))])


def test_self_penetration_is_rejected():
    # Prongs 0.2 mm apart at rest: pressing one 0.3 mm into the other is a penetration.
    s0 = ToolShape(tool_fixtures.touching_prongs(gap=0.0002))
    inner = [k for k in face_corners(0, -1).ravel() if k in s0.cage(2).free]   # prong 2 faces prong 3
    s = move(s0, 2, inner, [-0.0003, 0, 0])
    assert kinds(check_shape(s)) == {"self_penetration"}
    s_out = move(s0, 2, inner, [0.0003, 0, 0])           # moving away is fine
    assert check_shape(s_out) == []


def test_parts_touching_at_rest_may_press_together():
    # Touching at rest, they are one welded solid in the printed union (like a scoop's walls).
    s0 = ToolShape(tool_fixtures.touching_prongs())
    inner = [k for k in face_corners(0, -1).ravel() if k in s0.cage(2).free]
    assert check_shape(move(s0, 2, inner, [-0.0003, 0, 0])) == []


def test_disconnected_child_is_rejected():
    s0 = ToolShape(tool_fixtures.wrench())
    # shrink the cube's far face under the +X prong: the prong keeps about 94 % of its contact
    xplus_far = [k for k in face_corners(1, -1).ravel() if s0.cages[0].rest[k, 0] > 0]
    s = move(s0, 1, xplus_far, [-0.0025, 0, 0])
    v = load_shape_settings().validity
    assert check_shape(s, settings=v) == []
    strict = dataclasses.replace(v, min_contact_ratio=0.99)
    bad = check_shape(s, settings=strict)
    assert kinds(bad) == {"disconnected"} and bad[0].body == 2


def test_handle_is_needed_first():
    g = tool_fixtures.wrench()
    broken = ToolGeometry(g.rotation_mode, g.bodies[1:], ())
    with pytest.raises(ValueError, match="handle"):
        ToolShape(broken)
