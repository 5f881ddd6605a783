"""The HOT executor node: Designs in, RM75-B plans and execution reports out.

Subscribes
  hot/design      std_msgs/String (latched): a Design JSON; its `trajectory` is run with its tool
  hot/trajectory  trajectory_msgs/MultiDOFJointTrajectory: handle poses (first transform of each
                  point) in the task world, run with the bare handle
Publishes
  hot/arm/plan          trajectory_msgs/JointTrajectory (latched): the timed joint plan
  hot/arm/joint_states  sensor_msgs/JointState: the simulated arm while it executes
  hot/arm/report        std_msgs/String (latched): the execution report (or refusal) as JSON whose
                        "schema" and "version" keys name its format (hot.execution_report, 1)
  hot/arm/status        diagnostic_msgs/DiagnosticArray (latched): the same, for rqt/diagnostics

Planning, every check and the rehearsal on the MuJoCo arm are
hot_core.execution.execute_design (task scene or free space, chosen there);
only a plan that passed them all is published and commanded. The arm is the
in-process MuJoCo RM75-B (joint states played on hot/arm/joint_states) or, with
arm_interface:=joint_trajectory_controller, a real arm's ros2_control
controller through hot_ros.arm_bridge. This file only converts messages. Work runs on one worker thread so the node keeps spinning
(and keeps receiving) while an execution plays back.
"""
import collections
import hashlib
import json
import math
import queue
import threading
import time

import numpy as np
import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory

# Every parameter of the node, with its default and meaning.
PARAMETERS = {
    "fastest": (False, "run a design as fast as the arm's limits allow (its timing scaled uniformly) instead of at its own timing"),
    "joint_state_rate_hz": (50.0, "rate of hot/arm/joint_states during playback of an execution"),
    "realtime_factor": (1.0, "playback speed of joint states: 1 = real time, 0 = as fast as possible"),
    "base_pose": ([0.0], "arm base in the task world as [x, y, z, yaw_deg]; any other length: automatic"),
    "base_z": (float("nan"), "with automatic placement, height of the surface the arm stands on; NaN: free"),
    "frame_id": ("world", "frame of the task world, for message headers"),
    # On by default: the question a Design's execution answers is whether the task still succeeds
    # when the arm moves the tool (under a second per Design). A bare trajectory has no task and is
    # executed in free space; set it off to check only planning and tracking of a Design's motion.
    "task_scene": (True, "execute a Design inside its task scene and judge the task's milestones "
                         "(hot_core.execution.task_scene): the report adds task_success, milestones and the "
                         "task outcome, and success then also needs the task achieved"),
    "arm_interface": ("", "the arm to command: mujoco (in-process, joint states on hot/arm/joint_states) or "
                          "joint_trajectory_controller (the bridge to a ros2_control controller); empty: "
                          "config/arm.yaml interface.kind"),
    "controller_topic": ("", "the bridge's trajectory_msgs/JointTrajectory topic; empty: config/arm.yaml "
                             "interface.trajectory_topic"),
    "controller_joint_states_topic": ("", "the bridge's sensor_msgs/JointState topic; empty: config/arm.yaml "
                                          "interface.joint_states_topic"),
    "trajectory_grace_s": (1.0, "a hot/trajectory equal to a Design's trajectory received within this long "
                                "is skipped: the Design (with its tool) is executed instead"),
}

# hot/arm/report's JSON names its format, as the Design JSON does ("schema": "hot.design").
REPORT_SCHEMA, REPORT_VERSION = "hot.execution_report", 1

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _duration(t: float) -> Duration:
    sec = int(math.floor(t))
    return Duration(sec=sec, nanosec=int(round((t - sec) * 1e9)) % 1_000_000_000)


def fingerprint(traj) -> str | None:
    """A digest of a handle trajectory (to 1 um / 1 us), to recognise the same
    motion arriving as a Design and as a MultiDOFJointTrajectory."""
    try:
        parts = [np.round(np.asarray(traj[k], dtype=float), 6).tobytes() for k in ("t", "position", "quaternion")]
    except (KeyError, TypeError, ValueError):
        return None
    return hashlib.sha1(b"|".join(parts)).hexdigest()


def trajectory_from_msg(msg: MultiDOFJointTrajectory) -> dict:
    """MultiDOFJointTrajectory -> the handle trajectory dict of hot_core.arm."""
    t, pos, quat = [], [], []
    for k, p in enumerate(msg.points):
        if not p.transforms:
            raise ValueError(f"hot/trajectory point {k} has no transform")
        tf = p.transforms[0]
        t.append(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9)
        pos.append([tf.translation.x, tf.translation.y, tf.translation.z])
        quat.append([tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z])
    return {"t": t, "position": pos, "quaternion": quat}


