"""The arm executes a Design inside its task scene (hot_core.execution.task_scene): the
task's own milestones judge what the RM75-B, not the ideal drive, did. The machinery on one task
from the task path (tests/task_path.py any_simulated_task); each task's own execution (its
stored success kept, its forces and timing under the arm): tests/tasks/test_NAME.py."""
import json

import numpy as np
import pytest

from hot_core.execution.task_scene import execute_in_task
from hot_core.tasks import reference_design
from hot_core.evaluate import replay
from hot_core.tasks import load_task
from task_path import any_simulated_task, colliding_design, stored_design

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path


def test_a_plan_that_runs_the_arm_into_the_table_is_refused_before_it_moves():
    r = execute_in_task(TASK, colliding_design(TASK))
    assert r["refused"] is True and r["success"] is False
    assert r["reason"] == "collision" and "scene/ground" in r["message"], r
    # every base placement was tried and found to collide
    r2 = execute_in_task(TASK, colliding_design(TASK), base_pose=([-0.2, 0.0, -0.1], 0.0))
    assert r2["refused"] is True and r2["reason"] in ("collision", "unreachable"), r2


def test_a_one_step_contact_dropout_does_not_make_a_peak():
    """A soft contact that lets go for one step comes back at twice its force the next, the
    impulse unchanged: the single-step peak doubles, the 10 ms window (5 steps) reads at most
    one step's excess spread over it."""
    from hot_core.execution.figures import force_figures
    steady = np.full(200, 22.0)
    chatter = steady.copy()
    chatter[100], chatter[101] = 0.0, 44.0
    a, b = force_figures(steady, steady, 0.002, 0.01), force_figures(chatter, chatter, 0.002, 0.01)
    assert a["peak_contact_force_n"] == pytest.approx(22.0) and b["peak_contact_force_n"] == pytest.approx(22.0 + 22.0 / 5)
    assert b["peak_contact_force_step_n"] == 44.0 and b["peak_normal_force_sum_n"] == 44.0
    # a real rise lasting longer than the window is read in full
    rise = steady.copy()
    rise[50:70] = 60.0
    f = force_figures(rise, rise, 0.002, 0.01, until_step=60)
    assert f["peak_contact_force_n"] == pytest.approx(60.0) and f["peak_contact_force_t_s"] == pytest.approx(0.105)
    assert f["peak_contact_force_in_path_n"] == pytest.approx(60.0)
    assert force_figures(rise, rise, 0.002, 0.01, until_step=40)["peak_contact_force_in_path_n"] == pytest.approx(22.0)














