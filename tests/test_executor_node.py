"""The executor node over real DDS: a separate process, this test as its peer."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import domain_id, ros_env, stop

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = domain_id(67)

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Transform  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint  # noqa: E402

from hot_core.arm import synthetic  # noqa: E402
from hot_core.tasks import reference_design  # noqa: E402
from task_path import any_simulated_task  # noqa: E402

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _env():
    return ros_env(DOMAIN)


def _multidof(traj: dict) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory(joint_names=["handle"])
    for t, p, q in zip(traj["t"], traj["position"], traj["quaternion"]):
        tf = Transform()
        tf.translation.x, tf.translation.y, tf.translation.z = p
        tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z = q
        pt = MultiDOFJointTrajectoryPoint(transforms=[tf])
        pt.time_from_start.sec = int(t)
        pt.time_from_start.nanosec = int(round((t - int(t)) * 1e9))
        msg.points.append(pt)
    return msg


@pytest.fixture
def node_proc():
    proc = subprocess.Popen(
        [sys.executable, "-m", "hot_ros.executor", "--ros-args", "-p", "realtime_factor:=0.0",
         "-p", "task_scene:=false", "-p", "preview_unverified:=true", "-p", "execute_bare_trajectories:=true",
         "-p", "joint_state_rate_hz:=100.0"],
        cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    yield proc
    stop(proc, timeout=10)


def test_executor_node_plans_executes_refuses_and_keeps_running(node_proc):
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    try:
        peer = rclpy.create_node("hot_executor_test_peer", context=ctx)
        reports, plans, joints = [], [], []
        peer.create_subscription(String, "hot/arm/report", lambda m: reports.append(json.loads(m.data)), LATCHED)
        peer.create_subscription(JointTrajectory, "hot/arm/plan", plans.append, LATCHED)
        # the node publishes the whole execution in a burst (realtime_factor 0): a history deeper than it
        peer.create_subscription(JointState, "hot/arm/joint_states", joints.append, 1000)
        pub_design = peer.create_publisher(String, "hot/design", LATCHED)
        pub_traj = peer.create_publisher(MultiDOFJointTrajectory, "hot/trajectory", 10)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(peer)

        def spin_until(cond, timeout):
            end = time.monotonic() + timeout
            while time.monotonic() < end and not cond():
                ex.spin_once(timeout_sec=0.05)
                assert node_proc.poll() is None, node_proc.stdout.read()
            return cond()

        # 1. a Design with a task's reference tool and a twisting motion
        design = reference_design(TASK)
        design.trajectory = synthetic.twist(angle_deg=90.0, duration=2.0)
        # as the designer does: the same motion also on hot/trajectory, which must not run twice
        # (hot/trajectory is volatile: wait until the node's subscription is matched)
        assert spin_until(lambda: pub_traj.get_subscription_count() > 0, 20)
        pub_traj.publish(_multidof(design.trajectory))
        pub_design.publish(String(data=design.to_json(indent=None)))
        assert spin_until(lambda: len(reports) >= 2, 60), f"no execution report: {reports}"
        by_source = {x["source"]: x for x in reports}
        r = by_source["design"]
        assert r["refused"] is False and r["success"] is True, json.dumps(r)[:2000]
        assert r["verified"] is False and "previewed" in r["preview"], r
        assert r["tracking_rms_m"] <= 0.002 and r["limit_violations"] == 0
        assert r["task"] == TASK
        # its copy on hot/trajectory was skipped, and said so
        skip = by_source["trajectory"]
        assert skip["refused"] is True and skip["reason"] == "duplicate", skip
        assert f"#{r['sequence']}" in skip["message"]
        assert spin_until(lambda: len(plans) >= 1, 10)
        plan = plans[-1]
        assert plan.joint_names == [f"joint{i}" for i in range(1, 8)]
        assert len(plan.points) > 10
        t_end = plan.points[-1].time_from_start.sec + plan.points[-1].time_from_start.nanosec * 1e-9
        assert abs(t_end - r["duration_s"]) < 1e-6
        assert spin_until(lambda: len(joints) > 100, 10), len(joints)
        assert len(joints[0].position) == 7 and len(joints[0].effort) == 7

        # 2. a broken Design (a NaN) is refused with a clear status; the node stays up
        bad = synthetic.line()
        bad["position"][7][1] = float("nan")
        pub_design.publish(String(data=json.dumps({"trajectory": bad})))
        assert spin_until(lambda: len(reports) >= 3, 30)
        r = reports[-1]
        assert r["refused"] is True and r["success"] is False
        assert r["reason"] == "invalid" and "NaN" in r["message"] and "trajectory.position[7][1]" in r["message"], r

        # 3. a plain handle trajectory on hot/trajectory still executes afterwards (execute_bare_trajectories)
        pub_traj.publish(_multidof(synthetic.line(length=0.15, duration=1.5)))
        assert spin_until(lambda: len(reports) >= 4, 60)
        r = reports[-1]
        assert r["source"] == "trajectory" and r["success"] is True, r
        assert r["tracking_rms_m"] <= 0.002
        # one report per input, in order of arrival: no input executed twice, none unanswered
        spin_until(lambda: len(reports) > 4, 1.5)
        assert sorted(x["sequence"] for x in reports) == [1, 2, 3, 4], reports
        assert len(plans) == 2, "two executions: the Design and the bare trajectory"
    finally:
        rclpy.try_shutdown(context=ctx)
    # the node logged the refusal as a clear line and exits cleanly on SIGINT
    node_proc.send_signal(signal.SIGINT)
    out, _ = node_proc.communicate(timeout=15)
    assert "refused (invalid)" in out
    assert "refused (duplicate)" in out
    assert node_proc.returncode in (0, -signal.SIGINT), out
