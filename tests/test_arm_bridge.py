"""The executor drives an arm through the joint_trajectory_controller interface over real DDS:
the MuJoCo RM75-B runs as its own node (hot_ros.mujoco_arm) behind that interface, so the
executor's bridge cannot tell it from a real arm. The arm's base pose is given (a real arm's
is never searched), bare trajectories are checked in a task's scene. Plans known to
collide or to exceed a limit are refused, even from a Design that claims to be verified, and
nothing reaches the arm's command topics; a job cut short tells the controller to hold."""
import json
import subprocess
import sys

import pytest
from processes import ROOT, domain_id, ros_env, stop
from processes import spin_until as spin_peer

rclpy = pytest.importorskip("rclpy")
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402

from hot_core.arm import plan_and_execute, synthetic  # noqa: E402
from hot_core.arm.config import load_arm_config  # noqa: E402
from hot_core.arm.interface import interface_settings  # noqa: E402
from task_path import any_simulated_task, colliding_design  # noqa: E402
from test_executor_node import _multidof  # noqa: E402

DOMAIN = domain_id(91)
LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
LINE = synthetic.line(length=0.15, duration=1.5)


def too_fast():
    """A handle moving at 20 m/s: beyond what the arm may follow (8x its TCP speed)."""
    return synthetic.line(length=0.4, duration=0.02)


# bare trajectories are checked in the scene of a task from the task path (tests/task_path.py), and
# the arm's base is given, as a real arm's would be: where the automatic placement puts it for LINE
# in the bolt task's scene, whose mount the fixture task shares
BASE = [-0.6165, 0.0, -0.1, 0.0]     # x, y, z, yaw_deg
SCENE = any_simulated_task()


def forged_verified(design):
    """A Design that claims every verdict (certified, arm-verified): the executor checks it anyway."""
    design.evaluation = {"success": True, "certified": True, "arm": {"success": True}}
    return design


