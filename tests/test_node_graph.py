"""The ROS 2 node graph over real DDS, as three processes: the designer publishes the
TorqueBolt reference tool with its stage-1 trajectory (a real MuJoCo evaluation), the
executor plans and executes it on the RM75-B and reports success, and `hot echo` (a third
process) receives the progress topic. This test is a fourth participant that reads the
executor's report and the designer's trajectory topics."""
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import domain_id, ros_env, stop

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = domain_id(83)

rclpy = pytest.importorskip("rclpy")
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import MultiDOFJointTrajectory  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

LATCHED = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _env():
    return ros_env(DOMAIN)


def test_designer_executor_and_echo_over_dds(tmp_path):
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    procs = []
    try:
        executor = subprocess.Popen([sys.executable, "-m", "hot_ros.executor", "--ros-args", "-p", "realtime_factor:=0.0"],
                                    cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        procs.append(executor)
        designer = subprocess.Popen([sys.executable, "-m", "hot_ros.designer", "--ros-args", "--params-file",
                                     str(ROOT / "config" / "designer_params.yaml"), "-p", "reference:=true",
                                     "-p", "task:=torque_bolt"],
                                    cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        procs.append(designer)
        echo = subprocess.Popen([sys.executable, "-m", "hot_core.cli", "echo", "--count", "1", "--json", "--timeout", "150"],
                                cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        procs.append(echo)

        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=DOMAIN)
        try:
            peer = rclpy.create_node("hot_graph_test_peer", context=ctx)
            got = {"report": [], "design": [], "traj": [], "path": [], "markers": []}
            peer.create_subscription(String, "hot/arm/report", lambda m: got["report"].append(json.loads(m.data)), LATCHED)
            peer.create_subscription(String, "hot/design", lambda m: got["design"].append(json.loads(m.data)), LATCHED)
            peer.create_subscription(MultiDOFJointTrajectory, "hot/trajectory", got["traj"].append, LATCHED)
            peer.create_subscription(PathMsg, "hot/path", got["path"].append, LATCHED)
            peer.create_subscription(MarkerArray, "hot/design_markers", got["markers"].append, LATCHED)
            ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
            ex.add_node(peer)
            end = time.monotonic() + 200

            def design_report():
                return [r for r in got["report"] if r.get("source") == "design"]

            while time.monotonic() < end and not (design_report() and got["path"] and got["markers"]):
                ex.spin_once(timeout_sec=0.1)
                for p in (executor, designer):
                    assert p.poll() is None, p.stdout.read()
            reports = design_report()
            assert reports, "no execution report for the designer's Design"
            r = reports[0]
            assert r["refused"] is False and r["task"] == "torque_bolt"
            assert r["success"] is True, r
            # the executor judges the Design in its task scene by default: the bolt turned by the arm
            assert r["task_success"] is True and r["milestones"] == r["milestones_total"] == 3, r
            assert r["tracking_rms_m"] <= 0.002 and r["limit_violations"] == 0
            design = got["design"][-1]
            assert design["schema"] == "hot.design" and design["evaluation"]["success"] is True
            traj = design["trajectory"]
            mdof, path = got["traj"][-1], got["path"][-1]
            assert len(mdof.points) == len(path.poses) == len(traj["t"]) > 10
            last = mdof.points[-1]
            assert abs(last.time_from_start.sec + last.time_from_start.nanosec * 1e-9 - traj["t"][-1]) < 1e-6
            assert abs(path.poses[-1].pose.position.x - traj["position"][-1][0]) < 1e-9
            boxes = [m for m in got["markers"][-1].markers if m.ns == "hot_design"]
            assert len(boxes) == 1 + 1 + 3  # DELETEALL, the handle, the wrench's cube and two prongs
            # the Design's function marker sits between the two prongs
            fn = [m for m in got["markers"][-1].markers if m.ns == "hot_design_function"]
            assert len(fn) == 1 and fn[0].header.frame_id == "world"
        finally:
            rclpy.try_shutdown(context=ctx)

        out, err = echo.communicate(timeout=60)
        assert echo.returncode == 0, err
        prog = json.loads(out.strip().splitlines()[-1])
        assert prog["task"] == "torque_bolt" and prog["phase"] == "reference"
        assert prog["milestones"] == 3 and prog["success"] is True and prog["status"] == "finished"
    finally:
        for p in procs:
            stop(p)
