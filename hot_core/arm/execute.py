"""Run a timed plan on the MuJoCo RM75-B and measure how well the tool followed.

Control: each joint's position servo (kp, with its kd integrated implicitly
by MuJoCo) receives a set-point that also carries the planned velocity and a
computed-torque feed-forward, so its force is
    kp (q_ref - q) + kd (qd_ref - qd) + tau_ff,
clipped at the published effort limit by the actuator's force range.
tau_ff is MuJoCo's inverse dynamics of the plan on the arm and tool alone
(gravity included): contact with a task scene is left to the stiff PD, as a
position-controlled industrial arm would meet it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np

from hot_core.arm.errors import LimitViolationError
from hot_core.arm.model import ArmIndex, build_arm_spec
from hot_core.arm.plan import ArmPlan
from hot_core.rotations import quat_angle
from hot_core.arm.timing import Limits, check_limits

SceneHook = Callable[[mujoco.MjSpec], None]
Observer = Callable[[mujoco.MjModel, mujoco.MjData], None]


@dataclass
class ExecutionReport:
    success: bool
    tracking_rms_m: float        # handle position error at the input points, executed vs. designed (see _match_points)
    tracking_max_m: float
    orientation_rms_rad: float
    orientation_max_rad: float
    servo_rms_m: float           # handle error of the executed vs. the planned joint motion (controller only)
    timing_offset_max_s: float   # how far a matched sample lies from the linear time map within its segment
    limit_violations: int        # plan samples + executed samples beyond a published limit
    violations: dict
    joint_position_margin_rad: list
    velocity_margin: list        # fraction of each joint's speed limit left at its fastest
    acceleration_margin: list
    jerk_margin: list
    effort_margin: list          # fraction of each joint's effort limit left at its hardest
    effort_saturated_steps: int
    plan_seconds: float
    plan_cpu_seconds: float      # CPU time of planning (plan_seconds is wall time)
    plan_breakdown: dict         # seconds per planning stage (validate_place, model, ik, ruckig, check)
    execute_seconds: float
    duration_s: float            # until the arm is at rest: its path, then the braking past the path's end
    nominal_duration_s: float
    time_stretch: float          # the path's duration over the design's (the braking not counted)
    stop_duration_s: float       # the braking past the path's end (0: the path ends at rest)
    n_points: int
    n_path_points: int
    ik_iterations: int
    ik_max_joint_step_rad: float
    base: dict
    timestep_s: float
    task: dict | None = None
    reasons: list = field(default_factory=list)   # why success is False
    wrist: dict | None = None                     # the compliant wrist's deflection and force (None: rigid)
    clearance: dict = field(default_factory=dict)  # arm-scene / arm-tool clearance of the plan
    placements_tried: list = field(default_factory=list)
    plan: object = field(default=None, repr=False)       # the ArmPlan (timed joint plan inside)
    executed: dict = field(default_factory=dict, repr=False)  # t, q, qd, tau, handle_position, handle_quaternion

    def summary(self) -> dict:
        """A JSON-ready dict without the big arrays."""
        skip = {"plan", "executed"}
        return {k: v for k, v in self.__dict__.items() if k not in skip}

    def as_dict(self, full: bool = False) -> dict:
        out = self.summary()
        if full:
            out["timed_plan"] = self.plan.timed.as_dict()
            out["joint_names"] = list(self.plan.cfg.joint_names)
            out["executed"] = {k: np.asarray(v).tolist() for k, v in self.executed.items()}
        return out


def build_execution_model(plan: ArmPlan, scene_hook: SceneHook | None = None) -> mujoco.MjModel:
    """The arm at its placed base with the tool (behind the plan's compliant
    wrist, if any), plus whatever `scene_hook(spec)` adds (a task scene in the
    task world frame) before compiling."""
    spec = build_arm_spec(plan.cfg, plan.tool, plan.base.pos, plan.base.quat, wrist=plan.wrist)
    if scene_hook is not None:
        scene_hook(spec)
    return spec.compile()


def feedforward(model: mujoco.MjModel, cfg, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Inverse dynamics torques of joint samples on an arm-and-tool model (the plan's rigid model)."""
    m = model.model if hasattr(model, "model") else model   # an ArmPlan is accepted too
    d = mujoco.MjData(m)
    ix = ArmIndex.of(m, cfg)
    tau = np.empty_like(q)
    for k in range(len(q)):
        d.qpos[ix.qpos] = q[k]
        d.qvel[ix.qvel] = qd[k]
        d.qacc[ix.qvel] = qdd[k]
        mujoco.mj_inverse(m, d)
        tau[k] = d.qfrc_inverse[ix.qvel]
    return tau