@pytest.fixture(scope="module")
def nodes():
    from hot_core.execution.bare import execute_in_scene
    out = execute_in_scene(LINE, SCENE, base_pose=(BASE[:3], 0.0), keep=True)
    assert out["refused"] is False, out
    start = out["report"].plan.timed.q[0]
    env = ros_env(DOMAIN)
    arm = subprocess.Popen([sys.executable, "-m", "hot_ros.mujoco_arm", "--ros-args",
                            "-p", f"initial_positions:={json.dumps([float(x) for x in start])}"],
                           cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ex = subprocess.Popen([sys.executable, "-m", "hot_ros.executor", "--ros-args", "-p", "realtime_factor:=0.0",
                           "-p", "arm_interface:=joint_trajectory_controller", "-p", "trajectory_grace_s:=0.0",
                           "-p", f"base_pose:={json.dumps(BASE)}", "-p", "execute_bare_trajectories:=true",
                           "-p", f"trajectory_scene:={SCENE}"],
                          cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    yield arm, ex
    stop(ex)
    stop(arm)


def test_bridge_refuses_unsafe_plans_and_drives_the_mujoco_arm_node(nodes):
    arm, exe = nodes
    cfg = load_arm_config()
    topics = interface_settings(cfg)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    try:
        peer = rclpy.create_node("hot_bridge_test_peer", context=ctx)
        reports, commands, plans, played, states = [], [], [], [], []
        peer.create_subscription(String, "hot/arm/report", lambda m: reports.append(json.loads(m.data)), LATCHED)
        # every way a plan could reach an arm: the controller's topic, the plan topic, the in-process playback
        peer.create_subscription(JointTrajectory, topics["trajectory_topic"], commands.append, 10)
        peer.create_subscription(JointTrajectory, "hot/arm/plan", plans.append, LATCHED)
        peer.create_subscription(JointState, "hot/arm/joint_states", played.append, 100)
        peer.create_subscription(JointState, topics["joint_states_topic"], states.append, 100)
        pub_design = peer.create_publisher(String, "hot/design", LATCHED)
        pub_traj = peer.create_publisher(MultiDOFJointTrajectory, "hot/trajectory", 10)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(peer)

        def spin_until(cond, timeout):
            return spin_peer(ex, cond, timeout, (arm, exe))

        assert spin_until(lambda: pub_traj.get_subscription_count() > 0 and len(states) > 5, 30), \
            "the MuJoCo arm node publishes no joint states"
        assert spin_until(lambda: peer.count_subscribers(topics["trajectory_topic"]) > 0, 10), \
            "nothing listens on the controller's trajectory topic"

        # 1. a plan known to put the arm into the table (from the given base it cannot even reach
        #    it), from a Design that claims to be verified: refused, nothing commanded
        pub_design.publish(String(data=forged_verified(colliding_design(SCENE)).to_json(indent=None)))
        assert spin_until(lambda: len(reports) >= 1, 90), "no report"
        r = reports[-1]
        assert r["refused"] is True and r["success"] is False and r["reason"] in ("collision", "unreachable"), r

        # 2. a plan known to exceed a limit: refused, nothing commanded
        pub_traj.publish(_multidof(too_fast()))
        assert spin_until(lambda: len(reports) >= 2, 60), "no report"
        r = reports[-1]
        assert r["refused"] is True and r["reason"] == "limit_violation", r
        spin_until(lambda: False, 1.0)
        assert commands == [] and plans == [] and played == [], "a refused plan reached the arm"

        # 3. the same path at a crawl (20 s), cancelled a second after it started: the controller
        #    is told to hold (an empty trajectory), the arm stops a fraction of a millimetre along it
        cancel = peer.create_client(Trigger, "hot/arm/cancel")
        assert cancel.wait_for_service(timeout_sec=10)
        pub_traj.publish(_multidof(synthetic.line(length=0.15, duration=20.0)))
        assert spin_until(lambda: len(commands) >= 1, 60), [(x.get("reason"), x.get("message")) for x in reports[2:]]
        spin_until(lambda: False, 1.0)
        future = cancel.call_async(Trigger.Request())
        assert spin_until(lambda: future.done(), 10) and future.result().success, future.result()
        assert spin_until(lambda: len(reports) >= 3, 30), "no report for the cancelled job"
        r = reports[-1]
        assert r["cut"] is True and r["reason"] == "cancelled" and r["success"] is False, r
        assert "hold" in r["message"], r
        assert spin_until(lambda: len(commands) >= 2, 5) and commands[1].points == [], "no hold sent"
        spin_until(lambda: False, 0.5)

        # 4. a safe plan is sent to the controller once and the arm's joint states measured
        pub_traj.publish(_multidof(LINE))
        assert spin_until(lambda: len(reports) >= 4, 90), "no report"
        r = reports[-1]
        assert r["refused"] is False and r["interface"] == "joint_trajectory_controller", r
        assert r["success"] is True, r.get("reasons")
        assert len(commands) == 3 and commands[2].joint_names == cfg.joint_names
        assert played == [], "the bridge does not play the rehearsal as if it were the arm"
        # the same tracking figures as the in-process arm (its rehearsal, and a fresh run here)
        local = plan_and_execute(LINE, base_pose=(BASE[:3], 0.0))
        arm_rms, arm_max = r["arm"]["tracking_rms_m"], r["arm"]["tracking_max_m"]
        assert r["arm"]["limit_violations"] == 0
        for ref in (r["rehearsal"]["tracking_rms_m"], local.tracking_rms_m):
            assert abs(arm_rms - ref) <= 0.25 * ref + 2e-6, (arm_rms, ref)
        assert abs(arm_max - local.tracking_max_m) <= 0.25 * local.tracking_max_m + 5e-6
        print(f"bridge: tracking RMS {arm_rms * 1e3:.4f} / max {arm_max * 1e3:.4f} mm; in-process: "
              f"{local.tracking_rms_m * 1e3:.4f} / {local.tracking_max_m * 1e3:.4f} mm")

    finally:
        rclpy.try_shutdown(context=ctx)
