"""One arm interface, described by config/arm.yaml, with two implementations.

    arm = make_arm(cfg)                 # interface.kind: "mujoco" (in-process)
    report = arm.execute(plan)          # an ArmPlan that passed every check -> ExecutionReport

An arm is anything with `kind` and `execute(plan) -> ExecutionReport`:

* MujocoArm: the RM75-B simulated in this process (hot_core.arm.execute_plan,
  the tool behind the compliant wrist, optionally inside a task scene).
* the joint_trajectory_controller bridge (hot_ros.arm_bridge, ROS side): the
  timed plan goes out as trajectory_msgs/JointTrajectory sampled at
  interface.controller_rate_hz (plan_samples), tracking comes back from
  sensor_msgs/JointState (report_from_samples), so a real arm behind a
  ros2_control joint_trajectory_controller reports the same figures as the
  simulated one.

The other side of that controller interface for tests and demos is
JointTrajectoryFollower: the MuJoCo RM75-B following a sampled joint
trajectory the way joint_trajectory_controller does (quintic interpolation of
positions, velocities and accelerations between points), on the same servo as
the in-process arm (hot_ros.mujoco_arm runs it as its own node).

hot_core never imports rclpy: the ROS halves live in hot_ros.
"""
from __future__ import annotations

import numpy as np

from hot_core.arm.config import ArmConfig, load_arm_config
from hot_core.arm.errors import NotAtStartError
from hot_core.arm.execute import ExecutionReport, execute_plan, report_from_samples, run_servo, servo_commands
from hot_core.arm.model import Wrist, build_arm_spec
from hot_core.errors import ConfigError

KINDS = ("mujoco", "joint_trajectory_controller")
_KEYS = ("kind", "controller_rate_hz", "trajectory_topic", "joint_states_topic", "joint_state_rate_hz",
         "start_tolerance_rad", "feedback_timeout_s")


def interface_settings(cfg: ArmConfig) -> dict:
    s = cfg.raw.get("interface")
    if not isinstance(s, dict):
        raise ConfigError(cfg.path, "interface", "missing section (hot_core.arm.interface)")
    for k in _KEYS:
        if k not in s:
            raise ConfigError(cfg.path, f"interface.{k}", "missing")
    if s["kind"] not in KINDS:
        raise ConfigError(cfg.path, "interface.kind", f"one of {', '.join(KINDS)}")
    return s


