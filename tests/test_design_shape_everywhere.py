"""A Design carries its stage-2 shape into every model of it: the task scene (replay, and with
it certification and evaluation), the arm's model, the combined model the arm executes in, the
designer's RViz markers and the exports all take the deformed heads, their masses and the
markers moved with them from one builder (Design.tool() -> hot_core.cage.solids)."""
import mujoco
import numpy as np
import pytest
from task_path import any_simulated_task, stored_design

from hot_core.arm.config import load_arm_config
from hot_core.arm.model import PREFIX, build_arm_spec
from hot_core.cage import ToolShape
from hot_core.evaluate import replay
from hot_core.execution.task_scene import execute_in_task
from hot_core.shape.export import as_shape

MESH = mujoco.mjtGeom.mjGEOM_MESH


@pytest.fixture(scope="module")
def shaped():
    """The cheapest task's reference tool with its stored action and a visible deformation."""
    task = any_simulated_task()
    d = stored_design(task)
    rest = ToolShape(d.geometry())
    rng = np.random.default_rng(3)
    shape = rest.from_vector(0.08 * rng.standard_normal(rest.dof)).projected()
    assert shape.max_normalized_displacement() > 0.02
    d.shape = shape.to_dict()
    return task, d, shape


def test_the_task_scene_holds_the_deformed_heads(shaped):
    task, d, shape = shaped
    _, _, sim_rest, _ = replay(task, d.__class__.from_dict({**d.to_dict(), "shape": None}), d.action)
    out, tr, sim, tk = replay(task, d, d.action)
    m, m0 = sim.m, sim_rest.m
    deformed = [c.body for c in shape.cages if np.any(shape.offsets[c.body])]
    assert deformed
    for i in deformed:
        assert m.geom_type[m.geom(f"head_{i}").id] == MESH
        assert m0.geom_type[m0.geom(f"head_{i}").id] == mujoco.mjtGeom.mjGEOM_BOX
    # the tool's mass follows the deformed volumes (same density)
    tool = m.body("tool").id
    change = sum(shape.volume(c.body) - c.rest_volume for c in shape.cages)
    assert abs(change) > 1e-9
    assert (m.body_mass[tool] - m0.body_mass[tool]) * change > 0          # heavier iff larger
    # the function markers moved with the deformation
    for g in shape.geometry.groups:
        assert np.allclose(m.site(f"marker_{g.label}").pos, shape.marker(g.label))


def test_the_arm_and_its_execution_hold_the_deformed_heads(shaped):
    task, d, shape = shaped
    deformed = [c.body for c in shape.cages if np.any(shape.offsets[c.body])]
    m = build_arm_spec(load_arm_config(), d.tool()).compile()
    for i in deformed:
        assert m.geom_type[m.geom(f"{PREFIX}tool/head{i - 1}").id] == MESH
    r = execute_in_task(task, d, keep=True)
    assert r["refused"] is False, r
    em = r["observer"].model
    for i in deformed:
        assert em.geom_type[em.geom(f"{PREFIX}tool/head{i - 1}").id] == MESH
    # the ideal drive's verdict is the replay of the shaped tool, not of its boxes
    out, _, _, _ = replay(task, d, d.action)
    assert r["ideal"]["milestones"] == out.milestones


def test_the_exports_and_the_designer_markers_hold_the_deformed_heads(shaped):
    task, d, shape = shaped
    assert all(np.allclose(as_shape(d).offsets[b], shape.offsets[b]) for b in shape.offsets)
    rclpy = pytest.importorskip("rclpy")
    assert rclpy
    from builtin_interfaces.msg import Time
    from visualization_msgs.msg import Marker

    from hot_ros.designer import markers_msg
    msg = markers_msg(d, "world", Time())
    kinds = {m.id: m.type for m in msg.markers if m.ns == "hot_design"}
    for c in shape.cages:
        if np.any(shape.offsets[c.body]):
            assert kinds[c.body] == Marker.TRIANGLE_LIST
