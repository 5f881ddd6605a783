"""Printable exports: one closed solid in millimetres whose volume is the parts' union."""
import numpy as np
import pytest
import trimesh
from manifold3d import Manifold

from hot_core.geometry import ToolGeometry
from hot_core.shape import ShapeError, ToolShape
import tool_fixtures
from hot_core.cage import face_corners
from hot_core.shape.export import export_mjcf, export_obj, export_stl, reference_volume


def deformed_wrench():
    s0 = ToolShape(tool_fixtures.wrench())
    o = {b: v.copy() for b, v in s0.offsets.items()}
    far = face_corners(1, -1).ravel()
    o[1][far] += [0.0005, -0.0012, 0.0003]
    tip = face_corners(1, -1).ravel()
    o[2][tip] += [-0.0006, -0.0008, 0.0]
    o[3][[k for k in tip if k & 4]] += [0.0004, 0.0, 0.0002]
    s = s0.with_offsets(o).projected()
    assert not s.is_zero()
    return s


CASES = {
    "wrench": lambda: ToolShape(tool_fixtures.wrench()),
    "side_paddle": lambda: ToolShape(tool_fixtures.side_paddle()),
    "deformed_wrench": deformed_wrench,
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_stl_is_one_watertight_solid_with_the_union_volume(name, tmp_path):
    shape = CASES[name]()
    path = tmp_path / f"{name}.stl"
    rep = export_stl(shape, path)
    mesh = trimesh.load(path)           # read back what a slicer would read
    assert mesh.is_watertight and mesh.is_winding_consistent
    assert mesh.body_count == 1
    assert mesh.volume > 0
    union_mm3 = reference_volume(shape) * 1e9
    assert abs(mesh.volume - union_mm3) / union_mm3 < 0.01
    # without the side pad the mesh differs from the union only by the 64-gon and the 1 um fuse
    assert abs(mesh.volume - rep.pad_volume - union_mm3) / union_mm3 < 0.002
    # millimetres: these tools are 100 to 115 mm long, not 0.1
    assert 90 < mesh.extents.max() < 200


def test_side_mount_gets_a_pad_end_cap_does_not(tmp_path):
    assert export_stl(ToolShape(tool_fixtures.wrench()), tmp_path / "a.stl").pad_volume == 0
    assert export_stl(ToolShape(tool_fixtures.side_paddle()), tmp_path / "b.stl").pad_volume > 0


def test_manifold_fuses_exactly_touching_boxes_but_not_a_hair_gap():
    # why export pushes attach faces 1 um into the parent: a gap splits the solid. manifold3d
    # 3.x split it at a rounding gap (1e-9 of these 2-unit boxes); 4.0 bridges gaps below its
    # tolerance (up to 1e-7 here) and splits from 1e-6: a seam wider than the tolerance still
    # splits, so the export overlaps its parts instead of relying on the tolerance
    a = Manifold.cube([2.0, 2.0, 2.0], True)
    touching = a + Manifold.cube([1.0, 1.0, 1.0], True).translate([0.0, 0.0, 1.5])
    gap = a + Manifold.cube([1.0, 1.0, 1.0], True).translate([0.0, 0.0, 1.5 + 1e-6])
    assert len(touching.decompose()) == 1
    assert len(gap.decompose()) == 2


def test_obj_export_is_closed(tmp_path):
    rep = export_obj(deformed_wrench(), tmp_path / "t.obj")
    mesh = trimesh.load(tmp_path / "t.obj", force="mesh")
    assert mesh.is_watertight and mesh.body_count == 1
    assert mesh.volume == pytest.approx(rep.volume, rel=1e-6)


def test_mjcf_compiles_and_mass_follows_volume(tmp_path):
    import mujoco
    shape = deformed_wrench()
    xml = export_mjcf(shape, tmp_path / "tool.xml", density=1240.0)
    m = mujoco.MjModel.from_xml_string(xml)
    assert m.ngeom == 4 and m.nmesh == 3
    assert m.body_mass[1] == pytest.approx(1240.0 * reference_volume(shape), rel=1e-3)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    site = m.site("hot_tool_marker_torque").id
    assert np.allclose(d.site_xpos[site], shape.marker("torque"), atol=1e-9)


def test_floating_part_is_refused(tmp_path):
    g = tool_fixtures.wrench()
    b = list(g.bodies)
    old = b[2]
    b[2] = type(old)(**{**old.__dict__, "center": old.center + [0.0, -0.001, 0.0]})   # 1 mm below the cube
    floating = ToolGeometry(g.rotation_mode, tuple(b), g.groups)
    with pytest.raises(ShapeError, match="does not touch its parent"):
        export_stl(floating, tmp_path / "x.stl")
    assert not (tmp_path / "x.stl").exists()
