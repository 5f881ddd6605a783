"""What an execution in the task scene measured against stage 1: tool-scene contact forces,
the tool's deviation from its designed path, and the compliant mount's work."""
from __future__ import annotations

import mujoco
import numpy as np

from hot_core.arm.config import ArmConfig


def tool_contact_forces(model: mujoco.MjModel, data: mujoco.MjData, tool_body: int,
                        _f=np.zeros(6)) -> tuple[float, float]:
    """(net, normal sum) of the contacts between the tool and anything else, in N.

    net: the magnitude of the summed contact forces on the tool, normal and friction, in
    the world frame -- what the scene pushes the tool with and the hand holding it pushes
    back, what a force sensor at the wrist reads. normal sum: the normal forces of the
    contact points added up. It also counts a squeeze the tool puts on one body from two
    sides (a wrench's prongs on a bolt head), and it depends on how many points the
    collider makes for one face (box on box: one to four): the bolt task's jaw read 103, 205
    and 233 N on three consecutive steps as its prongs went from three contact points to
    four and five, with the net force steady."""
    net = np.zeros(3)
    total = 0.0
    for i in range(data.ncon):
        c = data.contact[i]
        b1, b2 = model.geom_bodyid[c.geom[0]], model.geom_bodyid[c.geom[1]]
        if (b1 == tool_body) != (b2 == tool_body) and c.efc_address >= 0:
            mujoco.mj_contactForce(model, data, i, _f)
            total += _f[0]
            # the contact frame's rows are its normal and tangents in the world; the force
            # acts on geom[1] and, opposite, on geom[0]
            world = c.frame.reshape(3, 3).T @ _f[:3]
            net += world if b2 == tool_body else -world
    return float(np.linalg.norm(net)), float(total)


def force_figures(net: np.ndarray, normal: np.ndarray, dt: float, window_s: float,
                  until_step: int | None = None) -> dict:
    """Peak contact forces of per-step series (tool_contact_forces): the net force averaged
    over window_s (config/arm.yaml task_scene.force_window_s) and its time, the same up to
    step until_step (the design's own path), and the single-step peaks of the net force
    and of the normal sum."""
    net, normal = np.asarray(net, float), np.asarray(normal, float)
    w = max(1, int(round(window_s / dt)))
    mean = np.convolve(net, np.ones(w) / w, mode="valid") if len(net) >= w else np.array([net.mean(initial=0.0)])
    at = int(np.argmax(mean))
    out = {"peak_contact_force_n": float(mean[at]), "peak_contact_force_t_s": (at + w / 2) * dt,
           "peak_contact_force_step_n": float(net.max(initial=0.0)),
           "peak_normal_force_sum_n": float(normal.max(initial=0.0)), "force_window_s": w * dt}
    if until_step is not None:
        out["peak_contact_force_in_path_n"] = float(mean[:max(1, until_step - w + 2)].max())
    return out


def stage1_figures(sim, tr, s_pos: np.ndarray, window_s: float) -> dict:
    """Peak tool-scene contact force (net, and the normal sum: tool_contact_forces) and the
    tool's deviation from the drive's set-point path in stage 1 (the replayed action), for
    comparison with the arm's execution."""
    m = sim.m
    d = mujoco.MjData(m)
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
    qpos, qvel, ctrl = tr.qpos[0], tr.qvel[0], tr.ctrl[0]
    net, normal = np.zeros(len(ctrl)), np.zeros(len(ctrl))
    for k in range(len(ctrl)):
        if k == 0:
            from hot_core.sim.rollout import STATE_SPEC
            mujoco.mj_setState(m, d, sim.state0, STATE_SPEC)
        else:
            d.qpos[:], d.qvel[:] = qpos[k - 1], qvel[k - 1]
        d.ctrl[:] = ctrl[k]
        mujoco.mj_forward(m, d)
        net[k], normal[k] = tool_contact_forces(m, d, tool)
    hp = sim.b.handle_pos_sensor
    x = tr.sensor[0, :, hp:hp + 3]           # row k: the state at k dt
    err = np.linalg.norm(x - s_pos[:len(x)], axis=1)
    return {**force_figures(net, normal, sim.dt, window_s),
            "setpoint_error_rms_m": float(np.sqrt(np.mean(err ** 2))), "setpoint_error_max_m": float(err.max())}


def _ratio(under_arm: dict, stage1: dict | None, arm_key: str, s1_key: str) -> float | None:
    """under_arm[arm_key] over stage1[s1_key], None without a stage-1 force to compare with."""
    if not stage1 or stage1[s1_key] <= 1e-9:
        return None
    return under_arm[arm_key] / stage1[s1_key]


def mount_figures(cfg: ArmConfig, report, under_arm: dict) -> dict:
    """The execution's headline about the tool, not the arm: how far the tool strayed from the
    design's tool path, and what the compliant mount between gripper and tool did (how far it
    deflected against its stroke, how long it pushed at its force cap). The arm's joint
    tracking says how well the arm followed its plan; these say how well the tool followed the
    design, and what a real mount must take (docs/arm.md)."""
    w = report.wrist
    head = {"tool_path_error_rms_m": under_arm.get("tool_path_error_rms_m"),
            "tool_path_error_max_m": under_arm.get("tool_path_error_max_m")}
    if w is None:
        return {"kind": "rigid", **head}
    stroke = float(cfg.raw["compliant_wrist"].get("stroke_m", float("inf")))
    return {"kind": "compliant", **head,
            "stiffness_n_per_m": w["slide"]["kp"], "damping_n_s_per_m": w["slide"]["kv"],
            "force_cap_n": min(w.get("force_cap") or np.inf, w["slide"]["force_limit"]), "stroke_m": stroke,
            "deflection_max_m": w["deflection_max_m"], "beyond_stroke": bool(w["deflection_max_m"] > stroke),
            "time_at_force_cap_s": w["saturated_steps"] * report.timestep_s,
            "share_at_force_cap": w["saturated_share"]}


def _tool_deviation(report, plan, trajectory, s_pos, sim) -> dict:
    """Where the tool went under the arm, at the execution instants the plan maps the
    design's times to: against the tool's path in stage 1 (the design's trajectory)
    and against the drive's set-points (the quantity stage1_figures reports)."""
    ex = report.executed
    dt = report.timestep_s
    tp = ex["tool_position"]

    def at(t_nominal):
        t_exec = np.interp(t_nominal, plan.path_t, plan.timed.times)
        return tp[np.clip(np.round(t_exec / dt).astype(int), 0, len(tp) - 1)]

    t = np.asarray(trajectory["t"], float) - float(trajectory["t"][0])
    e = np.linalg.norm(at(t) - np.asarray(trajectory["position"], float), axis=1)
    out = {"tool_path_error_rms_m": float(np.sqrt(np.mean(e ** 2))), "tool_path_error_max_m": float(e.max())}
    if s_pos is not None:
        es = np.linalg.norm(at(np.arange(len(s_pos)) * sim.dt) - s_pos, axis=1)
        out.update(setpoint_error_rms_m=float(np.sqrt(np.mean(es ** 2))), setpoint_error_max_m=float(es.max()))
    return out
