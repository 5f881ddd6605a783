"""Cage model: anchors, re-placement of children, planarity, DR, mass."""
import numpy as np
import pytest

from hot_core.shape import ShapeError, ToolShape
import tool_fixtures
from hot_core.cage import face_corners
from hot_core.shape.validity import check_shape, contact_area


def random_shape(geometry, seed, scale=0.02):
    s = ToolShape(geometry)
    rng = np.random.default_rng(seed)
    offs = {c.body: rng.standard_normal((8, 3)) * scale * c.ref_length for c in s.cages}
    return s.with_offsets(offs)


def test_zero_shape_is_the_rest_geometry():
    g = tool_fixtures.wrench()
    s = ToolShape(g)
    for c in s.cages:
        b = g.bodies[c.body]
        p = s.corners(c.body)
        assert np.allclose(p.min(axis=0), b.lo, atol=1e-15) and np.allclose(p.max(axis=0), b.hi, atol=1e-15)
        assert s.volume(c.body) == pytest.approx(np.prod(2 * b.half_extents), rel=1e-12)
    assert s.dr_percent() == 0.0


@pytest.mark.parametrize("geometry", [tool_fixtures.wrench(), tool_fixtures.side_paddle()])
def test_anchor_vertices_do_not_move(geometry):
    raw = random_shape(geometry, 3)
    assert raw.anchor_error() > 0          # the raw proposal does push anchors
    s = raw.projected()
    assert s.anchor_error() == 0.0
    for c in s.cages:
        p = s.corners(c.body)
        a = list(c.anchors)
        if c.parent == 0:
            # on the rigid handle the anchors stay exactly where they were
            assert np.array_equal(p[a], c.rest[a])
        else:
            # on a deformed parent they keep their place relative to the parent's face
            carry = s.carry(c.body, s.corners(c.parent))
            assert np.allclose(p[a], carry.apply(c.rest[a]), atol=1e-15)


def test_child_stays_attached_to_deformed_parent():
    g = tool_fixtures.wrench()
    s0 = ToolShape(g)
    cube = s0.cages[0]
    o = np.zeros((8, 3))
    far = face_corners(1, -1).ravel()            # the cube's -Y face carries both prongs
    o[far, 1] = -0.001 + 0.0008 * np.sign(cube.rest[far, 0] - cube.rest[:, 0].mean())  # push out and tilt
    o[far, 0] = 0.0004
    s = s0.with_offsets({1: o}).projected()
    assert check_shape(s) == []
    q = s.corners(1)[far]
    n = np.cross(q[1] - q[0], q[2] - q[0])
    n /= np.linalg.norm(n)
    assert abs(n[1]) < 0.999                     # the face really tilted
    for prong in (2, 3):
        c = s.cage(prong)
        p = s.corners(prong)
        # every attach corner of the prong lies in the cube's deformed face plane
        assert np.max(np.abs((p[list(c.anchors)] - q[0]) @ n)) < 1e-12
        # the prong moved with its parent: it is not where it was
        assert np.max(np.abs(p - c.rest)) > 5e-4
        # and it still sits fully on the face
        assert contact_area(s, prong) == pytest.approx(contact_area(s, prong, rest=True), rel=1e-9)


def test_connected_faces_become_planar():
    raw = random_shape(tool_fixtures.wrench(), 7)
    assert raw.planarity_error() > 1e-4
    s = raw.projected()
    assert s.planarity_error() < 1e-8
    # the face carrying the prongs, and the prongs' marker faces, are among those kept planar
    assert (1, -1) in s.cages[0].planar_faces and (1, -1) in s.cages[1].planar_faces


def test_deformation_ratio_known_values():
    s0 = ToolShape(tool_fixtures.wrench())
    cube = s0.cages[0]
    o = np.zeros((8, 3))
    o[list(cube.free), 0] = 0.01 * cube.ref_length     # every free corner moves 1 % of 21 mm
    s = s0.with_offsets({1: o})
    per = s.dr_per_primitive()
    assert per[1] == pytest.approx(1.0) and per[2] == 0.0 and per[3] == 0.0
    # whole tool: 4 of 12 free corners move by 0.01
    assert s.dr_percent() == pytest.approx(100 * np.sqrt(4 * 0.01 ** 2 / 12))


def test_mass_follows_volume():
    s0 = ToolShape(tool_fixtures.wrench())
    cube = s0.cages[0]
    o = np.zeros((8, 3))
    o[list(cube.free), 1] = -0.1 * 0.021               # far face 2.1 mm further out
    s = s0.with_offsets({1: o})
    assert s.mass_scale()[1] == pytest.approx(1.1, rel=1e-9)
    assert s.masses(1240.0)[1] == pytest.approx(1240.0 * 1.1 * 0.021 ** 3, rel=1e-9)


def test_round_trip_and_bad_input():
    g = tool_fixtures.wrench()
    s = random_shape(g, 1).projected()
    back = ToolShape.from_dict(g, s.to_dict())
    for c in s.cages:
        assert np.allclose(back.offsets[c.body], s.offsets[c.body], atol=1e-12)
    with pytest.raises(ShapeError, match="not a head primitive"):
        ToolShape(g, {0: np.zeros((8, 3))})
    with pytest.raises(ShapeError, match="8 finite"):
        ToolShape(g, {1: np.zeros((7, 3))})
    with pytest.raises(ShapeError, match="version"):
        ToolShape.from_dict(g, {"version": 99, "offsets": {}})


def test_config_errors_name_the_key(tmp_path):
    import yaml

    from hot_core.errors import ConfigError
    from hot_core.shape.config import load_shape_settings
    good = yaml.safe_load(open(load_shape_settings().path))
    bad = dict(good, refine=dict(good["refine"], shrink=1.5))
    p = tmp_path / "shape.yaml"
    p.write_text(yaml.safe_dump(bad))
    with pytest.raises(ConfigError, match="refine.grow/shrink"):
        load_shape_settings(p)
    missing = dict(good, validity={k: v for k, v in good["validity"].items() if k != "min_edge"})
    p.write_text(yaml.safe_dump(missing))
    with pytest.raises(ConfigError, match="validity.min_edge"):
        load_shape_settings(p)
