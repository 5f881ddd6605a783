"""Shared by the executor node's tests: a verified Design (evaluated and verified here, as a
design run verifies one), the executor as a separate process, and a test peer over real
DDS that listens on every topic through which the executor could command an arm."""
import functools
import json
import subprocess
import sys
import time
from pathlib import Path

from processes import ROOT, ros_env

import rclpy
from geometry_msgs.msg import Transform
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())
CONTROLLER_TOPIC = "/joint_trajectory_controller/joint_trajectory"   # config/arm.yaml interface.trajectory_topic


def latched(depth: int = 1) -> QoSProfile:
    return QoSProfile(depth=depth, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


@functools.lru_cache(maxsize=None)
def _verified(task: str) -> str:
    from hot_core.design import verification
    from hot_core.tasks import reference_design
    from hot_core.evaluate import certify, replay
    from hot_core.execution import arm_verification
    d = reference_design(task)
    d.action = {"values": STORED[task]["values"]}
    out, tr, sim, _ = replay(task, d, d.action["values"])
    d.trajectory = sim.handle_path(tr, 0, max(1, int(round(0.01 / sim.dt))))
    cert = certify(task, d, d.action["values"])
    arm = arm_verification(task, d.to_dict())
    d.evaluation = {"success": bool(out.success and cert["success"] and arm["success"]), "certified": cert["success"],
                    "milestones": int(out.milestones), "arm": arm}
    assert verification(d.to_dict()) == (True, ""), d.evaluation
    return d.to_json(indent=None)


def verified_design(task: str | None = None) -> dict:
    """The task's reference tool with its stored action, replayed, certified and executed by
    the arm in its task scene: a verified Design (hot_core.design.verification). About 1-2 s.
    task: default any_simulated_task() (tests/task_path.py)."""
    from task_path import any_simulated_task
    return json.loads(_verified(task or any_simulated_task()))


def unverified_design(task: str | None = None) -> dict:
    """The same tool and motion, with a stage-1 success the arm never verified."""
    d = verified_design(task)
    d["evaluation"].pop("arm")
    return d


def multidof(traj: dict) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory(joint_names=["handle"])
    for t, p, q in zip(traj["t"], traj["position"], traj["quaternion"]):
        tf = Transform()
        tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in p)
        tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z = (float(v) for v in q)
        pt = MultiDOFJointTrajectoryPoint(transforms=[tf])
        sec = int(t)
        pt.time_from_start.sec = sec
        pt.time_from_start.nanosec = int(round((t - sec) * 1e9))
        msg.points.append(pt)
    return msg


class Executor(subprocess.Popen):
    """The executor node as a process whose output goes to a file (a pipe nobody reads
    while the test runs would fill and block the node's logging): output() reads it."""

    def __init__(self, domain: int, *params: str):
        import tempfile
        self.log = tempfile.NamedTemporaryFile("w+", prefix="hot-executor-", suffix=".log")
        args = [sys.executable, "-m", "hot_ros.executor", "--ros-args"]
        for p in params:
            args += ["-p", p]
        super().__init__(args, cwd=ROOT, env=ros_env(domain), stdout=self.log, stderr=subprocess.STDOUT, text=True)

    def output(self) -> str:
        with open(self.log.name) as f:
            return f.read()


def start_executor(domain: int, *params: str) -> Executor:
    return Executor(domain, *params)


def memory_kb(pid: int) -> dict:
    """VmHWM (peak resident) and VmRSS of a process, in kB."""
    out = {}
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        key, _, value = line.partition(":")
        if key in ("VmHWM", "VmRSS"):
            out[key] = int(value.split()[0])
    return out


class Peer:
    """An rclpy node in its own context: records hot/arm/report (parsed), hot/arm/plan,
    hot/arm/joint_states and the controller's trajectory topic; publishes on hot/design and
    hot/trajectory (deep histories, so that a burst reaches the executor whole)."""

    def __init__(self, domain: int, procs=(), design_depth: int = 500):
        import os
        os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node("hot_executor_test_peer", context=self.ctx)
        self.reports, self.plans, self.joints, self.commands = [], [], [], []
        sub = self.node.create_subscription
        sub(String, "hot/arm/report", lambda m: self.reports.append(json.loads(m.data)), latched(1000))
        sub(JointTrajectory, "hot/arm/plan", self.plans.append, latched(100))
        sub(JointState, "hot/arm/joint_states", self.joints.append, 10000)
        sub(JointTrajectory, CONTROLLER_TOPIC, self.commands.append, 100)
        self.pub_design = self.node.create_publisher(String, "hot/design", latched(design_depth))
        reliable = QoSProfile(depth=design_depth, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_traj = self.node.create_publisher(MultiDOFJointTrajectory, "hot/trajectory", reliable)
        self.ex = rclpy.executors.SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.procs = list(procs)

    def spin_until(self, cond, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            self.ex.spin_once(timeout_sec=0.05)
            for p in self.procs:
                assert p.poll() is None, f"exited {p.returncode}: " + (p.output()[-5000:] if hasattr(p, "output")
                                                                       else p.stdout.read())
        return cond()

    def spin(self, seconds: float):
        self.spin_until(lambda: False, seconds)

    def wait_matched(self, timeout: float = 30.0):
        assert self.spin_until(lambda: self.pub_design.get_subscription_count() > 0
                               and self.pub_traj.get_subscription_count() > 0
                               and self.node.count_publishers("hot/arm/report") > 0, timeout), \
            "the executor never subscribed"

    def design(self, doc) -> None:
        self.pub_design.publish(String(data=doc if isinstance(doc, str) else json.dumps(doc)))

    def trajectory(self, traj: dict) -> None:
        self.pub_traj.publish(multidof(traj))

    def report_for(self, sequence: int):
        return next((r for r in self.reports if r.get("sequence") == sequence), None)

    def close(self):
        rclpy.try_shutdown(context=self.ctx)


def wait_exit(proc: Executor, timeout: float = 60.0) -> str:
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    return proc.output()
