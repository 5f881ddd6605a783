"""The bridge to a real arm: a checked ArmPlan out as trajectory_msgs/JointTrajectory to a
ros2_control joint_trajectory_controller, tracking back from sensor_msgs/JointState.

    bridge = JointTrajectoryBridge(node, cfg, trajectory_topic, joint_states_topic)
    report = bridge.execute(plan)     # blocks until the arm reports the plan's end; an ExecutionReport
    bridge.hold()                     # an empty trajectory: the controller stops where it is

The trajectory carries the timed plan sampled at interface.controller_rate_hz
(positions, velocities and accelerations; the controller interpolates between
them) and header.stamp = the instant it is to start, a little after it is sent.
The joint states the arm publishes from then until the plan's end plus its
settle time become the report (hot_core.arm.execute.report_from_samples):
tracking, limits and efforts measured on what the arm did. The arm must be at
the plan's first point (no approach move is planned): otherwise nothing is
sent (NotAtStartError). The node must be spinning on another thread. A job cut short
(execute's `stopping` set) ends with hold(): ros2_control's joint_trajectory_controller
takes an empty trajectory as "stop the current one and hold the position".
"""
from __future__ import annotations

import threading
import time

import numpy as np
from builtin_interfaces.msg import Duration
from rclpy.time import Time
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from hot_core.arm.interface import check_start, interface_settings, plan_samples, report_from_samples

START_LEAD_S = 0.2     # the trajectory is stamped to start this long after it is sent


def duration_msg(t: float) -> Duration:
    sec = int(np.floor(t))
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def joint_trajectory_msg(plan, rate_hz: float, stamp=None, frame_id: str = "") -> JointTrajectory:
    t, q, qd, qdd = plan_samples(plan, rate_hz)
    msg = JointTrajectory(joint_names=list(plan.cfg.joint_names))
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    for k in range(len(t)):
        msg.points.append(JointTrajectoryPoint(positions=q[k].tolist(), velocities=qd[k].tolist(),
                                               accelerations=qdd[k].tolist(), time_from_start=duration_msg(float(t[k]))))
    return msg


class JointTrajectoryBridge:
    kind = "joint_trajectory_controller"

    def __init__(self, node, cfg, trajectory_topic: str | None = None, joint_states_topic: str | None = None,
                 rate_hz: float | None = None):
        s = interface_settings(cfg)
        self.node, self.cfg = node, cfg
        self.rate_hz = float(rate_hz or s["controller_rate_hz"])
        self.timeout = float(s["feedback_timeout_s"])
        self.trajectory_topic = trajectory_topic or s["trajectory_topic"]
        self.joint_states_topic = joint_states_topic or s["joint_states_topic"]
        self.pub = node.create_publisher(JointTrajectory, self.trajectory_topic, 10)
        node.create_subscription(JointState, self.joint_states_topic, self._on_state, 200)
        self.names = list(cfg.joint_names)
        self._lock = threading.Lock()
        self._latest = None
        self._record = None

    def _on_state(self, msg: JointState):
        try:
            order = [list(msg.name).index(n) for n in self.names]
        except ValueError:
            return     # another arm's joints
        q = np.asarray(msg.position, float)[order]
        qd = np.asarray(msg.velocity, float)[order] if len(msg.velocity) == len(msg.name) else None
        eff = np.asarray(msg.effort, float)[order] if len(msg.effort) == len(msg.name) else None
        t = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        with self._lock:
            self._latest = q
            if self._record is not None:
                self._record.append((t, q, qd, eff))

    def current(self):
        with self._lock:
            return None if self._latest is None else self._latest.copy()

    def wait_for_state(self, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and self.current() is None:
            time.sleep(0.02)
        return self.current() is not None

    def execute(self, plan, stopping: threading.Event | None = None):
        """Send the plan and measure how the arm followed it. Raises NotAtStartError
        (nothing sent) unless the arm reports being at the plan's first point."""
        self.wait_for_state(self.timeout)
        check_start(plan, self.current(), self.cfg)
        clock = self.node.get_clock()
        t0 = clock.now().nanoseconds * 1e-9 + START_LEAD_S
        stamp = Time(nanoseconds=int(round(t0 * 1e9))).to_msg()
        with self._lock:
            self._record = []
        self.pub.publish(joint_trajectory_msg(plan, self.rate_hz, stamp))
        t_start = time.perf_counter()
        t_end = t0 + plan.duration + float(self.cfg.execution["settle_s"])
        deadline = time.monotonic() + START_LEAD_S + plan.duration + float(self.cfg.execution["settle_s"]) + self.timeout
        while time.monotonic() < deadline:
            if stopping is not None and stopping.is_set():
                break
            with self._lock:
                last = self._record[-1][0] if self._record else None
            if last is not None and last >= t_end:
                break
            time.sleep(0.02)
        with self._lock:
            rows, self._record = self._record, None
        rows = [r for r in rows if t0 - 1e-6 <= r[0] <= t_end + 1e-6]
        if len(rows) < 2 or rows[-1][0] < t_end - 0.05:
            raise TimeoutError(f"the arm reported {len(rows)} joint states on {self.joint_states_topic} "
                               f"during the plan's {plan.duration:.2f} s; it did not follow it (or is not there)")
        t = np.array([r[0] for r in rows]) - t0
        q = np.array([r[1] for r in rows])
        qd = np.array([r[2] for r in rows]) if all(r[2] is not None for r in rows) else None
        eff = np.array([r[3] for r in rows]) if all(r[3] is not None for r in rows) else None
        if t[0] > 1e-6:      # the arm held its first point until the start
            t = np.concatenate([[0.0], t])
            q = np.vstack([plan.timed.q[:1], q])
            qd = None if qd is None else np.vstack([np.zeros((1, 7)), qd])
            eff = None if eff is None else np.vstack([eff[:1], eff])
        return report_from_samples(plan, t, q, qd, eff, execute_seconds=time.perf_counter() - t_start)

    def hold(self):
        """Tell the controller to stop following and hold where it is (an empty trajectory)."""
        self.pub.publish(JointTrajectory(joint_names=list(self.names)))