def _handle_poses_of(plan: ArmPlan, q: np.ndarray) -> np.ndarray:
    m = plan.model
    d = mujoco.MjData(m)
    ix = ArmIndex.of(m, plan.cfg)
    out = np.empty((len(q), 3))
    for k in range(len(q)):
        d.qpos[ix.qpos] = q[k]
        mujoco.mj_kinematics(m, d)
        out[k] = d.site_xpos[ix.handle_site]
    return out


def servo_commands(ff_model: mujoco.MjModel, cfg, sample, grid: np.ndarray, dt: float):
    """Set-points for the joint servos on the time grid: sample(t) -> (q, qd, qdd)
    of the motion to follow. Raises LimitViolationError (nothing is commanded) if
    holding the tool along it needs more than a joint's effort limit."""
    ex = cfg.execution
    # A step from t_k produces the state at t_{k+1}: command that one, or
    # the arm trails the plan by one step (semi-implicit Euler).
    q_cmd, qd_cmd, qdd_cmd = sample(grid + dt)
    tau_ff = feedforward(ff_model, cfg, q_cmd, qd_cmd, qdd_cmd)
    over = np.abs(tau_ff) > cfg.effort
    if over.any():
        k, j = (int(x) for x in np.argwhere(over)[0])
        raise LimitViolationError(f"the plan needs {tau_ff[k, j]:.1f} N m at {cfg.joint_names[j]} "
                                  f"(t = {grid[k]:.3f} s) with the tool held; its effort limit is "
                                  f"{cfg.effort[j]:g} N m: not commanded", index=k, joint=cfg.joint_names[j])
    kp = np.asarray(ex["kp_n_m_rad"], float)
    kd = np.asarray(ex["kd_n_m_s_rad"], float)
    return q_cmd + (kd * qd_cmd + tau_ff) / kp, q_cmd


def _wrist_servo(model: mujoco.MjModel, ix: ArmIndex):
    """The compliant wrist's slide servo (None where the model has no wrist): each step,
    the spring-damper force -kp d - kv d' along the slides, clipped per axis in the frame
    of the limits (the slides' own, or Wrist.limit_frame: the task drive's, whose slides
    do not roll with the flange), then to the unit's magnitude cap (Wrist.force_cap: what
    the arm's wrist joints hold, whichever way it pushes), applied along the slides."""
    if ix.wrist_servo is None or ix.wrist_actuators is None or len(ix.wrist_actuators) < 3:
        return None
    kp, kv, lim, cap = (float(v) for v in ix.wrist_servo)
    cap = cap if cap > 0 else np.inf
    qa, va, joints = ix.wrist_qpos[:3], ix.wrist_qvel[:3], ix.wrist_joints[:3]
    acts, site = ix.wrist_actuators[:3], ix.wrist_limit_site

    def apply(data):
        f = -kp * data.qpos[qa] - kv * data.qvel[va]
        if site >= 0:
            axes = data.xaxis[joints]                       # rows: the slides' directions in the world
            box = data.site_xmat[site].reshape(3, 3)         # columns: the limits' axes in the world
            to_box = box.T @ axes.T                          # slide coordinates -> the limits' frame
            f = to_box.T @ np.clip(to_box @ f, -lim, lim)
        else:
            f = np.clip(f, -lim, lim)
        n = float(np.sqrt(f @ f))
        if n > cap:
            f = f * (cap / n)
        data.ctrl[acts] = f
    return apply


def _wrist_preload(model: mujoco.MjModel, ix: ArmIndex):
    """The compliant wrist's springs preloaded for the weight it holds (the tool and the unit's
    moving mass), or None where the wrist is not gravity compensated (or absent). Each step,
    at that step's pose: minus gravity's generalized force on the wrist's own joints. It acts
    between flange and tool, so the arm carries the weight, as it does that of a real unit."""
    if not ix.wrist_preload:
        return None
    dofs = np.asarray(ix.wrist_qvel, int)
    body = int(ix.tool_body)
    weight = float(model.body_subtreemass[body]) * np.asarray(model.opt.gravity, float)
    jac = np.zeros((3, model.nv))

    def apply(data):
        mujoco.mj_jacSubtreeCom(model, data, jac, body)
        data.qfrc_applied[dofs] = -(jac[:, dofs].T @ weight)
    return apply


