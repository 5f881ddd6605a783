"""The task's drive on the arm: the compliant wrist with the drive's numbers, what the arm moves
it along (the drive's set-points, filtered as the drive's servo filters them), and the step the
execution runs at. Used by the task-scene execution (hot_core.execution.task_scene)."""
from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from hot_core.arm.config import ArmConfig
from hot_core.arm.model import Wrist
from hot_core.errors import ConfigError
from hot_core.rotations import quat_rotate_inv
from hot_core.sim.scene import drive_filtered

TOOL_JOINTS = ("tool_x", "tool_y", "tool_z", "tool_rot")


# ---------------------------------------------------------------- the wrist: the drive's compliance on the arm

def task_wrist(cfg: ArmConfig, sim_model: mujoco.MjModel, task_cfg: dict, path=None) -> Wrist | None:
    """The compliant wrist for a task: config/arm.yaml compliant_wrist, with the
    task drive's numbers (match_task_drive) and its hinge axis, which the sim
    drive holds fixed in the tool's (handle) frame. path: the task file, for errors."""
    tool = mujoco.mj_name2id(sim_model, mujoco.mjtObj.mjOBJ_BODY, "tool")
    hinge = mujoco.mj_name2id(sim_model, mujoco.mjtObj.mjOBJ_JOINT, TOOL_JOINTS[3])
    axis = quat_rotate_inv(sim_model.body_quat[tool], sim_model.jnt_axis[hinge])
    wrist = Wrist.from_config(cfg, drive=task_cfg.get("drive"), hinge_axis=axis)
    limits = (task_cfg.get("arm") or {}).get("wrist_limits", "wrist")
    if limits not in WRIST_LIMITS:
        raise ConfigError(path or task_cfg.get("name", "task"), "arm.wrist_limits",
                          f"must be one of {', '.join(WRIST_LIMITS)}, got {limits!r}")
    if wrist is not None and limits == "task_frame":
        # the drive's slides hang in the task's root frame: the wrist's force limits lie there too
        root = mujoco.mj_name2id(sim_model, mujoco.mjtObj.mjOBJ_BODY, "tool_root")
        wrist = dataclasses.replace(wrist, limit_frame=tuple(float(v) for v in sim_model.body_quat[root]))
    return wrist


# arm.wrist_limits in a task's YAML: where the compliant wrist's per-axis slide force limits
# lie. wrist: along its slides, which roll with the flange (joint 7). task_frame: along the
# task drive's slides, which do not roll; with the roll turned 0.2-0.4 rad during Hammer's
# strike the two boxes push differently once saturated, and the arm's tool slid past the cap.
WRIST_LIMITS = ("wrist", "task_frame")


