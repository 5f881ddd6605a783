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
from hot_core.arm.rotations import quat_angle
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
    duration_s: float
    nominal_duration_s: float
    time_stretch: float
    n_points: int
    n_path_points: int
    ik_iterations: int
    ik_max_joint_step_rad: float
    base: dict
    timestep_s: float
    task: dict | None = None
    reasons: list = field(default_factory=list)   # why success is False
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
    """The arm at its placed base with the tool, plus whatever `scene_hook(spec)`
    adds (a task scene in the task world frame) before compiling."""
    spec = build_arm_spec(plan.cfg, plan.tool, plan.base.pos, plan.base.quat)
    if scene_hook is not None:
        scene_hook(spec)
    return spec.compile()


def feedforward(plan: ArmPlan, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """Inverse dynamics torques of the plan samples on the arm-and-tool model."""
    m = plan.model
    d = mujoco.MjData(m)
    ix = ArmIndex.of(m, plan.cfg)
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
    data = mujoco.MjData(model)
    ix = ArmIndex.of(model, cfg)
    dt = float(model.opt.timestep)
    n_steps = int(np.ceil((plan.duration + float(ex["settle_s"])) / dt))
    grid = np.arange(n_steps + 1) * dt
    q_ref = plan.timed.sample(grid)[0]
    # A step from t_k produces the state at t_{k+1}: command that one, or
    # the arm trails the plan by one step (semi-implicit Euler).
    q_cmd, qd_cmd, qdd_cmd = plan.timed.sample(grid + dt)
    tau_ff = feedforward(plan, q_cmd, qd_cmd, qdd_cmd)
    over = np.abs(tau_ff) > cfg.effort
    if over.any():
        k, j = (int(x) for x in np.argwhere(over)[0])
        raise LimitViolationError(f"the plan needs {tau_ff[k, j]:.1f} N m at {cfg.joint_names[j]} "
                                  f"(t = {grid[k]:.3f} s) with the tool held; its effort limit is "
                                  f"{cfg.effort[j]:g} N m: not commanded", index=k, joint=cfg.joint_names[j])
    kp = np.asarray(ex["kp_n_m_rad"], float)
    kd = np.asarray(ex["kd_n_m_s_rad"], float)
    setpoint = q_cmd + (kd * qd_cmd + tau_ff) / kp

    data.qpos[ix.qpos] = q_ref[0]
    data.qvel[ix.qvel] = 0.0
    mujoco.mj_forward(model, data)
    Q = np.empty((n_steps + 1, 7))
    QD = np.empty_like(Q)
    TAU = np.zeros_like(Q)
    HP = np.empty((n_steps + 1, 3))
    HQ = np.empty((n_steps + 1, 4))
    site = ix.handle_site
    act = ix.actuators

    def record(k):
        Q[k] = data.qpos[ix.qpos]
        QD[k] = data.qvel[ix.qvel]
        HP[k] = data.site_xpos[site]
        mujoco.mju_mat2Quat(HQ[k], data.site_xmat[site])

    record(0)
    for k in range(n_steps):
        data.ctrl[act] = setpoint[k]
        mujoco.mj_step(model, data)
        TAU[k] = data.actuator_force[act]
        record(k + 1)
        if observer is not None:
            observer(model, data)
    TAU[-1] = TAU[-2] if n_steps else 0.0
    execute_seconds = time.perf_counter() - t_start
    return _report(plan, grid, Q, QD, TAU, HP, HQ, q_ref, dt, execute_seconds, observer)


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


def _report(plan, grid, Q, QD, TAU, HP, HQ, q_ref, dt, execute_seconds, observer) -> ExecutionReport:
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
        n_points=len(traj.t), n_path_points=len(plan.path_t), ik_iterations=plan.ik.iterations,
        ik_max_joint_step_rad=plan.ik.max_joint_step, base=plan.base.as_dict(), timestep_s=dt,
        task=task, reasons=reasons, plan=plan,
        executed={"t": grid, "q": Q, "qd": QD, "tau": TAU, "handle_position": HP, "handle_quaternion": HQ},
    )
