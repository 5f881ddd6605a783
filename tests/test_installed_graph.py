"""The ROS 2 graph as a user runs it: `colcon build` of a copy of the package, the install
space sourced (install/setup.bash), and the *installed* lib/hot_ros/designer, executor and
hot (echo) run as separate processes over real DDS, from a directory with no config/ in
sight. The designer publishes a task's reference tool with its stage-1 trajectory (a
real MuJoCo evaluation), the executor plans and executes it on the RM75-B in the task
scene; this test is an independent rclpy subscriber that checks every topic's contents,
then stops the processes with SIGINT (exit 0, no traceback)."""
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import ROOT, domain_id, ros_env
from task_path import any_simulated_task

from hot_core.tasks import load_task

# a task from the task path (tests/task_path.py: the cheapest; HOT_TASK_PATH reaches the installed nodes)
TASK = any_simulated_task()

REPO = Path(__file__).resolve().parents[1]
# 20: differs from the other tests' bases (26, 36, 67, 71, 84) by no difference between two
# checkouts' HOT_TEST_DOMAIN_OFFSETs (0, 11-14), so no other checkout's test shares its domain
DOMAIN = domain_id(20)

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from hot_core.commands.echo import status_dict  # noqa: E402

LATCHED = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope="module")
def install(tmp_path_factory):
    """A colcon install space built from a copy of the package alone (no venv, no build outputs)."""
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.exists():
        pytest.skip("colcon is missing from the venv (requirements.txt installs colcon-common-extensions)")
    ws = tmp_path_factory.mktemp("ws")
    shutil.copytree(REPO, ws / "src" / "hot_ros", ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "install", "log", "__pycache__", "*.egg-info", "demo_out", "runs"))
    env = {**os.environ, "PATH": f"{colcon.parent}:{os.environ.get('PATH', '')}"}
    out = subprocess.run([str(colcon), "build", "--base-paths", "src"], cwd=ws, env=env, capture_output=True,
                         text=True, timeout=280)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return ws / "install"


def _sourced(install: Path, cmd: list) -> list:
    """bash -c 'source install/setup.bash && exec CMD' (what a user types, in one process)."""
    return ["bash", "-c", f"source {shlex.quote(str(install / 'setup.bash'))} && exec {shlex.join(map(str, cmd))}"]


def _env():
    env = ros_env(DOMAIN)
    env.pop("PYTHONPATH", None)   # the installed package, not this checkout
    return env


@pytest.mark.timeout(300)
def test_colcon_build_installs_lib_hot_ros_executables(install):
    lib = install / "hot_ros" / "lib" / "hot_ros"
    for exe in ("designer", "executor", "hot"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), sorted(p.name for p in lib.glob("*"))
    share = install / "hot_ros" / "share"
    assert (share / "hot_ros" / "package.xml").is_file()
    assert (share / "ament_index" / "resource_index" / "packages" / "hot_ros").is_file()
    for product in sorted((ROOT / "config" / "tasks").glob("*.yaml")):     # every task of the product
        assert (share / "hot_ros" / "config" / "tasks" / product.name).is_file(), product.name
    # the installed hot_core is the one imported, and it finds the installed config/
    probe = subprocess.run(_sourced(install, [sys.executable, "-c", "import hot_core; print(hot_core.__file__); "
                                              "print(hot_core.config_dir())"]),
                           cwd=install.parent, env=_env(), capture_output=True, text=True, timeout=60)
    assert probe.returncode == 0, probe.stderr
    module, config = probe.stdout.split()
    assert module.startswith(str(install)) and config == str(share / "hot_ros" / "config"), probe.stdout