def run_servo(model: mujoco.MjModel, cfg, setpoint: np.ndarray, q0: np.ndarray, observer: Observer | None = None,
              on_step: Callable | None = None, q_cmd: np.ndarray | None = None) -> dict:
    """Step the arm in `model` from rest at q0 through the servo set-points (one per
    step). Records joints, joint torques, the arm's (undeflected) handle and the tool's
    handle, and the compliant wrist's deflection and force. on_step(k, data) is
    called after each step (the MuJoCo arm node publishes from it)."""
    data = mujoco.MjData(model)
    ix = ArmIndex.of(model, cfg)
    n_steps = len(setpoint)
    data.qpos[ix.qpos] = q0
    data.qvel[ix.qvel] = 0.0
    mujoco.mj_forward(model, data)
    Q = np.empty((n_steps + 1, 7))
    QD = np.empty_like(Q)
    TAU = np.zeros_like(Q)
    HP, TP = np.empty((n_steps + 1, 3)), np.empty((n_steps + 1, 3))
    HQ, TQ = np.empty((n_steps + 1, 4)), np.empty((n_steps + 1, 4))
    wa = ix.wrist_actuators if ix.wrist_actuators is not None else np.zeros(0, int)
    WF = np.zeros((n_steps + 1, len(wa)))
    ref = ix.handle_ref_site if ix.handle_ref_site >= 0 else ix.handle_site
    site = ix.handle_site
    act = ix.actuators

    def record(k):
        Q[k] = data.qpos[ix.qpos]
        QD[k] = data.qvel[ix.qvel]
        HP[k] = data.site_xpos[ref]
        mujoco.mju_mat2Quat(HQ[k], data.site_xmat[ref])
        TP[k] = data.site_xpos[site]
        mujoco.mju_mat2Quat(TQ[k], data.site_xmat[site])

    # integral action of the joint position loops (config execution.integral_rate_per_s):
    # a steady load (the tool pressing through the wrist) leaves no steady error
    rate = np.asarray(cfg.execution.get("integral_rate_per_s", 0.0), float) * np.ones(7)
    wind = cfg.effort / np.asarray(cfg.execution["kp_n_m_rad"], float)   # the integral's share at most the effort limit
    integ = np.zeros(7)
    dt = float(model.opt.timestep)
    use_i = q_cmd is not None and np.any(rate > 0)
    servo = _wrist_servo(model, ix)
    preload = _wrist_preload(model, ix)
    record(0)
    for k in range(n_steps):
        u = setpoint[k]
        if use_i:
            integ = np.clip(integ + rate * (q_cmd[k] - data.qpos[ix.qpos]) * dt, -wind, wind)
            u = setpoint[k] + integ
        data.ctrl[act] = u
        # the step in two halves: the wrist's forces are computed at this step's pose
        mujoco.mj_step1(model, data)
        if servo is not None:
            servo(data)
        if preload is not None:
            preload(data)
        mujoco.mj_step2(model, data)
        TAU[k] = data.actuator_force[act]
        if len(wa):
            WF[k] = data.actuator_force[wa]
        record(k + 1)
        if observer is not None:
            observer(model, data)
        if on_step is not None:
            on_step(k, data)
    TAU[-1] = TAU[-2] if n_steps else 0.0
    if n_steps and len(wa):
        WF[-1] = WF[-2]
    return {"q": Q, "qd": QD, "tau": TAU, "handle_position": HP, "handle_quaternion": HQ,
            "tool_position": TP, "tool_quaternion": TQ, "wrist_force": WF}


def execute_plan(plan: ArmPlan, scene_hook: SceneHook | None = None, observer: Observer | None = None) -> ExecutionReport:
    """Simulate the plan. Refuses (LimitViolationError) before the first step
    if holding the tool along the plan needs more than a joint's effort limit.
    `observer(model, data)` is called after every step
    (for task milestones); if it has a summary() method, its dict becomes
    report.task, and a False report.task["success"] fails the execution."""
    cfg = plan.cfg
    ex = cfg.execution
    t_start = time.perf_counter()
    model = build_execution_model(plan, scene_hook)
    dt = float(model.opt.timestep)
    n_steps = int(np.ceil((plan.duration + float(ex["settle_s"])) / dt))
    grid = np.arange(n_steps + 1) * dt
    q_ref = plan.timed.sample(grid)[0]
    setpoint, q_cmd = servo_commands(plan.model, cfg, plan.timed.sample, grid, dt)
    rec = run_servo(model, cfg, setpoint[:n_steps], q_ref[0], observer, q_cmd=q_cmd)
    execute_seconds = time.perf_counter() - t_start
    return _report(plan, grid, rec, q_ref, dt, execute_seconds, observer)


