"""The arm executes a Design inside its task scene (hot_core.execution.task_scene): the
task's own milestones judge what the RM75-B, not the ideal drive, did."""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hot_core.execution.task_scene import drive_coordinates, execute_in_task
from hot_core.cli import main
from hot_core.tasks import reference_design
from hot_core.evaluate import replay
from hot_core.tasks import load_task

STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())


def stored_design(task):
    """The reference tool with its optimized action (no trajectory: execute_in_task replays it)."""
    d = reference_design(task)
    d.action = {"values": STORED[task]["values"]}
    return d


def still_design(task):
    """The reference tool held at its start pose for the task's horizon."""
    d = reference_design(task)
    knots = int(load_task(task).config()["action"]["knots"])
    _, tr, sim, _ = replay(task, d, np.zeros((knots, 4)))
    path = sim.handle_path(tr, 0, 5)
    n = len(path["t"])
    d.trajectory = {"t": path["t"], "position": [path["position"][0]] * n,
                    "quaternion": [path["quaternion"][0]] * n}
    return d


def colliding_design():
    """The TorqueBolt reference tool held 1 cm above the table: the arm's wrist must go
    through the table to hold it there, from any base placement."""
    task = "torque_bolt"
    d = reference_design(task)
    cfg = load_task(task).config()
    gz, x0, q0 = float(cfg["scene"]["ground_z"]), cfg["mount"]["root_pos"], cfg["mount"]["handle_quat"]
    n = 20
    d.trajectory = {"t": np.linspace(0.0, 1.0, n).tolist(), "position": [[x0[0], x0[1], gz + 0.01]] * n,
                    "quaternion": [q0] * n}
    return d


def test_a_plan_that_runs_the_arm_into_the_table_is_refused_before_it_moves():
    r = execute_in_task("torque_bolt", colliding_design())
    assert r["refused"] is True and r["success"] is False
    assert r["reason"] == "collision" and "scene/ground" in r["message"], r
    # every base placement was tried and found to collide
    r2 = execute_in_task("torque_bolt", colliding_design(), base_pose=([-0.2, 0.0, -0.1], 0.0))
    assert r2["refused"] is True and r2["reason"] in ("collision", "unreachable"), r2


@pytest.fixture(scope="module")
def torque():
    return execute_in_task("torque_bolt", stored_design("torque_bolt"), keep=True)


def test_torque_reference_succeeds_under_arm_execution(torque):
    r = torque
    assert r["refused"] is False
    assert r["ideal"]["success"] is True and r["ideal"]["source"] == "replay"
    assert r["success"] is True, r["reasons"]
    assert r["task_success"] is True and r["milestones"] == r["milestones_total"] == 3
    assert r["tracking_rms_m"] <= 0.002 and r["limit_violations"] == 0
    assert r["arm_scene_clearance"]["overlap_samples"] == 0
    # the plan was checked against the scene and against the tool before it ran
    for key in ("scene", "tool"):
        assert r["clearance"][key]["pairs_checked"] > 0 and r["clearance"][key]["min_distance_m"] > 0
    assert r["under_arm"]["peak_contact_force_n"] > 0
    # the arm executes at the step a stage-1 success is certified at (task_scene.timestep)
    assert r["timestep_s"] == load_task("torque_bolt").config()["sim"]["certify_timesteps"][0] == 0.001
    # TorqueBolt's drive envelope is the arm's: the arm follows the design at its own timing
    # (it was 3.4-4.2x slower before the envelope and the timing fix); the milestones are
    # checked at the executed knot times
    assert r["time_stretch"] < 1.1
    t = np.asarray(r["outcome"]["knot_times_executed_s"])
    assert np.all(np.diff(t) > 0) and abs(t[-1] - (r["duration_s"] - r["stop_duration_s"])) < 0.01
    json.dumps({k: v for k, v in r.items() if k not in ("report", "observer")})


def test_the_torque_tool_meets_the_bolt_no_harder_than_in_stage_1(torque):
    """The tool meets the bolt through the wrist's compliance, no harder than in stage 1 (at most 1.5x its peak)."""
    assert 0 < torque["under_arm"]["peak_contact_force_n"] <= 1.5 * torque["stage1"]["peak_contact_force_n"]