def test_executor_node_reports_the_task_under_arm_execution():
    """The executor node with task_scene:=true, over real DDS (a separate process)."""
    import subprocess
    import sys
    import time

    from processes import ROOT, domain_id, ros_env, stop

    rclpy = pytest.importorskip("rclpy")
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from trajectory_msgs.msg import JointTrajectory

    domain = domain_id(71)
    # these Designs are not verified (no arm verdict): previewed on the simulated arm
    proc = subprocess.Popen([sys.executable, "-m", "hot_ros.executor", "--ros-args", "-p", "realtime_factor:=0.0",
                             "-p", "task_scene:=true", "-p", "preview_unverified:=true"], cwd=ROOT,
                            env=ros_env(domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        peer = rclpy.create_node("hot_arm_task_test_peer", context=ctx)
        reports, plans, joints = [], [], []
        peer.create_subscription(String, "hot/arm/report", lambda m: reports.append(json.loads(m.data)), latched)
        peer.create_subscription(JointTrajectory, "hot/arm/plan", plans.append, latched)
        peer.create_subscription(JointState, "hot/arm/joint_states", joints.append, 100)
        pub = peer.create_publisher(String, "hot/design", latched)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(peer)
        # a plan known to run the arm into the table: refused, nothing reaches the (simulated) arm
        pub.publish(String(data=colliding_design(TASK).to_json(indent=None)))
        end = time.monotonic() + 90
        while time.monotonic() < end and not reports:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stdout.read()
        assert reports and reports[-1]["refused"] is True and reports[-1]["reason"] == "collision", reports
        reports.clear()
        # the node reads a Design's trajectory: give it the one the ideal drive produced
        d = stored_design(TASK)
        _, tr, sim, _ = replay(TASK, d, d.action["values"])
        d.trajectory = sim.handle_path(tr, 0, 5)
        pub.publish(String(data=d.to_json(indent=None)))
        end = time.monotonic() + 90
        while time.monotonic() < end and not reports:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stdout.read()
        assert reports, "no execution report"
        r = reports[-1]
        assert r["refused"] is False and r["task"] == TASK
        assert r["success"] is True and r["task_success"] is True, r.get("reasons")
        assert r["milestones"] == r["milestones_total"] == len(load_task(TASK).milestones)
        assert r["tracking_rms_m"] <= 0.002 and r["limit_violations"] == 0
        end = time.monotonic() + 10
        while time.monotonic() < end and not (plans and joints):
            ex.spin_once(timeout_sec=0.05)
        # the listeners hear a plan that passed: exactly one plan, the good one's
        assert len(plans) == 1 and len(joints) > 0, (len(plans), len(joints))
    finally:
        rclpy.try_shutdown(context=ctx)
        stop(proc)


def test_the_wrist_moved_along_the_filtered_set_points_exerts_the_drives_force():
    """setpoint_series: a relative spring-damper (the wrist) whose base follows w, with
    w + (kv/kp) w' = s, pushes the tool with kp (s - x) - kv x', the sim drive's force."""
    from hot_core.arm.config import load_arm_config
    from hot_core.execution.wrist import setpoint_series, task_wrist
    task = TASK
    d = stored_design(task)
    _, tr, sim, tk = replay(task, d, d.action["values"])
    wrist = task_wrist(load_arm_config(), sim.m, load_task(task).config())
    s, w = setpoint_series(tr, wrist, sim.dt, True)
    x = np.vstack([s[:1], tr.qpos[0][:, tk.b.tool_qpos]])
    dt = sim.dt
    kp = np.array([wrist.slide["kp"]] * 3 + [wrist.hinge["kp"]])
    kv = np.array([wrist.slide["kv"]] * 3 + [wrist.hinge["kv"]])
    xd, wd = np.gradient(x, dt, axis=0), np.gradient(w, dt, axis=0)
    wrist_force = kp * (w - x) + kv * (wd - xd)
    drive_force = kp * (s - x) - kv * xd
    scale = np.abs(drive_force).max(axis=0) + 1e-9
    assert np.abs(drive_force).max() > 1.0          # the drive did push
    # equal up to the discretization of the filter (one step of the set-points)
    assert np.all(np.median(np.abs(wrist_force - drive_force), axis=0) / scale < 0.02)
    # the force-preload variant: kp (w - x) is the drive's force, clipped at its limit
    _, wf = setpoint_series(tr, wrist, dt, False, tk.b.tool_qpos, force=True, tool_qvel=tk.b.tool_qvel)
    lim = np.array([wrist.slide["force_limit"]] * 3 + [wrist.hinge["force_limit"]])
    v = np.vstack([np.zeros((1, 4)), tr.qvel[0][:, tk.b.tool_qvel]])
    assert np.allclose(kp * (wf - x), np.clip(kp * (s - x) - kv * v, -lim, lim))




def test_the_execution_step_is_the_certification_step_unless_configured_otherwise():
    import copy
    from hot_core.arm.config import load_arm_config
    from hot_core.errors import ConfigError
    from hot_core.execution.wrist import execution_timestep
    cfg = load_arm_config()
    task_cfg = load_task(TASK).config()
    assert execution_timestep(cfg, task_cfg) == task_cfg["sim"]["certify_timesteps"][0]
    other = copy.copy(cfg)
    other.raw = copy.deepcopy(cfg.raw)
    other.raw["task_scene"]["timestep"] = "sim"
    assert execution_timestep(other, task_cfg) == task_cfg["sim"]["timestep"]
    other.raw["task_scene"]["timestep"] = 0.0005
    assert execution_timestep(other, task_cfg) == 0.0005
    for bad in ("fine", 0.0, 0.01, True):
        other.raw["task_scene"]["timestep"] = bad
        with pytest.raises(ConfigError, match="task_scene.timestep"):
            execution_timestep(other, task_cfg)


def test_the_wrist_never_pushes_harder_than_the_arm_holds():
    """A drive that pushes harder than the RM75-B's wrist holds (compliant_wrist.force_limit_max,
    what its 10 N m wrist joints hold) gets the drive's stiffness on the arm but at most the cap,
    and a drive below the cap keeps its own limit."""
    import copy
    from hot_core.arm.config import load_arm_config
    from hot_core.arm.model import Wrist
    from hot_core.errors import ConfigError
    from hot_core.execution.wrist import task_wrist
    name = any_simulated_task()
    cfg = load_arm_config()
    cap = cfg.raw["compliant_wrist"]["force_limit_max"]
    task_cfg = load_task(name).config()
    task_cfg["drive"]["slide"]["force_limit"] = cap["slide"] + 15.0
    task_cfg["drive"]["hinge"]["force_limit"] = 0.5 * cap["hinge"]
    _, _, sim, _ = replay(name, reference_design(name), np.zeros((int(task_cfg["action"]["knots"]), 4)))
    wrist = task_wrist(cfg, sim.m, task_cfg)
    drive = task_cfg["drive"]
    assert wrist.slide["force_limit"] == cap["slide"] and wrist.hinge["force_limit"] == drive["hinge"]["force_limit"]
    assert wrist.slide["kp"] == drive["slide"]["kp"]        # the drive's stiffness kept
    broken = copy.copy(cfg)
    broken.raw = copy.deepcopy(cfg.raw)
    del broken.raw["compliant_wrist"]["force_limit_max"]
    with pytest.raises(ConfigError, match="compliant_wrist.force_limit_max"):
        Wrist.from_config(broken, drive=drive)