def report_from_samples(plan: ArmPlan, t: np.ndarray, q: np.ndarray, qd: np.ndarray | None = None,
                        effort: np.ndarray | None = None, execute_seconds: float = 0.0) -> ExecutionReport:
    """An ExecutionReport from joint samples an arm reported (e.g. sensor_msgs/JointState
    read back from a real arm's controller), resampled to the plan's execution step;
    the handle is computed from the joints with the plan's (rigid) arm-and-tool model,
    so the figures are those execute_plan gives for the simulated arm."""
    cfg = plan.cfg
    dt = float(cfg.execution["timestep_s"])
    t = np.asarray(t, float) - float(t[0])
    q = np.asarray(q, float)
    grid = np.arange(0.0, t[-1] + 0.5 * dt, dt)
    Q = np.column_stack([np.interp(grid, t, q[:, j]) for j in range(q.shape[1])])
    if qd is not None and len(qd) == len(t):
        QD = np.column_stack([np.interp(grid, t, np.asarray(qd)[:, j]) for j in range(q.shape[1])])
    else:
        QD = np.gradient(Q, dt, axis=0)
    TAU = (np.column_stack([np.interp(grid, t, np.asarray(effort)[:, j]) for j in range(q.shape[1])])
           if effort is not None and len(effort) == len(t) else np.zeros_like(Q))
    m = plan.model
    d = mujoco.MjData(m)
    ix = ArmIndex.of(m, cfg)
    HP, HQ = np.empty((len(grid), 3)), np.empty((len(grid), 4))
    for k in range(len(grid)):
        d.qpos[ix.qpos] = Q[k]
        mujoco.mj_kinematics(m, d)
        HP[k] = d.site_xpos[ix.handle_site]
        mujoco.mju_mat2Quat(HQ[k], d.site_xmat[ix.handle_site])
    rec = {"q": Q, "qd": QD, "tau": TAU, "handle_position": HP, "handle_quaternion": HQ,
           "tool_position": HP, "tool_quaternion": HQ, "wrist_force": np.zeros((len(grid), 0))}
    return _report(plan, grid, rec, plan.timed.sample(grid)[0], dt, execute_seconds, None)


def _match_points(plan: ArmPlan, HP: np.ndarray, HQ: np.ndarray, dt: float):
    """Pose error of the executed handle at each input point.

    The plan fixes when each path point is reached; the design's points in
    between are matched to the executed sample, inside the time window of
    their segment and its two neighbours, where the handle comes closest to them (position, plus
    orientation weighted by ik.orientation_length_m). A linear time map
    inside a segment that ruckig had to stretch would otherwise count the
    arm's own (limit-respecting) pacing as a path error; the offset from
    that map is reported separately as timing_offset_max_s."""
    traj = plan.trajectory
    L = float(plan.cfg.ik["orientation_length_m"])
    T = plan.timed.times
    seg = np.clip(np.searchsorted(plan.path_t, traj.t, side="right") - 1, 0, len(T) - 2)
    n = len(HP)
    err = np.empty(len(traj.t))
    ang = np.empty(len(traj.t))
    k_match = np.empty(len(traj.t), dtype=int)
    bounds = np.flatnonzero(np.diff(seg)) + 1
    for idx in np.split(np.arange(len(traj.t)), bounds):
        s = seg[idx[0]]
        # the segment and its neighbours: a design point may lie a little
        # before or after the interpolated path point that bounds it
        k0 = max(int(np.floor(T[max(s - 1, 0)] / dt)), 0)
        k1 = min(int(np.ceil(T[min(s + 2, len(T) - 1)] / dt)) + 1, n)
        d = np.linalg.norm(HP[None, k0:k1] - traj.position[idx, None], axis=2)
        a = quat_angle(HQ[None, k0:k1], traj.quaternion[idx, None])
        best = np.argmin(d + L * a, axis=1)
        rows = np.arange(len(idx))
        err[idx], ang[idx], k_match[idx] = d[rows, best], a[rows, best], k0 + best
    return err, ang, k_match


