"""The arm the executor commands, described by config/arm.yaml (the RealMan RM75-B:
kinematic model, limits, collision geometry, compliant wrist, controller rate):
MuJoCo model, IK, ruckig timing, the checks every plan passes before it may be
commanded, and the arm interface (hot_core.arm.interface: the in-process MuJoCo
arm, and the joint_trajectory_controller bridge whose ROS side is
hot_ros.arm_bridge). Executing a Design in its task scene is one layer up,
hot_core.execution.

Call these (nothing else here is a contract):
    plan_and_execute(trajectory, tool_geometry=None, scene_hook=None, observer=None, ...) -> ExecutionReport
    plan_trajectory(trajectory, tool_geometry=None, ...) -> ArmPlan
    execute_plan(plan, scene_hook=None, observer=None) -> ExecutionReport
    build_arm_spec(cfg, tool, base_pos, base_quat) -> mujoco.MjSpec
    hot_core.arm.design_io.design_from_text / design_from_file -> (trajectory, ToolGeometry | None, task)
    ToolMount, Wrist, load_arm_config, and the refusals TrajectoryRefused
    (InvalidTrajectoryError, UnreachableError, LimitViolationError, CollisionError,
    NotAtStartError).
    hot_core.arm.interface: make_arm, MujocoArm, plan_samples, JointTrajectoryFollower.

A task scene joins through the two hooks: scene_hook(spec) adds the scene's
bodies to the arm's MjSpec (world frame = task world; the tool's heads carry
contype 2, arm links do not collide) and may change spec.option (the
execution follows model.opt.timestep); observer(model, data) runs after each
step and, if it has summary() -> dict, that dict is report.task and a False
"success" in it fails the execution. Pass base_z = the scene's ground or
table height so that the arm stands on it.

A trajectory is the handle's pose in the task world:
{"t": [N] s, "position": [N][3] m, "quaternion": [N][4] (w, x, y, z)},
the `trajectory` field of a Design.
"""
from __future__ import annotations

from hot_core.arm.config import ArmConfig, load_arm_config
from hot_core.arm.errors import (CollisionError, InvalidTrajectoryError, LimitViolationError, NotAtStartError,
                                 TrajectoryRefused, UnreachableError)
from hot_core.arm.execute import ExecutionReport, Observer, SceneHook, execute_plan
from hot_core.arm.model import FLANGE_SITE, HANDLE_SITE, ArmIndex, ToolMount, Wrist, build_arm_spec
from hot_core.arm.plan import ArmPlan, plan_trajectory

__all__ = ["plan_and_execute", "plan_trajectory", "execute_plan", "build_arm_spec", "ArmPlan",
           "ExecutionReport", "ToolMount", "ArmIndex", "ArmConfig", "load_arm_config", "TrajectoryRefused",
           "InvalidTrajectoryError", "UnreachableError", "LimitViolationError", "CollisionError", "NotAtStartError",
           "Wrist", "HANDLE_SITE", "FLANGE_SITE",
           "SceneHook", "Observer"]


def plan_and_execute(trajectory, tool_geometry=None, scene_hook: SceneHook | None = None,
                     observer: Observer | None = None, *, base_pose=None, base_z: float | None = None,
                     cfg: ArmConfig | None = None, follow_timing: bool | None = None) -> ExecutionReport:
    """Plan a handle trajectory for the RM75-B and run it in MuJoCo.

    scene_hook(spec) adds the task scene to the arm's MjSpec (task world
    frame) before compiling; observer(model, data) is called after every
    simulation step. base_pose / base_z: see plan_trajectory. Raises TrajectoryRefused (a ValueError) before any motion
    if the trajectory is malformed, unreachable, beyond the arm's limits, or runs the arm into the tool
    (into the scene too when the plan is given one: hot_core.execution does).
    """
    plan = plan_trajectory(trajectory, tool_geometry, base_pose=base_pose, base_z=base_z, cfg=cfg,
                           follow_timing=follow_timing)
    return execute_plan(plan, scene_hook=scene_hook, observer=observer)
