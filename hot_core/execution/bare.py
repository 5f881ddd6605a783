"""A bare handle trajectory (poses, no tool) executed by the arm inside a task's scene.

    execute_in_scene(trajectory, task, **kw) -> dict

A bare trajectory names no task and carries no tool, so there is no task to judge; what
the scene adds is the arm's surroundings: the plan is placed on the scene's ground and
checked against its colliding geoms (hot_core.arm.clearance, as a Design's plan is) before
anything is commanded, and rehearsed on the MuJoCo arm with the scene in the model. The
arm holds the bare handle (the grammar's handle, the default tool of hot_core.arm).
"""
from __future__ import annotations

from hot_core.arm.errors import TrajectoryRefused

__all__ = ["execute_in_scene"]


def execute_in_scene(trajectory, task: str, *, base_pose=None, base_z: float | None = None, cfg=None,
                     follow_timing: bool | None = None, keep: bool = False) -> dict:
    """Plan `trajectory` for the arm standing in `task`'s scene, check it against the scene,
    and rehearse it there. Returns the execution report's fields with refused, scene
    ("task"), scene_task and task (None); keep=True adds the ExecutionReport under "report"."""
    from hot_core.arm import execute_plan
    from hot_core.arm.config import load_arm_config
    from hot_core.arm.plan import plan_trajectory
    from hot_core.design import structure_geometry
    from hot_core.execution.task_scene import SCENE_PREFIX, SceneMerge
    from hot_core.execution.wrist import execution_timestep
    from hot_core.library import load_library
    from hot_core.tasks import load_task
    cfg = cfg or load_arm_config()
    task = load_task(task)
    task_cfg = task.cfg
    handle = structure_geometry({"rotation_mode": "roll", "links": [], "groups": []}, load_library())
    if base_z is None and base_pose is None:
        base_z = float(task_cfg["scene"]["ground_z"])
    merge = SceneMerge(task, handle, execution_timestep(cfg, task_cfg))
    try:
        plan = plan_trajectory(trajectory, handle, base_pose=base_pose, base_z=base_z, cfg=cfg,
                               follow_timing=follow_timing, scene_hook=merge, ground=SCENE_PREFIX + "ground")
        report = execute_plan(plan, scene_hook=merge)
    except TrajectoryRefused as exc:
        return {"success": False, "refused": True, "scene": "task", "scene_task": task.name, "task": None, **exc.as_dict()}
    out = report.summary()
    out.update(refused=False, scene="task", scene_task=task.name, task=None)
    if keep:
        out["report"] = report
    return out