def plan_samples(plan, rate_hz: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The timed plan sampled at the controller's rate, its end included:
    (times (K,), positions, velocities, accelerations (K, 7))."""
    dt = 1.0 / float(rate_hz)
    t = np.arange(0.0, plan.duration, dt)
    t = np.append(t, plan.duration) if plan.duration - t[-1] > 1e-9 else t
    q, qd, qdd = plan.timed.sample(t)
    return t, q, qd, qdd


def check_start(plan, q_now, cfg: ArmConfig) -> None:
    """Refuse (NotAtStartError, nothing commanded) unless the arm is at the plan's first point."""
    tol = float(interface_settings(cfg)["start_tolerance_rad"])
    if q_now is None:
        raise NotAtStartError("no joint state received from the arm: its position is unknown; not commanded")
    off = np.abs(np.asarray(q_now, float) - plan.timed.q[0])
    if off.max() > tol:
        j = int(np.argmax(off))
        raise NotAtStartError(f"the arm's {cfg.joint_names[j]} is {off[j]:.3f} rad from the plan's first point "
                              f"(tolerance {tol:g} rad; no approach move is planned); not commanded",
                              joint=cfg.joint_names[j], offset_rad=float(off[j]))


class MujocoArm:
    """The in-process MuJoCo RM75-B."""
    kind = "mujoco"

    def __init__(self, cfg: ArmConfig | None = None):
        self.cfg = cfg or load_arm_config()

    def execute(self, plan, scene_hook=None, observer=None) -> ExecutionReport:
        return execute_plan(plan, scene_hook=scene_hook, observer=observer)


def make_arm(cfg: ArmConfig | None = None):
    """The in-process arm of config interface.kind (the bridge needs a ROS node: hot_ros.arm_bridge)."""
    cfg = cfg or load_arm_config()
    kind = interface_settings(cfg)["kind"]
    if kind != "mujoco":
        raise ValueError(f"interface.kind {kind!r} needs a ROS node: use hot_ros.arm_bridge.JointTrajectoryBridge")
    return MujocoArm(cfg)


class QuinticSampler:
    """Positions, velocities and accelerations between trajectory points by quintic
    Hermite interpolation of each interval (as joint_trajectory_controller does when
    points carry all three); held at the ends."""

    def __init__(self, t, q, qd=None, qdd=None):
        self.t = np.asarray(t, float)
        self.q = np.asarray(q, float)
        self.qd = np.zeros_like(self.q) if qd is None or len(qd) == 0 else np.asarray(qd, float)
        self.qdd = np.zeros_like(self.q) if qdd is None or len(qdd) == 0 else np.asarray(qdd, float)

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def __call__(self, t):
        t = np.clip(np.asarray(t, float), self.t[0], self.t[-1])
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = (self.t[i + 1] - self.t[i])[:, None]
        s = ((t - self.t[i])[:, None]) / h
        p0, p1 = self.q[i], self.q[i + 1]
        v0, v1 = self.qd[i] * h, self.qd[i + 1] * h
        a0, a1 = self.qdd[i] * h * h, self.qdd[i + 1] * h * h
        # quintic Hermite basis in s
        s2, s3, s4, s5 = s * s, s ** 3, s ** 4, s ** 5
        c0 = p0
        c1 = v0
        c2 = 0.5 * a0
        c3 = 10 * (p1 - p0) - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1
        c4 = -15 * (p1 - p0) + 8 * v0 + 7 * v1 + 1.5 * a0 - a1
        c5 = 6 * (p1 - p0) - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1
        pos = c0 + c1 * s + c2 * s2 + c3 * s3 + c4 * s4 + c5 * s5
        vel = (c1 + 2 * c2 * s + 3 * c3 * s2 + 4 * c4 * s3 + 5 * c5 * s4) / h
        acc = (2 * c2 + 6 * c3 * s + 12 * c4 * s2 + 20 * c5 * s3) / (h * h)
        return pos, vel, acc


class JointTrajectoryFollower:
    """The MuJoCo RM75-B behind a joint-trajectory controller interface: holds its
    joints, and follows a received trajectory (times from its start, positions,
    velocities, accelerations) on the same servo as the in-process arm. The tool
    is the bare default handle behind the configured wrist, on a base at the
    origin (a joint-space controller does not know the task world)."""

    def __init__(self, cfg: ArmConfig | None = None, q0=None, tool=None):
        self.cfg = cfg or load_arm_config()
        wrist = Wrist.from_config(self.cfg)
        self.model = build_arm_spec(self.cfg, tool, wrist=wrist).compile()
        self.ff_model = build_arm_spec(self.cfg, tool, wrist=wrist, wrist_rigid=True).compile()
        self.dt = float(self.model.opt.timestep)
        self.q = np.zeros(7) if q0 is None else np.asarray(q0, float)

    def follow(self, t, q, qd=None, qdd=None, on_step=None) -> dict:
        """Simulate the trajectory from the arm's current joints (which should be its
        first point); returns the record (t, q, qd, tau, ...) at the simulation step."""
        sampler = QuinticSampler(t, q, qd, qdd)
        ex = self.cfg.execution
        n_steps = int(np.ceil((sampler.duration + float(ex["settle_s"])) / self.dt))
        grid = np.arange(n_steps + 1) * self.dt
        setpoint, q_cmd = servo_commands(self.ff_model, self.cfg, sampler, grid, self.dt)
        rec = run_servo(self.model, self.cfg, setpoint[:n_steps], self.q, on_step=on_step, q_cmd=q_cmd)
        rec["t"] = grid
        self.q = rec["q"][-1].copy()
        return rec


__all__ = ["KINDS", "interface_settings", "plan_samples", "check_start", "MujocoArm", "make_arm",
           "QuinticSampler", "JointTrajectoryFollower", "report_from_samples"]