def drive_poses(sim_model: mujoco.MjModel, coords: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The sim tool drive's coordinates (N, 4) -> handle poses (N, 3), (N, 4) in the
    task world: the forward chain drive_coordinates inverts."""
    m = sim_model
    d = mujoco.MjData(m)
    adr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in TOOL_JOINTS]
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
    pos, quat = np.empty((len(coords), 3)), np.empty((len(coords), 4))
    for k, c in enumerate(np.asarray(coords, float)):
        d.qpos[adr] = c
        mujoco.mj_kinematics(m, d)
        pos[k], quat[k] = d.xpos[tool], d.xquat[tool]
    return pos, quat


def setpoint_series(tr, wrist: Wrist | None, dt: float, prefilter: bool, tool_qpos=None,
                    clip: bool = False, force: bool = False, tool_qvel=None) -> tuple[np.ndarray, np.ndarray]:
    """(drive set-points s_k, the wrist's path w_k), k = 0 .. N (state times k dt).

    Stage 1's drive pushes the tool with kp (s - x) - kv x' (damping against the
    world). The wrist is a spring-damper relative to the arm: moved along w
    with kp w + kv w' = kp s (s filtered by the time constant kv / kp) it
    exerts kp (w - x) + kv (w' - x') = kp (s - x) - kv x', the same force."""
    ctrl = np.asarray(tr.ctrl[0], float)
    s = np.vstack([ctrl, ctrl[-1:]])
    if force and tool_qpos is not None:
        # the wrist's undeflected handle where the drive's force in stage 1 puts it,
        # counted from where the tool was: kp (w - x) = the drive's (force-limited) force
        q = np.asarray(tr.qpos[0][:, tool_qpos], float)
        x = np.vstack([s[:1], q])
        v = np.vstack([np.zeros((1, 4)), np.asarray(tr.qvel[0][:, tool_qvel], float)])
        kp = np.array([wrist.slide["kp"]] * 3 + [wrist.hinge["kp"]])
        kv = np.array([wrist.slide["kv"]] * 3 + [wrist.hinge["kv"]])
        lim = np.array([wrist.slide["force_limit"]] * 3 + [wrist.hinge["force_limit"]])
        f = np.clip(kp * (s - x) - kv * v, -lim, lim)
        return s, x + f / kp
    if wrist is None or not prefilter:
        return s, s.copy()
    tau = np.array([wrist.slide["kv"] / wrist.slide["kp"]] * 3 + [wrist.hinge["kv"] / wrist.hinge["kp"]])
    # dt: the step, or the execution times of the states (the arm's own, slower pacing)
    w = drive_filtered(s, tau, np.diff(dt) if np.ndim(dt) else float(dt))
    if clip and tool_qpos is not None:
        # beyond force_limit / kp from the tool the drive is saturated: a set-point
        # further away asks for no more force, only for a longer reach of the arm
        x = np.vstack([s[:1], np.asarray(tr.qpos[0][:, tool_qpos], float)])
        lim = np.array([wrist.slide["force_limit"] / wrist.slide["kp"]] * 3
                       + [wrist.hinge["force_limit"] / wrist.hinge["kp"]])
        w = x + np.clip(w - x, -lim, lim)
    return s, w


FOLLOW_MODES = ("tool_path", "filtered_setpoints", "clipped_setpoints", "drive_force", "setpoints")


def follow_mode(cfg: ArmConfig, task, task_cfg: dict) -> str:
    """What the arm moves the wrist along (setpoint_series): the task's own choice
    (its YAML's arm.follow), else config/arm.yaml compliant_wrist.follow."""
    own = (task_cfg.get("arm") or {}).get("follow")
    mode = str(own if own is not None else (cfg.raw.get("compliant_wrist") or {}).get("follow", "tool_path"))
    if mode not in FOLLOW_MODES:
        where = (task.path, "arm.follow") if own is not None else (cfg.path, "compliant_wrist.follow")
        raise ConfigError(where[0], where[1], f"must be one of {', '.join(FOLLOW_MODES)}, got {mode!r}")
    return mode


TIMESTEPS = ("certify", "sim")


def execution_timestep(cfg: ArmConfig, task_cfg: dict) -> float:
    """The step the arm executes a design in its task scene at (config/arm.yaml
    task_scene.timestep): the task's first certification step (sim.certify_timesteps), at which a
    stage-1 success is re-simulated before it counts, its optimization step (sim.timestep),
    or a number of seconds (a finer step to probe a verdict with, `hot bench arm-tasks
    --also-at`). A success the arm keeps only at the coarser step is not one: the bolt task's
    seed 1 had its jaw 1.48 mm from the head's centre at the end of engage at 2 ms, 2.29 mm
    at 1 ms and 2.46 mm at 0.5 ms (the milestone asks 2 mm)."""
    which = cfg.raw["task_scene"].get("timestep", "certify")
    sim = task_cfg["sim"]
    if which in TIMESTEPS:
        return float((sim.get("certify_timesteps") or [sim["timestep"]])[0] if which == "certify" else sim["timestep"])
    if isinstance(which, (int, float)) and not isinstance(which, bool) and 1e-5 <= which <= float(sim["timestep"]):
        return float(which)
    raise ConfigError(cfg.path, "task_scene.timestep",
                      f"must be one of {', '.join(TIMESTEPS)} or seconds in [1e-5, the task's sim.timestep], got {which!r}")
