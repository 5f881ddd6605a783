"""Small helpers the generic and the per-task tests share (none names a task)."""
from __future__ import annotations

import mujoco
import numpy as np

from hot_core.evaluate import replay
from hot_core.sim.scene import build_model
from hot_core.tasks import load_task
from hot_core.tasks.boxes import TerminalGeometry


def push(task, body, force=None, torque=None, seconds=1.0, dt=None) -> dict:
    """Hold a constant world force (z) or torque (x) on a scene body, the reference tool held
    still away from it; each scene joint's travel."""
    task = load_task(task)
    built = build_model(task, task.reference_design().geometry(), timestep=dt)
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]          # the tool holds still, away from the scene
    start = {j: float(d.qpos[a]) for j, a in built.scene_qpos.items()}
    bid = built.scene_bodies[body]
    for _ in range(int(round(seconds / m.opt.timestep))):
        if force is not None:
            d.xfrc_applied[bid, 2] = force
        if torque is not None:
            d.xfrc_applied[bid, 3] = torque
        mujoco.mj_step(m, d)
    return {j: float(d.qpos[a]) - start[j] for j, a in built.scene_qpos.items()}


def tighter(opt) -> None:
    """Ten times the iterations, a 10^4 times tighter tolerance, three times the noslip sweeps."""
    opt.iterations *= 10
    opt.tolerance *= 1e-4
    opt.noslip_iterations *= 3


def boxes(mode, boxes, leaves) -> TerminalGeometry:
    """A terminal's geometry from (lo, hi) boxes in the handle frame and one group's leaf flags."""
    b = np.asarray(boxes, float)
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], np.asarray([leaves], bool))


def replayed_handle(task, values):
    """(Trace, Rules, handle positions (N, 3), quaternions (N, 4)) of an action's replay with the
    task's reference tool."""
    task = load_task(task)
    _, tr, sim, tk = replay(task, task.reference_design(), values)
    b = tk.b
    return (tr, tk, tr.sensor[0, :, b.handle_pos_sensor:b.handle_pos_sensor + 3],
            tr.sensor[0, :, b.handle_quat_sensor:b.handle_quat_sensor + 4])


def kept_under_arm(task, design):
    """The bar for a reference tool's stored success under the arm: the RM75-B, executing it in the task
    scene, keeps every milestone within the tracking and limit bars."""
    from hot_core.execution.task_scene import execute_in_task
    r = execute_in_task(task, design)
    assert r["refused"] is False, r.get("message")
    assert r["ideal"]["success"] is True
    assert r["success"] is True, (r["reasons"], r["outcome"]["details"])
    assert r["milestones"] == r["milestones_total"]
    assert r["tracking_rms_m"] <= 0.002 and r["tracking_max_m"] <= 0.005
    assert r["limit_violations"] == 0
    assert r["arm_scene_clearance"]["overlap_samples"] == 0
    return r


def within_wrist(task):
    """Stage 1's drive pushes no harder than the arm's compliant wrist can
    (config/arm.yaml compliant_wrist.force_limit_max): the wrist then exerts exactly the drive's force."""
    from hot_core.arm.config import load_arm_config
    cap = load_arm_config().raw["compliant_wrist"]["force_limit_max"]
    drive = load_task(task).config()["drive"]
    assert drive["slide"]["force_limit"] <= cap["slide"] and drive["hinge"]["force_limit"] <= cap["hinge"]


def with_body(g, i: int, **changes):
    """A tool geometry with body i changed (dataclasses.replace)."""
    import dataclasses
    bodies = list(g.bodies)
    bodies[i] = dataclasses.replace(bodies[i], **changes)
    return dataclasses.replace(g, bodies=tuple(bodies))


def refused(task, tool) -> str:
    """hot_core.validate's reason for refusing a tool (a Design or a geometry), which it must."""
    from hot_core.validate import check_tool
    geometry, why = check_tool(load_task(task), tool)
    assert geometry is None and why.startswith("design: "), why
    return why


def fails_in_simulation(task, design):
    """A legal tool (the grammar builds it) whose real stage-1 evaluation must not succeed."""
    from hot_core.evaluate import evaluate
    from hot_core.validate import check_tool
    assert check_tool(load_task(task), design)[1] == ""
    ev = evaluate(task, design, seed=0)
    assert ev.valid, ev.reason
    assert not ev.success, f"succeeds on {task}: {ev.milestones}/{ev.milestones_total} milestones"
    return ev
