"""Stage 2 on the task scene: start obstacles and the mesh-geom tool model."""
import numpy as np
import pytest

from hot_core.tasks import reference_design
from hot_core.shape import ToolShape
from hot_core.shape.cage import face_corners
from hot_core.shape.simulate import build_shaped, start_obstacles
from hot_core.shape.validity import check_shape


def test_deformed_parts_become_mesh_geoms_with_their_volume():
    import mujoco
    d = reference_design("torque_bolt")
    s0 = ToolShape(d.geometry())
    o = {b: v.copy() for b, v in s0.offsets.items()}
    o[2][face_corners(1, -1).ravel()] += [0.0005, -0.001, 0.0]     # one jaw leans and grows
    s = s0.with_offsets(o).projected()
    built, _, _ = build_shaped("torque_bolt", s)
    m = built.model
    types = {m.geom(g).name: m.geom_type[g] for g in built.head_geoms}
    assert types["head_2"] == mujoco.mjtGeom.mjGEOM_MESH
    assert types["head_1"] == types["head_3"] == mujoco.mjtGeom.mjGEOM_BOX   # untouched parts keep stage 1's collider
    rho = 1240.0
    assert m.body_mass[built.tool_body] == pytest.approx(rho * (sum(s.volumes().values()) + np.pi * 0.0045 ** 2 * 0.08), rel=1e-3)