def _report(plan, grid, rec, q_ref, dt, execute_seconds, observer) -> ExecutionReport:
    Q, QD, TAU, HP, HQ = (rec[k] for k in ("q", "qd", "tau", "handle_position", "handle_quaternion"))
    cfg = plan.cfg
    ex = cfg.execution
    traj = plan.trajectory
    err, ang, k_match = _match_points(plan, HP, HQ, dt)
    timing_offset = np.abs(grid[k_match] - plan.point_times)
    servo = np.linalg.norm(HP - _handle_poses_of(plan, q_ref), axis=1)
    tol = float(ex["velocity_violation_tolerance"])
    exec_check = check_limits(Q, QD, None, dt, Limits.published(cfg), tol)
    sat = np.abs(TAU) >= cfg.effort * (1 - 1e-9)
    pc = plan.limit_check
    violations = {f"plan_{k}": v for k, v in pc.by_kind.items()}
    violations.update({f"executed_{k}": v for k, v in exec_check.by_kind.items()})
    n_viol = int(sum(violations.values()))
    rms = float(np.sqrt(np.mean(err ** 2)))
    mx = float(err.max())
    reasons = []
    if rms > float(ex["tracking_rms_tolerance_m"]):
        reasons.append(f"tracking RMS {rms * 1e3:.2f} mm > {float(ex['tracking_rms_tolerance_m']) * 1e3:.2f} mm")
    if mx > float(ex["tracking_max_tolerance_m"]):
        reasons.append(f"tracking max {mx * 1e3:.2f} mm > {float(ex['tracking_max_tolerance_m']) * 1e3:.2f} mm")
    if n_viol:
        reasons.append(f"{n_viol} limit violations")
    task = None
    if observer is not None and hasattr(observer, "summary"):
        task = dict(observer.summary())
        if task.get("success") is False:
            reasons.append("task not achieved under arm execution")
    return ExecutionReport(
        success=not reasons, tracking_rms_m=rms, tracking_max_m=mx,
        orientation_rms_rad=float(np.sqrt(np.mean(ang ** 2))), orientation_max_rad=float(ang.max()),
        servo_rms_m=float(np.sqrt(np.mean(servo ** 2))), timing_offset_max_s=float(timing_offset.max()),
        limit_violations=n_viol, violations=violations,
        joint_position_margin_rad=np.minimum(pc.position_margin, exec_check.position_margin).tolist(),
        velocity_margin=np.minimum(pc.velocity_margin, exec_check.velocity_margin).tolist(),
        acceleration_margin=pc.acceleration_margin.tolist(), jerk_margin=pc.jerk_margin.tolist(),
        effort_margin=(1.0 - np.abs(TAU).max(axis=0) / cfg.effort).tolist(),
        effort_saturated_steps=int(np.sum(np.any(sat, axis=1))),
        plan_seconds=plan.plan_seconds, plan_cpu_seconds=plan.plan_cpu_seconds,
        plan_breakdown=dict(plan.plan_breakdown), execute_seconds=execute_seconds, duration_s=plan.duration,
        nominal_duration_s=plan.timed.nominal_duration, time_stretch=plan.timed.time_stretch,
        stop_duration_s=plan.timed.stop_duration,
        n_points=len(traj.t), n_path_points=len(plan.path_t), ik_iterations=plan.ik.iterations,
        ik_max_joint_step_rad=plan.ik.max_joint_step, base=plan.base.as_dict(), timestep_s=dt,
        task=task, reasons=reasons, plan=plan, wrist=_wrist_figures(plan, rec),
        clearance=dict(plan.clearance), placements_tried=list(plan.placements_tried),
        executed={"t": grid, **rec},
    )


def _wrist_figures(plan, rec) -> dict | None:
    """Deflection (tool handle vs the arm's undeflected handle) and force of the compliant wrist."""
    if plan.wrist is None or not rec["wrist_force"].shape[1]:
        return None
    defl = np.linalg.norm(rec["tool_position"] - rec["handle_position"], axis=1)
    turn = quat_angle(rec["tool_quaternion"], rec["handle_quaternion"])
    f = rec["wrist_force"]
    lim = np.array([plan.wrist.slide["force_limit"]] * 3 + [plan.wrist.hinge["force_limit"]])
    saturated = int(np.sum(np.any(np.abs(f) >= lim * (1 - 1e-9), axis=1)
                           | (np.linalg.norm(f[:, :3], axis=1) >= (plan.wrist.force_cap or np.inf) * (1 - 1e-9))))
    return {"deflection_max_m": float(defl.max()), "deflection_rms_m": float(np.sqrt(np.mean(defl ** 2))),
            "turn_max_rad": float(turn.max()), "force_max_n": float(np.linalg.norm(f[:, :3], axis=1).max()),
            "torque_max_n_m": float(np.abs(f[:, 3]).max()),
            "saturated_steps": saturated, "saturated_share": saturated / max(1, len(f)),
            **plan.wrist.as_dict()}