@pytest.mark.timeout(300)
def test_installed_designer_and_executor_over_dds(install):
    lib = install / "hot_ros" / "lib" / "hot_ros"
    params = install / "hot_ros" / "share" / "hot_ros" / "config" / "designer_params.yaml"
    cwd = install.parent   # no config/ here: the nodes must find the installed one
    procs = {
        "executor": [lib / "executor", "--ros-args", "-p", "realtime_factor:=0.0"],
        "designer": [lib / "designer", "--ros-args", "--params-file", params, "-p", "reference:=true",
                     "-p", f"task:={TASK}"],
        "echo": [lib / "hot", "echo", "--timeout", "200"],
    }
    procs = {k: subprocess.Popen(_sourced(install, v), cwd=cwd, env=_env(), stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True) for k, v in procs.items()}
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    try:
        peer = rclpy.create_node("hot_installed_graph_peer", context=ctx)
        got = {k: [] for k in ("progress", "design", "traj", "path", "markers", "plan", "report", "status")}
        sub = peer.create_subscription
        sub(DiagnosticStatus, "hot/progress", lambda m: got["progress"].append(status_dict(m)), LATCHED)
        sub(String, "hot/design", lambda m: got["design"].append(json.loads(m.data)), LATCHED)
        sub(MultiDOFJointTrajectory, "hot/trajectory", got["traj"].append, LATCHED)
        sub(PathMsg, "hot/path", got["path"].append, LATCHED)
        sub(MarkerArray, "hot/design_markers", got["markers"].append, LATCHED)
        sub(JointTrajectory, "hot/arm/plan", got["plan"].append, LATCHED)
        sub(String, "hot/arm/report", lambda m: got["report"].append(json.loads(m.data)), LATCHED)
        sub(DiagnosticArray, "hot/arm/status", got["status"].append, LATCHED)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(peer)
        end = time.monotonic() + 240
        # every latched topic the assertions below read, not just the last ones published
        def design_status():
            """The hot/arm/status of the Design's execution report, once both arrived."""
            seqs = {str(x["sequence"]) for x in got["report"] if x.get("source") == "design"}
            return next((a for a in reversed(got["status"]) for kv in a.status[0].values
                         if kv.key == "sequence" and kv.value in seqs), None)

        while time.monotonic() < end and not (design_status() is not None and got["path"] and got["markers"]
                                              and got["traj"] and got["design"] and got["plan"]
                                              and any(p.get("status") == "finished" for p in got["progress"])):
            ex.spin_once(timeout_sec=0.1)
            for name in ("executor", "designer"):
                assert procs[name].poll() is None, f"{name} exited: {procs[name].communicate()}"

        # progress: the reference tool's stage 1, finished, all milestones, by name
        final = [p for p in got["progress"] if p.get("status") == "finished"]
        assert final, f"no finished progress; got {got['progress'][-1:]}"
        f = final[-1]
        names = load_task(TASK).milestones
        assert f["task"] == TASK and f["phase"] == "reference" and f["success"] is True
        assert f["milestones"] == f["milestones_total"] == len(names)
        assert f["milestones_reached"] == names and f"({', '.join(names)})" in f["message"]
        # the design names its schema and carries a successful stage-1 evaluation, certified and
        # verified by the arm in its task scene: what the executor acts on by default
        design = got["design"][-1]
        assert design["schema"] == "hot.design" and design["version"] == 1 and design["evaluation"]["success"] is True
        assert design["evaluation"]["certified"] is True and design["evaluation"]["arm"]["success"] is True
        traj = design["trajectory"]
        mdof, path = got["traj"][-1], got["path"][-1]
        assert mdof.header.frame_id == path.header.frame_id == "world" and mdof.joint_names == ["handle"]
        assert len(mdof.points) == len(path.poses) == len(traj["t"]) > 10
        last = mdof.points[-1]
        assert abs(last.time_from_start.sec + last.time_from_start.nanosec * 1e-9 - traj["t"][-1]) < 1e-6
        assert abs(path.poses[-1].pose.position.x - traj["position"][-1][0]) < 1e-9
        assert all(m.header.frame_id == "world" for m in got["markers"][-1].markers if m.action == m.ADD)
        # the timed joint trajectory: 7 joints, increasing times, a frame on the header
        plan = got["plan"][-1]
        assert plan.header.frame_id == "world" and len(plan.joint_names) == 7 and len(plan.points) > 10
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in plan.points]
        assert all(b > a for a, b in zip(times, times[1:])) and all(len(p.positions) == 7 for p in plan.points)
        # the execution report: the arm did the task in its scene within limits
        r = [x for x in got["report"] if x.get("source") == "design"][-1]
        assert r["schema"] == "hot.execution_report" and r["refused"] is False and r["task"] == TASK
        assert r["verified"] is True, r
        assert r["success"] is True and r["task_success"] is True and r["milestones"] == r["milestones_total"] == len(names), r
        assert r["tracking_rms_m"] <= 0.002 and r["limit_violations"] == 0
        assert abs(times[-1] - r["duration_s"]) < 0.05
        # the status of that execution (the copy on hot/trajectory has its own, a skip)
        arr = design_status()
        assert arr.header.frame_id == "world"
        keys = {kv.key for kv in arr.status[0].values}
        assert {"tracking_rms_m", "duration_s", "plan_seconds", "milestones"} <= keys
    finally:
        rclpy.try_shutdown(context=ctx)
        # hot echo exits by itself once the run reports finished; the nodes stop on SIGINT
        for name in ("designer", "executor"):
            if procs[name].poll() is None:
                procs[name].send_signal(signal.SIGINT)
        outs = {}
        for name, p in procs.items():
            try:
                outs[name] = p.communicate(timeout=40)
            except subprocess.TimeoutExpired:
                p.kill()
                outs[name] = p.communicate()
    for name, p in procs.items():
        assert p.returncode == 0 and "Traceback" not in outs[name][1], f"{name} exited {p.returncode}: {outs[name]}"
    echo_out = outs["echo"][0]
    names = load_task(TASK).milestones
    assert (f"hot designer [reference]: finished after 1 evaluation: best {len(names)}/{len(names)} ({', '.join(names)})"
            in echo_out), echo_out