def test_the_net_contact_force_is_what_the_scene_pushes_the_tool_with():
    """tool_contact_forces' net force is the tool body's external force (MuJoCo's own
    cfrc_ext after mj_rnePostConstraint), in stage 1's model along the stored action;
    the normal sum also counts the jaw's squeeze on the bolt head, so it reads more."""
    from hot_core.execution.task_scene import tool_contact_forces
    task = "torque_bolt"
    _, tr, sim, _ = replay(task, reference_design(task), np.asarray(STORED[task]["values"]))
    m, d = sim.m, mujoco.MjData(sim.m)
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
    squeezed = 0
    for k in range(0, tr.qpos.shape[1], 25):
        d.qpos[:], d.qvel[:], d.ctrl[:] = tr.qpos[0, k], tr.qvel[0, k], tr.ctrl[0, k]
        mujoco.mj_forward(m, d)
        mujoco.mj_rnePostConstraint(m, d)
        net, normal = tool_contact_forces(m, d, tool)
        assert net == pytest.approx(np.linalg.norm(d.cfrc_ext[tool][3:]), abs=1e-9)
        squeezed += normal > 1.5 * net + 1.0
    assert squeezed > 10       # the turn: the two prongs press the head from opposite sides


def test_the_peak_force_is_also_reported_over_the_designs_own_path(torque):
    """After the path the arm brakes what still moves and settles; stage 1 stops at its
    horizon. The in-path peak leaves that out, and it can only be the smaller one."""
    ua = torque["under_arm"]
    assert 0 < ua["peak_contact_force_in_path_n"] <= ua["peak_contact_force_n"] <= ua["peak_contact_force_step_n"]
    assert torque["force_ratio_in_path"] == pytest.approx(
        ua["peak_contact_force_in_path_n"] / torque["stage1"]["peak_contact_force_n"])
    path_end = torque["duration_s"] - torque["stop_duration_s"]
    if ua["peak_contact_force_t_s"] + ua["force_window_s"] / 2 <= path_end:
        assert ua["peak_contact_force_in_path_n"] == ua["peak_contact_force_n"]
    # the figures are the observer's per-step series, averaged over the configured window
    ob = torque["observer"]
    w = int(round(ua["force_window_s"] / torque["timestep_s"]))
    assert w > 1
    assert ua["peak_contact_force_n"] == pytest.approx(np.convolve(ob.force, np.ones(w) / w, "valid").max())
    assert ua["peak_contact_force_step_n"] == max(ob.force)
    assert ua["peak_normal_force_sum_n"] == max(ob.normal_force)


def test_a_one_step_contact_dropout_does_not_make_a_peak():
    """A soft contact that lets go for one step comes back at twice its force the next, the
    impulse unchanged: the single-step peak doubles, the 10 ms window (5 steps) reads at most
    one step's excess spread over it."""
    from hot_core.execution.task_scene import force_figures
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


@pytest.mark.parametrize("task", ["sweep_balls", "scoop_balls", "hammer_extract_nail"])
def test_every_reference_tool_keeps_success_under_arm_execution(task):
    """Each task's reference tool with its stored action keeps its success under the arm,
    tracked within 2 mm RMS, within the joint limits and clear of the scene (TorqueBolt: the
    fixture above)."""
    r = execute_in_task(task, stored_design(task))
    assert r["refused"] is False
    assert r["ideal"]["success"] is True
    assert r["success"] is True, (r["reasons"], r["outcome"]["details"])
    assert r["milestones"] == r["milestones_total"]
    assert r["tracking_rms_m"] <= 0.002 and r["tracking_max_m"] <= 0.005
    assert r["limit_violations"] == 0
    assert r["arm_scene_clearance"]["overlap_samples"] == 0


@pytest.mark.parametrize("task,stretch", [("sweep_balls", 2.0), ("scoop_balls", 1.5)])
def test_an_enveloped_task_is_designed_within_reach_of_the_arms_timing(task, stretch):
    """The drive envelopes of SweepBalls and ScoopBalls (action.envelope in their YAML): the
    arm follows the designed motion at close to the design's own timing, not several times
    slower (ScoopBalls without one: 1.6-2x, and 3.4x in its lift)."""
    r = execute_in_task(task, stored_design(task))
    assert r["time_stretch"] < stretch