class ExecutorNode(Node):
    def __init__(self):
        super().__init__("hot_executor")
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default)
        self.pub_plan = self.create_publisher(JointTrajectory, "hot/arm/plan", LATCHED)
        self.pub_joints = self.create_publisher(JointState, "hot/arm/joint_states", 10)
        self.pub_report = self.create_publisher(String, "hot/arm/report", LATCHED)
        self.pub_status = self.create_publisher(DiagnosticArray, "hot/arm/status", LATCHED)
        self.create_subscription(String, "hot/design", self.on_design, LATCHED)
        self.create_subscription(MultiDOFJointTrajectory, "hot/trajectory", self.on_trajectory, 10)
        self._make_arm()
        self.jobs = queue.Queue()
        self.design_prints = collections.deque(maxlen=16)   # trajectories of Designs received
        self.sequence = 0
        self.stopping = threading.Event()
        self.worker = threading.Thread(target=self._work, daemon=True)
        self.worker.start()
        self.get_logger().info("ready: send a Design on hot/design or poses on hot/trajectory")

    def param(self, name):
        return self.get_parameter(name).value

    def _make_arm(self):
        """The arm interface (hot_core.arm.interface): in-process MuJoCo, or the bridge."""
        from hot_core.arm.config import load_arm_config
        from hot_core.arm.interface import KINDS, interface_settings
        cfg = load_arm_config()
        self.arm_kind = self.param("arm_interface") or interface_settings(cfg)["kind"]
        if self.arm_kind not in KINDS:
            raise ValueError(f"arm_interface must be one of {', '.join(KINDS)}, got {self.arm_kind!r}")
        self.bridge = None
        if self.arm_kind == "joint_trajectory_controller":
            from hot_ros.arm_bridge import JointTrajectoryBridge
            self.bridge = JointTrajectoryBridge(self, cfg, self.param("controller_topic") or None,
                                                self.param("controller_joint_states_topic") or None)
            self.get_logger().info(f"arm: joint_trajectory_controller bridge on {self.bridge.trajectory_topic} "
                                   f"(feedback {self.bridge.joint_states_topic})")

    # -- inputs: only queue the work ------------------------------------------
    def on_design(self, msg: String):
        # The designer publishes each Design's motion on hot/trajectory as well;
        # remember it so that copy is not executed a second time, tool-less.
        try:
            fp = fingerprint(json.loads(msg.data).get("trajectory") or {})
        except (ValueError, AttributeError):
            fp = None
        if fp:
            self.design_prints.append(fp)
        self.jobs.put(("design", msg.data))

    def on_trajectory(self, msg: MultiDOFJointTrajectory):
        self.jobs.put(("trajectory", (msg, time.monotonic())))

    def close(self):
        self.stopping.set()
        self.jobs.put(None)
        self.worker.join(timeout=30.0)   # an execution in hand ends at its next joint state

    # -- the work -------------------------------------------------------------
    def _work(self):
        while not self.stopping.is_set():
            job = self.jobs.get()
            if job is None:
                return
            self.sequence += 1
            try:
                self._run(*job)
            except Exception as exc:   # a bad input must never take the node down
                if self.stopping.is_set():
                    return   # shutting down: the context may be gone; nothing left to report to
                self._publish_report({"success": False, "refused": True, "reason": "error",
                                      "message": f"{type(exc).__name__}: {exc}"}, job[0])

    def _run(self, source, payload):
        from hot_core.arm.errors import TrajectoryRefused
        from hot_core.execution import execute_design, safety_refusal

        if source == "design":
            doc, where = payload, "hot/design"
        else:
            msg, received = payload
            try:
                traj = trajectory_from_msg(msg)
            except ValueError as exc:
                self._publish_report({"success": False, "refused": True, "reason": "invalid", "message": str(exc)},
                                     source)
                return
            # give the Design it may have come with time to arrive
            time.sleep(max(0.0, received + float(self.param("trajectory_grace_s")) - time.monotonic()))
            if fingerprint(traj) in self.design_prints:
                self.get_logger().info(f"trajectory #{self.sequence} is the motion of a Design received "
                                       "on hot/design: executed with its tool there, skipped here")
                return
            doc, where = {"trajectory": traj}, "hot/trajectory"
        bp = list(self.param("base_pose"))
        base = (bp[:3], math.radians(bp[3])) if len(bp) == 4 else None
        bz = float(self.param("base_z"))
        # 1. plan, check every limit and clearance, rehearse on the MuJoCo arm (in the task
        #    scene for a Design, unless task_scene is off): nothing is commanded yet
        out = execute_design(doc, task_scene=bool(self.param("task_scene")), base_pose=base,
                             base_z=None if math.isnan(bz) else bz,
                             follow_timing=False if self.param("fastest") else None, keep=True, where=where)
        report = out.pop("report", None)
        refusal = safety_refusal(out)
        if out["refused"] or refusal is not None or report is None:
            # refused: published only as a report, never as a plan or a command
            if refusal is not None:
                out.update(success=False, refused=True, **refusal)
            self._publish_report(out, source)
            return
        # 2. the plan passed every check: command the arm
        out["interface"] = self.arm_kind
        if self.bridge is not None:
            try:
                arm_report = self.bridge.execute(report.plan, self.stopping)
            except TrajectoryRefused as exc:
                out.update(success=False, refused=True, **exc.as_dict())
                self._publish_report(out, source)
                return
            self.pub_plan.publish(self._plan_msg(report))
            out["rehearsal"] = {k: out.get(k) for k in ("tracking_rms_m", "tracking_max_m", "limit_violations",
                                                        "success", "reasons")}
            arm = arm_report.summary()
            out["arm"] = {k: arm[k] for k in ("tracking_rms_m", "tracking_max_m", "orientation_rms_rad",
                                              "orientation_max_rad", "servo_rms_m", "limit_violations",
                                              "violations", "effort_saturated_steps", "duration_s", "reasons")}
            out.update(tracking_rms_m=arm["tracking_rms_m"], tracking_max_m=arm["tracking_max_m"])
            out["limit_violations"] = int(out["limit_violations"]) + int(arm["limit_violations"])
            if arm["reasons"]:
                out["success"] = False
                out["reasons"] = list(out.get("reasons") or []) + [f"arm: {r}" for r in arm["reasons"]]
        else:
            self.pub_plan.publish(self._plan_msg(report))
            self._play(report)
        self._publish_report(out, source)

    def _plan_msg(self, report) -> JointTrajectory:
        plan = report.plan
        msg = JointTrajectory()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = self.param("frame_id")
        msg.joint_names = list(plan.cfg.joint_names)
        t, q, qd, qdd = plan.timed.waypoints()
        for k in range(len(t)):
            msg.points.append(JointTrajectoryPoint(
                positions=q[k].tolist(), velocities=qd[k].tolist(), accelerations=qdd[k].tolist(),
                time_from_start=_duration(float(t[k]))))
        return msg

    def _play(self, report):
        ex = report.executed
        names = list(report.plan.cfg.joint_names)
        dt = report.timestep_s
        stride = max(1, int(round(1.0 / (float(self.param("joint_state_rate_hz")) * dt))))
        factor = float(self.param("realtime_factor"))
        start = time.monotonic()
        for k in range(0, len(ex["t"]), stride):
            if self.stopping.is_set():
                return
            if factor > 0:
                wait = start + ex["t"][k] / factor - time.monotonic()
                if wait > 0:
                    time.sleep(wait)
            msg = JointState(name=names, position=ex["q"][k].tolist(), velocity=ex["qd"][k].tolist(),
                             effort=ex["tau"][k].tolist())
            msg.header.stamp = self.get_clock().now().to_msg()
            msg.header.frame_id = self.param("frame_id")
            self.pub_joints.publish(msg)

    def _publish_report(self, report: dict, source: str):
        report = {"schema": REPORT_SCHEMA, "version": REPORT_VERSION, "sequence": self.sequence, "source": source,
                  **report}
        self.pub_report.publish(String(data=json.dumps(report, default=float)))
        st = DiagnosticStatus(name="hot executor", hardware_id="rm75b_mujoco")
        if report.get("refused"):
            st.level = DiagnosticStatus.ERROR
            st.message = f"refused ({report.get('reason')}): {report.get('message')}"
            self.get_logger().error(f"{source} #{self.sequence} {st.message}")
        else:
            st.level = DiagnosticStatus.OK if report["success"] else DiagnosticStatus.WARN
            st.message = ("executed within tolerance and limits" if report["success"]
                          else "executed, but " + "; ".join(report.get("reasons", [])))
            self.get_logger().info(
                f"{source} #{self.sequence} {st.message}: tracking RMS {report['tracking_rms_m'] * 1e3:.3f} mm, "
                f"{report['limit_violations']} limit violations, plan {report['plan_seconds'] * 1e3:.0f} ms, "
                f"duration {report['duration_s']:.2f} s")
        # units in the key names (m, s); time_stretch is a ratio (executed / designed duration)
        for key in ("success", "refused", "reason", "task", "tracking_rms_m", "tracking_max_m", "limit_violations",
                    "plan_seconds", "duration_s", "nominal_duration_s", "time_stretch", "sequence", "task_success",
                    "milestones", "milestones_total"):
            if key in report:
                st.values.append(KeyValue(key=key, value=str(report[key])))
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.header.frame_id = self.param("frame_id")
        self.pub_status.publish(arr)


def main(args=None):
    from rclpy.signals import SignalHandlerOptions
    from hot_core.stopping import stop_on_signals
    from hot_ros.spinning import spin_until_stopped
    # Our handlers only ask the work to stop; rclpy's would invalidate the context under a
    # publish of the work thread (a traceback on Ctrl-C).
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    node = ExecutorNode()
    try:
        spin_until_stopped(node, stop)
        node.close()
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
