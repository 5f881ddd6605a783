"""The MuJoCo RM75-B as its own node, behind a joint_trajectory_controller interface.

Subscribes
  <trajectory_topic>    trajectory_msgs/JointTrajectory (default
                        /joint_trajectory_controller/joint_trajectory, as ros2_control's
                        controller): followed from header.stamp (now if zero); an empty
                        one (no points) stops the trajectory being followed and holds there
Publishes
  <joint_states_topic>  sensor_msgs/JointState (default /joint_states) at joint_state_rate_hz:
                        the simulated arm, holding still when it has nothing to follow

The simulation is hot_core.arm.interface.JointTrajectoryFollower (the same
servo and compliant wrist as the in-process arm, the bare default handle). It
stands in for a real arm so that the executor's bridge (hot_ros.arm_bridge)
can be tested over real DDS: the executor cannot tell it from a real one.
"""
import queue
import threading
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.time import Time
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

PARAMETERS = {
    "trajectory_topic": ("", "JointTrajectory topic to follow; empty: config/arm.yaml interface.trajectory_topic"),
    "joint_states_topic": ("", "JointState topic to publish; empty: config/arm.yaml interface.joint_states_topic"),
    "joint_state_rate_hz": (0.0, "joint state rate; 0: config/arm.yaml interface.joint_state_rate_hz"),
    "initial_positions": ([0.0], "the arm's joints at start (rad, 7 values); any other length: the IK's preferred posture"),
    "realtime_factor": (1.0, "1 = real time; larger runs the trajectory faster than the wall clock"),
}


class MujocoArmNode(Node):
    def __init__(self):
        super().__init__("hot_mujoco_arm")
        from hot_core.arm.config import load_arm_config
        from hot_core.arm.interface import JointTrajectoryFollower, interface_settings
        for name, (default, _text) in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.cfg = load_arm_config()
        s = interface_settings(self.cfg)
        q0 = list(self.get_parameter("initial_positions").value)
        if len(q0) != 7:
            q0 = np.radians(np.asarray(self.cfg.ik["preferred_posture_deg"], float))
        self.arm = JointTrajectoryFollower(self.cfg, q0=np.asarray(q0, float))
        self.names = list(self.cfg.joint_names)
        self.rate = float(self.get_parameter("joint_state_rate_hz").value) or float(s["joint_state_rate_hz"])
        traj_topic = self.get_parameter("trajectory_topic").value or s["trajectory_topic"]
        js_topic = self.get_parameter("joint_states_topic").value or s["joint_states_topic"]
        self.pub = self.create_publisher(JointState, js_topic, 50)
        self.create_subscription(JointTrajectory, traj_topic, self.on_trajectory, 10)
        self.jobs = queue.Queue()
        self.busy = threading.Event()
        self.halt = threading.Event()
        self.stopping = threading.Event()
        self.hold_timer = self.create_timer(1.0 / self.rate, self._hold)
        self.worker = threading.Thread(target=self._work, daemon=True)
        self.worker.start()
        self.get_logger().info(f"MuJoCo RM75-B: following {traj_topic}, publishing {js_topic} at {self.rate:g} Hz")

    def _state(self, stamp_ns: int, q, qd, tau):
        msg = JointState(name=self.names, position=np.asarray(q).tolist(), velocity=np.asarray(qd).tolist(),
                         effort=np.asarray(tau).tolist())
        msg.header.stamp = Time(nanoseconds=int(stamp_ns)).to_msg()
        self.pub.publish(msg)

    def _hold(self):
        if not self.busy.is_set():
            self._state(self.get_clock().now().nanoseconds, self.arm.q, np.zeros(7), np.zeros(7))

    def on_trajectory(self, msg: JointTrajectory):
        if not msg.points:      # as ros2_control's controller: stop and hold
            self.halt.set()
            return
        self.jobs.put(msg)

    def close(self):
        self.stopping.set()
        self.jobs.put(None)
        self.worker.join(timeout=5.0)

    def _work(self):
        while not self.stopping.is_set():
            msg = self.jobs.get()
            if msg is None:
                return
            try:
                self._follow(msg)
            except Exception as exc:     # a bad trajectory must not take the arm down
                self.get_logger().error(f"trajectory not followed: {type(exc).__name__}: {exc}")
            finally:
                self.busy.clear()

    def _follow(self, msg: JointTrajectory):
        try:
            order = [list(msg.joint_names).index(n) for n in self.names]
        except ValueError:
            raise ValueError(f"trajectory joints {list(msg.joint_names)} are not this arm's {self.names}") from None
        if len(msg.points) < 2:
            raise ValueError("a trajectory needs at least 2 points")
        t = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
        q = np.array([np.asarray(p.positions, float)[order] for p in msg.points])

        def opt(field):
            rows = [getattr(p, field) for p in msg.points]
            return np.array([np.asarray(r, float)[order] for r in rows]) if all(len(r) == 7 for r in rows) else None
        qd, qdd = opt("velocities"), opt("accelerations")
        start_ns = Time.from_msg(msg.header.stamp).nanoseconds or self.get_clock().now().nanoseconds
        self.halt.clear()
        self.busy.set()
        rec = self.arm.follow(t, q, qd, qdd)
        factor = max(float(self.get_parameter("realtime_factor").value), 1e-6)
        stride = max(1, int(round(1.0 / (self.rate * self.arm.dt))))
        wall0 = time.monotonic() + (start_ns - self.get_clock().now().nanoseconds) * 1e-9
        for k in range(0, len(rec["t"]), stride):
            if self.stopping.is_set():
                return
            if self.halt.is_set():   # hold the last published state (the rest of the record is dropped)
                self.arm.q = np.asarray(rec["q"][max(0, k - stride)], float).copy()
                self.get_logger().info(f"stopped at {rec['t'][max(0, k - stride)]:.2f} s of {rec['t'][-1]:.2f} s "
                                       "(empty trajectory): holding")
                return
            wait = wall0 + rec["t"][k] / factor - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            self._state(start_ns + int(round(rec["t"][k] * 1e9)), rec["q"][k], rec["qd"][k], rec["tau"][k])
        self.get_logger().info(f"followed {len(msg.points)} points, {rec['t'][-1]:.2f} s")


def main(args=None):
    rclpy.init(args=args)
    node = MujocoArmNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.close()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