def test_the_bolt_is_turned_by_the_arm_held_tool_in_one_model(torque):
    obs = torque["observer"]
    m = obs.model
    # the arm's 7 servos and its compliant wrist's 4 are the only actuators: the sim's tool drive is gone
    assert m.nu == 11
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "tool_rot") < 0
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "arm/joint7") >= 0
    # the wrist has the task drive's compliance (config/tasks/torque_bolt.yaml drive): the hinge
    # as a MuJoCo position servo, the slides as motors whose servo (kp, kv, force limit) runs in
    # the drive's frame (arm.wrist_limits: task_frame; hot_core.arm.execute._wrist_servo)
    from hot_core.arm.model import WRIST_SERVO_NUMERIC
    drive = load_task("torque_bolt").config()["drive"]
    hinge = m.actuator("arm/wrist_rot")
    assert np.isclose(hinge.gainprm[0], drive["hinge"]["kp"]) and np.isclose(-hinge.biasprm[2], drive["hinge"]["kv"])
    assert np.isclose(hinge.forcerange[1], drive["hinge"]["force_limit"])
    servo = m.numeric(WRIST_SERVO_NUMERIC).data
    assert np.allclose(servo[:3], [drive["slide"][k] for k in ("kp", "kv", "force_limit")])
    # the hinge's armature is the drive's; the slides' is the unit's moving mass, a body that
    # moves with the tool (as armature it would push the tool whenever the arm accelerates)
    from hot_core.arm.model import WRIST_MASS_BODY
    assert np.isclose(m.dof_armature[m.jnt_dofadr[m.joint("arm/wrist_rot").id]], drive["hinge"]["armature"])
    assert m.dof_armature[m.jnt_dofadr[m.joint("arm/wrist_x").id]] == 0.0
    unit = m.body(WRIST_MASS_BODY)
    assert np.isclose(unit.mass[0], drive["slide"]["armature"]) and unit.parentid[0] == m.body("arm/tool").id
    j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "scene/bolt")
    assert j >= 0
    # the contact physics of the sim: the heads carry the task's friction and solref
    head = m.geom("arm/tool/head0")
    cfg = load_task("torque_bolt").config()["sim"]
    assert np.allclose(head.friction, cfg["tool_friction"])
    assert np.allclose(head.solref, cfg["contact_solref"])
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    # read straight from the recorded combined-model state, not through the task
    k = obs.q_dst.index(obs.tk.b.scene_qpos["bolt"])
    bolt = np.asarray(obs.qpos)[:, k]
    assert np.degrees(bolt[-1]) >= load_task("torque_bolt").config()["thresholds"]["turn_angle_deg"]


def test_a_tool_that_stays_put_reaches_no_milestone():
    r = execute_in_task("sweep_balls", still_design("sweep_balls"))
    assert r["refused"] is False and r["execution_ok"] is True
    assert r["success"] is False and r["task_success"] is False
    assert r["milestones"] == 0


def test_water_holds_the_balls_up_in_the_combined_model():
    r = execute_in_task("scoop_balls", still_design("scoop_balls"), keep=True)
    tr, _, _ = r["observer"].trace()
    b = r["observer"].tk.b
    z0 = load_task("scoop_balls").config()["scene"]["bodies"][0]["pos"][2]
    for ball in ("ball3", "ball4"):
        z = tr.qpos[0, :, b.scene_qpos[ball] + 2]
        # without buoyancy a ball would sink 6 mm to the pool's floor within the run
        assert np.abs(z - z0).max() < 5e-4
    assert r["milestones"] == 0


def replayed_handle(task):
    """(Trace, Task, handle positions (N, 3), quaternions (N, 4)) of the stored action's replay."""
    _, tr, sim, tk = replay(task, reference_design(task), STORED[task]["values"])
    b = tk.b
    return (tr, tk, tr.sensor[0, :, b.handle_pos_sensor:b.handle_pos_sensor + 3],
            tr.sensor[0, :, b.handle_quat_sensor:b.handle_quat_sensor + 4])


def test_drive_coordinates_invert_the_sim_drive_exactly():
    tr, tk, p, q = replayed_handle("torque_bolt")
    b = tk.b
    dc = drive_coordinates(b.model, p, q)
    # sensors are computed at the start of a step: row k + 1 is the state after step k
    ref = tr.qpos[0][:-1][:, b.tool_qpos]
    assert np.abs(ref[:, 3]).max() > 2.0          # a real roll of the tool is in there
    assert np.abs(dc[1:] - ref).max() < 1e-9


def test_drive_rot_is_the_same_for_a_pose_reached_a_full_joint_turn_away():
    """q and -q are one orientation (the arm's joint 7 can sit a full turn away): the
    recovered rot must not jump by 360 deg, which would fail ScoopBalls' approach angle."""
    _, tk, p, q = replayed_handle("scoop_balls")
    a = drive_coordinates(tk.b.model, p, q)
    flipped = drive_coordinates(tk.b.model, p, -q)
    assert np.abs(a[:, 3]).max() > 0.1
    assert np.allclose(a, flipped, atol=1e-9)


