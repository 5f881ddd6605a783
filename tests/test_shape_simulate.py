"""Stage 2 on the task scene: the mesh-geom tool model (start obstacles: each task's own, tests/tasks/)."""
import numpy as np
import pytest

from task_path import any_simulated_task

from hot_core.tasks import reference_design
from hot_core.shape import ToolShape
from hot_core.cage import face_corners
from hot_core.shape.simulate import build_shaped


def test_deformed_parts_become_mesh_geoms_with_their_volume():
    import mujoco
    name = any_simulated_task()
    d = reference_design(name)
    s0 = ToolShape(d.geometry())
    o = {b: v.copy() for b, v in s0.offsets.items()}
    last = len(d.structure["links"])
    o[last][face_corners(1, -1).ravel()] += [0.0005, -0.001, 0.0]     # one part leans and grows
    s = s0.with_offsets(o).projected()
    built, _, _ = build_shaped(name, s)
    m = built.model
    types = {m.geom(g).name: m.geom_type[g] for g in built.head_geoms}
    assert types[f"head_{last}"] == mujoco.mjtGeom.mjGEOM_MESH
    assert {int(types[f"head_{i}"]) for i in range(1, last)} == {int(mujoco.mjtGeom.mjGEOM_BOX)}   # untouched parts keep stage 1's collider
    rho = 1240.0
    assert m.body_mass[built.tool_body] == pytest.approx(rho * (sum(s.volumes().values()) + np.pi * 0.0045 ** 2 * 0.08), rel=1e-3)