def test_cli_task_scene(tmp_path, capsys):
    path = tmp_path / "still.json"
    still_design("torque_bolt").to_json(path)
    assert main(["execute", str(path), "--task-scene", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    for k in ("success", "milestones", "milestones_total", "tracking_rms_m", "limit_violations",
              "plan_seconds", "duration_s"):
        assert k in out
    # the reference mount holds the jaw at the pre-engage point: 'align' holds at rest, nothing more
    assert out["success"] is False and out["milestones"] == 1 and out["task"] == "torque_bolt"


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
        pub.publish(String(data=colliding_design().to_json(indent=None)))
        end = time.monotonic() + 90
        while time.monotonic() < end and not reports:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stdout.read()
        assert reports and reports[-1]["refused"] is True and reports[-1]["reason"] == "collision", reports
        reports.clear()
        # the node reads a Design's trajectory: give it the one the ideal drive produced
        d = stored_design("torque_bolt")
        _, tr, sim, _ = replay("torque_bolt", d, d.action["values"])
        d.trajectory = sim.handle_path(tr, 0, 5)
        pub.publish(String(data=d.to_json(indent=None)))
        end = time.monotonic() + 90
        while time.monotonic() < end and not reports:
            ex.spin_once(timeout_sec=0.05)
            assert proc.poll() is None, proc.stdout.read()
        assert reports, "no execution report"
        r = reports[-1]
        assert r["refused"] is False and r["task"] == "torque_bolt"
        assert r["success"] is True and r["task_success"] is True, r.get("reasons")
        assert r["milestones"] == r["milestones_total"] == 3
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
    from hot_core.execution.task_scene import setpoint_series, task_wrist
    task = "torque_bolt"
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


def test_the_wrist_never_pushes_harder_than_the_arm_holds():
    """A drive pushing with 40 N per slide: the wrist on the RM75-B takes the drive's
    stiffness but at most compliant_wrist.force_limit_max (what its 10 N m wrist joints hold),
    and a drive below the cap (Hammer's 1 N m hinge) keeps its own limit."""
    import copy
    from hot_core.arm.config import load_arm_config
    from hot_core.arm.model import Wrist
    from hot_core.errors import ConfigError
    from hot_core.execution.task_scene import task_wrist
    cfg = load_arm_config()
    cap = cfg.raw["compliant_wrist"]["force_limit_max"]
    task_cfg = copy.deepcopy(load_task("hammer_extract_nail").config())
    task_cfg["drive"]["slide"]["force_limit"] = 40.0
    knots = int(task_cfg["action"]["knots"])
    _, _, sim, _ = replay("hammer_extract_nail", reference_design("hammer_extract_nail"), np.zeros((knots, 4)))
    wrist = task_wrist(cfg, sim.m, task_cfg)
    drive = task_cfg["drive"]
    assert drive["slide"]["force_limit"] > cap["slide"] and drive["hinge"]["force_limit"] < cap["hinge"]
    assert wrist.slide["force_limit"] == cap["slide"] and wrist.hinge["force_limit"] == drive["hinge"]["force_limit"]
    assert wrist.slide["kp"] == drive["slide"]["kp"]        # the drive's stiffness kept
    broken = copy.copy(cfg)
    broken.raw = copy.deepcopy(cfg.raw)
    del broken.raw["compliant_wrist"]["force_limit_max"]
    with pytest.raises(ConfigError, match="compliant_wrist.force_limit_max"):
        Wrist.from_config(broken, drive=drive)


@pytest.mark.parametrize("task", ["torque_bolt", "sweep_balls", "hammer_extract_nail"])
def test_stage_1_pushes_no_harder_than_the_arm_wrist(task):
    """Where stage 1's drive pushed harder than the wrist can, the arm met the scene with less
    than stage 1 had and lost successes (SweepBalls at 40 N: 3 of 29 on seeds 0-31; at 25 N none);
    these tasks' drives stay within the wrist's cap, so the wrist exerts exactly the drive's force."""
    from hot_core.arm.config import load_arm_config
    cap = load_arm_config().raw["compliant_wrist"]["force_limit_max"]
    drive = load_task(task).config()["drive"]
    assert drive["slide"]["force_limit"] <= cap["slide"] and drive["hinge"]["force_limit"] <= cap["hinge"]


def test_the_execution_step_is_the_certification_step_unless_configured_otherwise():
    import copy
    from hot_core.arm.config import load_arm_config
    from hot_core.errors import ConfigError
    from hot_core.execution.task_scene import execution_timestep
    cfg = load_arm_config()
    task_cfg = load_task("torque_bolt").config()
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
