"""TorqueBolt's own physics and rules (config/tasks/torque_bolt.yaml, hot_core/tasks/torque_bolt.py):
the bolt's dry friction and its turn, the wrench's jaw, its engage gate, its geometric oracle,
its stored reference action (tests/test_tasks_reference_actions.json) in stage 1 and under the
arm. The generic tests run on it too (tests/task_path.py); these are the ones that only it has."""
import copy
import dataclasses
import json

import mujoco
import numpy as np
import pytest
import trimesh
from sim_helpers import boxes, push, refused, replayed_handle, tighter, with_body
from task_path import stored_action, stored_design, still_design

import hot_core.execution.task_scene as task_scene
from hot_core.cli import main
from hot_core.design import Design
from hot_core.evaluate import evaluate, replay
from hot_core.execution.task_scene import drive_coordinates, execute_in_task
from hot_core.shape import ToolShape
from hot_core.cage import face_corners
from hot_core.shape.simulate import start_obstacles
from hot_core.shape.validity import check_shape
from hot_core.sim.scene import build_model
from hot_core.space import Space
from hot_core.space.estimate import count_paths_to
from hot_core.tasks import load_task, reference_design
from hot_core.tasks.torque_bolt import geometric_outcome

TASK = "torque_bolt"
SEED = 1       # a reference seed whose engage search stalls without stage 1's restarts (seed 12 did before
               # the task's physics changed on main; seeds 0-23 searched again: 1 is the first)


def test_torque_reference_optimizes_to_success_quickly():
    ev = evaluate("torque_bolt", reference_design("torque_bolt"), optimizer="cma", seed=1)
    assert ev.valid and ev.feasible and ev.success
    assert ev.milestones == ev.milestones_total == 3
    assert ev.core_seconds < 10.0
    assert len(ev.trajectory["t"]) == len(ev.trajectory["position"]) == len(ev.trajectory["quaternion"])
    q = np.asarray(ev.trajectory["quaternion"])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)


def test_turn_without_a_jaw_fails():
    """A single cube on the end cap cannot grip the bolt head: it must not reach 'turn'."""
    from hot_core.geometry import Body, Group, ToolGeometry
    handle = Body("handle", np.zeros(3), np.array([0.0045, 0.04, 0.0045]), np.eye(3), -1, None, False)
    cube = Body("cube", np.array([0.0, -0.0505, 0.0]), np.full(3, 0.0105), np.eye(3), 0, 0, True)
    g = ToolGeometry("roll", (handle, cube), (Group("torque", 1, (1,), np.array([0.0, -0.061, 0.0])),))
    ev = evaluate("torque_bolt", g, optimizer="cma", seed=0, budget_steps=192000)
    assert ev.valid
    assert not ev.success
    assert ev.milestones < 3


def test_a_held_gate_looks_back_over_its_window():
    """optimizer.gate_hold_s: TorqueBolt's engage gate must already hold over the stage's last
    50 ms. The stored action (optimized with it) passes with and without the hold; asked to hold
    over the whole engage stage it fails, because the jaw starts 10 mm off the head."""
    out, tr, sim, tk = replay("torque_bolt", reference_design("torque_bolt"), stored_action(TASK))
    engage = [s.name for s in tk.stages].index("engage")
    assert tk.gate_hold_s == {"engage": 0.05}
    assert tk.stage_gate(engage, tr, 0)[0]
    tk.gate_hold_s = {}
    assert tk.stage_gate(engage, tr, 0)[0]
    st = tk.stages[engage]
    tk.gate_hold_s = {"engage": float(sim.knot_steps[st.k1] - sim.knot_steps[st.k0 - 1]) * sim.dt}
    assert not tk.stage_gate(engage, tr, 0)[0]
    assert tk._hold_shift == 0                  # the look-back leaves the outcome's indexing alone
    assert tk.outcome(tr).success
    # a stage's starting knot indexes the step before the trace (-1; windows add 1 to it)
    assert tk.knot_index(tk.stages[0].k0 - 1, 0) == -1


def test_the_bolt_turns_only_under_torque_and_does_not_coast():
    bolt = next(b for b in load_task("torque_bolt").config()["scene"]["bodies"] if b["name"] == "bolt")
    friction = bolt["joint"]["frictionloss"]
    assert abs(push("torque_bolt", "bolt", torque=0.8 * friction, seconds=0.5)["bolt"]) < 1e-6
    assert push("torque_bolt", "bolt", torque=1.5 * friction, seconds=0.5)["bolt"] > 0.5
    # a spinning bolt left alone stops within a few degrees
    built = build_model(load_task("torque_bolt"), reference_design("torque_bolt").geometry())
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]
    d.qvel[built.scene_qvel["bolt"]] = 5.0        # rad/s
    a = built.scene_qpos["bolt"]
    q0 = float(d.qpos[a])
    for _ in range(250):
        mujoco.mj_step(m, d)
    assert np.degrees(float(d.qpos[a]) - q0) < 3.0


def test_the_turning_bolt_meets_its_full_dry_friction_while_the_tool_turns_it():
    """While the reference jaw turns the bolt (the stored action), the seat's friction is the
    configured frictionloss, not a fraction of it: with 10 noslip iterations the coupled
    jaw-bolt contacts left it under-resolved (median 0.137 of 0.2 N m), so stage 1 met an
    easier bolt than the arm's model did."""
    out, tr, sim, tk = replay(TASK, reference_design(TASK), stored_action(TASK))
    assert out.success
    m, d = sim.m, mujoco.MjData(sim.m)
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "bolt")]
    seat = float(m.dof_frictionloss[dof])
    held = []
    for k in range(0, tr.qpos.shape[1], 5):
        d.qpos[:], d.qvel[:], d.ctrl[:] = tr.qpos[0, k], tr.qvel[0, k], tr.ctrl[0, k]
        mujoco.mj_forward(m, d)
        if abs(d.qvel[dof]) > 0.05:
            rows = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
                    and d.efc_id[i] == dof]
            held.append(abs(d.efc_force[rows[0]]))
    assert len(held) > 20                          # the bolt turned for a while
    assert np.median(held) > 0.98 * seat and max(held) <= seat * (1 + 1e-6)


def test_reference_wrench_key_is_order_free():
    d = reference_design("torque_bolt")
    swapped = json.loads(json.dumps(d.structure))
    swapped["links"][1], swapped["links"][2] = swapped["links"][2], swapped["links"][1]
    swapped["groups"][0]["leaves"] = [2, 3]
    g = load_task("torque_bolt").grammar()
    assert g.structure_key(swapped) == g.structure_key(d.structure)


def test_illegal_structure_is_named():
    d = reference_design("torque_bolt")
    d.structure["links"][2]["parent_dock"] = 1   # both prongs on one dock
    from hot_core.validate import validated_geometry
    with pytest.raises(ValueError, match="link 3"):
        validated_geometry(load_task("torque_bolt"), d)


def test_a_terminal_reached_without_a_path_realizes_its_own_boxes():
    """A searcher's mode twin (hot_core.search.pooled) is a node made from a key, with no root
    path of its own: its structure must still build its boxes (it once came out with no links)."""
    from hot_core.design import Design
    from hot_core.tasks import reference_design
    from hot_core.space import Space
    space = Space.for_task("torque_bolt")
    ref = reference_design("torque_bolt")
    node = space.node_for_structure(ref.structure)
    twin = space.mode_twin(node, "pitch")
    assert twin.parent is None and space.actions_to(twin) == []
    s = space.structure(twin)
    assert s["rotation_mode"] == "pitch"
    assert len(s["links"]) == len(ref.structure["links"])
    assert sum(link["starts_group"] for link in s["links"]) == 1
    built = space.node_for_structure(s)
    assert built.key == twin.key
    Design(task="torque_bolt", structure=s).geometry()


def test_path_multiplicity_of_the_wrench():
    d = reference_design("torque_bolt")
    space = Space.for_task("torque_bolt")
    t = space.node_for_structure(d.structure)
    # The two prongs can be added in either order; nothing else builds this tool.
    assert count_paths_to(space, t.state) == 2


def test_tool_starting_inside_the_bolt_is_infeasible():
    # two cubes in a row on the end cap (legal) reach 4 mm into the bolt head at x = 0.227
    links = [{"asset": "cube", "parent": p, "parent_face": f, "parent_dock": 0, "child_face": 0, "child_dock": 0,
              "facing": 0, "starts_group": p == 0} for p, f in ((0, 5), (1, 4))]
    d = Design(task="torque_bolt", structure={"rotation_mode": "roll", "links": links,
                                              "groups": [{"label": "torque", "root": 1, "leaves": [2]}]})
    ev = evaluate("torque_bolt", d)
    assert ev.valid and not ev.feasible
    assert "initial penetration" in ev.reason
    assert ev.core_seconds < 1.0


def _without_restarts():
    opt = copy.deepcopy(load_task(TASK).config()["optimizer"])
    assert max(opt["cma"]["restarts"]) > 0
    opt["cma"]["restarts"] = 0
    return {"optimizer": opt}


def test_a_stalled_engage_search_starts_again_and_passes():
    """A stalled stage-1 search starts again (optimizer.cma.restarts, for the 15-of-16 bar): started
    again from the stage's first guess with another seed it passes and the action succeeds."""
    again = evaluate(TASK, reference_design(TASK), seed=SEED)
    assert again.success, again.reason
    once = evaluate(TASK, reference_design(TASK), seed=SEED, overrides=_without_restarts())
    assert not once.success
    stages = once.details["stages"]
    assert stages[1]["name"] == "engage" and not stages[1]["passed"]
    assert [s["passed"] for s in again.details["stages"]][:2] == [True, True]


def test_the_arm_model_is_converged_where_the_bolt_friction_is_a_threshold(monkeypatch):
    task = "torque_bolt"
    design = reference_design(task)
    design.action = {"values": stored_action(task)}
    shipped = execute_in_task(task, design)
    build = task_scene.SceneMerge.__call__

    def merged_tighter(self, spec: mujoco.MjSpec) -> None:
        build(self, spec)
        tighter(spec.option)

    monkeypatch.setattr(task_scene.SceneMerge, "__call__", merged_tighter)
    tight = execute_in_task(task, design)
    assert shipped["success"] and tight["success"], (shipped["reasons"], tight["reasons"])
    # the net force converges early; the jaw's squeeze on the head (the normal sum) and
    # where the bolt ends up need the friction solved (at 100 sweeps: 117 against 100 N)
    for key in ("peak_contact_force_n", "peak_normal_force_sum_n"):
        f, ft = shipped["under_arm"][key], tight["under_arm"][key]
        assert abs(ft - f) <= 0.05 * f, (key, f, ft)
    angle = [r["outcome"]["details"]["bolt_angle_deg"] for r in (shipped, tight)]
    assert abs(angle[0] - angle[1]) < 0.5, angle
    # and converged, the arm meets the bolt as hard as stage 1 did (within the 1.5x bar, on the
    # net force; the normal sums count the jaw's squeeze and the collider's contact points, and reach
    # 1.7x on this action: README "What the simulator promised")
    assert shipped["force_ratio"] <= 1.5, shipped["force_ratio"]


@pytest.fixture(scope="module")
def shape_at_start():
    d = reference_design("torque_bolt")
    s = ToolShape(d.geometry())
    return s, *start_obstacles("torque_bolt", s)


def test_start_obstacles_reject_a_tool_that_would_start_in_the_bolt(shape_at_start):
    shape, obstacles, poses = shape_at_start
    assert len(obstacles) >= 3                  # wall, bolt head, bolt rod and the ground
    assert check_shape(shape, obstacles, poses) == []
    R, p = poses[0]
    # the jaws open along world y around the 6 mm bolt head, 3 mm in front of them:
    # 5 mm further along +x the head slides between the jaws, 1 mm off centre (y and z) a jaw hits it
    assert check_shape(shape, obstacles, [(R, p + np.array([0.005, 0.0, 0.0]))]) == []
    hit = check_shape(shape, obstacles, [(R, p + np.array([0.005, 0.001, 0.001]))])
    assert {v.kind for v in hit} == {"scene_penetration"}


# jaws beside the bolt head (centre (0, -0.081035, 0), half 0.003), 0.5 mm clear on each side
JAW_M = (-0.010, -0.085, -0.005, -0.0035, -0.078, 0.005)


JAW_P = (0.0035, -0.085, -0.005, 0.010, -0.078, 0.005)


def test_torque_jaw_slot_is_the_feature():
    c = load_task("torque_bolt").cfg["oracle"]
    assert geometric_outcome(boxes("roll", [JAW_M, JAW_P], [True, True]), c) == (3, 1.0)
    # the right jaws on the wrong axis engage but cannot turn the bolt
    assert geometric_outcome(boxes("pitch", [JAW_M, JAW_P], [True, True]), c) == (2, 0.999)
    # one jaw: engaged, not turning
    assert geometric_outcome(boxes("roll", [JAW_M], [True]), c)[0] == 2
    # the second jaw 3 mm too far out: a slot too wide for the head
    wide = (0.0065, -0.085, -0.005, 0.013, -0.078, 0.005)
    assert geometric_outcome(boxes("roll", [JAW_M, wide], [True, True]), c)[0] == 2
    # jaws that reach through the wall, or into the head, fail at once
    long_jaw = (0.0035, -0.100, -0.005, 0.010, -0.078, 0.005)
    assert geometric_outcome(boxes("roll", [JAW_M, long_jaw], [True, True]), c) == (0, 0.0)
    into = (-0.002, -0.085, -0.005, 0.010, -0.078, 0.005)
    assert geometric_outcome(boxes("roll", [into], [True]), c) == (0, 0.0)
    # far from the bolt: no milestone, progress grows as a box comes closer
    far = geometric_outcome(boxes("roll", [(-0.01, -0.05, -0.01, 0.01, -0.04, 0.01)], [True]), c)
    nearer = geometric_outcome(boxes("roll", [(-0.01, -0.065, -0.01, 0.01, -0.04, 0.01)], [True]), c)
    assert far[0] == nearer[0] == 0 and far[1] < nearer[1]


@pytest.fixture(scope="module")
def torque():
    return execute_in_task("torque_bolt", stored_design(TASK), keep=True)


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
    """The tool meets the bolt through the wrist's compliance, no harder than in stage 1 (the 1.5x bar)."""
    assert 0 < torque["under_arm"]["peak_contact_force_n"] <= 1.5 * torque["stage1"]["peak_contact_force_n"]


def test_the_net_contact_force_is_what_the_scene_pushes_the_tool_with():
    """tool_contact_forces' net force is the tool body's external force (MuJoCo's own
    cfrc_ext after mj_rnePostConstraint), in stage 1's model along the stored action;
    the normal sum also counts the jaw's squeeze on the bolt head, so it reads more."""
    from hot_core.execution.figures import tool_contact_forces
    task = "torque_bolt"
    _, tr, sim, _ = replay(task, reference_design(task), np.asarray(stored_action(task)))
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


def test_drive_coordinates_invert_the_sim_drive_exactly():
    tr, tk, p, q = replayed_handle(TASK, stored_action(TASK))
    b = tk.b
    dc = drive_coordinates(b.model, p, q)
    # sensors are computed at the start of a step: row k + 1 is the state after step k
    ref = tr.qpos[0][:-1][:, b.tool_qpos]
    assert np.abs(ref[:, 3]).max() > 2.0          # a real roll of the tool is in there
    assert np.abs(dc[1:] - ref).max() < 1e-9


def test_cli_task_scene(tmp_path, capsys):
    path = tmp_path / "still.json"
    still_design(TASK).to_json(path)
    assert main(["execute", str(path), "--task-scene", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    for k in ("success", "milestones", "milestones_total", "tracking_rms_m", "limit_violations",
              "plan_seconds", "duration_s"):
        assert k in out
    # the reference mount holds the jaw at the pre-engage point: 'align' holds at rest, nothing more
    assert out["success"] is False and out["milestones"] == 1 and out["task"] == "torque_bolt"


def test_grammar_replay_refuses_an_illegal_dock_and_facing():
    d = copy.deepcopy(reference_design("torque_bolt"))
    d.structure["links"][0]["parent_face"] = 2            # the handle's grip end is blocked
    assert "handle has no free out-dock face 2" in refused("torque_bolt", d)
    d = copy.deepcopy(reference_design("torque_bolt"))
    d.structure["links"][0]["facing"] = 1                 # the cube's centre in-dock allows facing 0 only
    assert "is not a placement the grammar offers" in refused("torque_bolt", d)


def test_floating_overlapping_and_resized_parts_are_refused():
    g = reference_design("torque_bolt").geometry()
    up = np.array([0.0, -0.025, 0.0])
    why = refused("torque_bolt", with_body(g, 1, center=g.bodies[1].center + up))
    assert "body 1 (cube): not welded to its parent body 0 (handle): 25.000 mm apart along y" in why
    why = refused("torque_bolt", with_body(g, 2, center=g.bodies[2].center + [0, 0.002, 0]))
    assert "body 2 (small_cuboid): overlaps its parent body 1 (cube) by 2.000 mm" in why
    why = refused("torque_bolt", with_body(g, 3, center=g.bodies[2].center + [0, 0, 0.004]))
    assert "body 2 (small_cuboid) and body 3 (small_cuboid) overlap by 2.930 mm" in why
    why = refused("torque_bolt", with_body(g, 1, half_extents=np.array([0.0105, 0.0105, 0.012])))
    assert "body 1 (cube): half-extents (10.500, 10.500, 12.000) mm are not the library's" in why


def test_edge_contact_only_and_wrong_attach_face_are_refused():
    g = reference_design("torque_bolt").geometry()
    # the cube slid sideways until it meets the end cap along an edge only
    edge = with_body(g, 1, center=g.bodies[1].center + [0.0105 + 0.0045, 0, 0])
    edge = dataclasses.replace(edge, bodies=edge.bodies[:2], groups=(dataclasses.replace(
        g.groups[0], leaves=(1,), marker=edge.bodies[1].center),))
    edge = with_body(edge, 1, is_leaf=True)
    assert ("body 1 (cube): touches its parent body 0 (handle) only along an edge or at a corner (no contact "
            "area") in refused("torque_bolt", edge)
    flipped = with_body(g, 2, attach_normal=np.array([0.0, -1.0, 0.0]))
    assert ("body 2 (small_cuboid): its attach face (normal [0.0, -1.0, 0.0]) does not lie on its parent "
            "body 1 (cube)") in refused("torque_bolt", flipped)


def test_a_tool_that_never_moves_holds_align_by_construction_and_nothing_more():
    """The reference mount holds the jaw exactly at the pre-engage point, so 'align' holds at
    rest (the reference calibration: 99.5 % reach it); engaging and turning need motion."""
    out, tr, sim, tk = replay(TASK, reference_design(TASK), np.zeros((int(load_task(TASK).cfg["action"]["knots"]), 4)))
    assert tr.valid[0] and not out.success
    assert out.milestones == 1
    # engage's progress (1 - distance / 13 mm): the jaw is still 13 mm off the head
    assert out.details["engage"] < 0.1


@pytest.mark.simulation
def test_the_jaw_facing_away_fails_in_simulation():
    """The jaw's prongs on the cube's +X side face instead of its far face."""
    from sim_helpers import fails_in_simulation
    s = copy.deepcopy(reference_design(TASK).structure)
    for lk in s["links"][1:]:
        lk["parent_face"] = 1
    fails_in_simulation(TASK, Design(task=TASK, structure=s))


def test_stage_1_pushes_no_harder_than_the_arm_wrist():
    from sim_helpers import within_wrist
    within_wrist(TASK)


def test_the_tool_still_turns_in_the_last_10_ms():
    """The stored turn runs to the horizon: the handle path's last sample differs from the one
    before (the path is the replayed one, sampled at 100 Hz)."""
    out, tr, sim, tk = replay(TASK, reference_design(TASK), stored_action(TASK))
    path = sim.handle_path(tr, 0, 5)
    assert not np.allclose(path["quaternion"][-1], path["quaternion"][-2], atol=1e-5)


def test_hot_export_of_a_deformed_design_file(tmp_path):
    d = reference_design("torque_bolt")
    s0 = ToolShape(d.geometry())
    o = {b: v.copy() for b, v in s0.offsets.items()}
    o[1][face_corners(1, -1).ravel()] += [0.0, -0.001, 0.0005]
    d.shape = s0.with_offsets(o).projected().to_dict()
    path = tmp_path / "d.json"
    d.to_json(path)
    stl = tmp_path / "d.stl"
    assert main(["export", str(path), "--stl", str(stl)]) == 0
    mesh = trimesh.load(stl)
    assert mesh.is_watertight and mesh.body_count == 1
    # the cube grew by 1 mm along -Y: about 21 x 21 x 1 mm^3 more than the rest tool (15694 mm^3)
    assert 15694 + 300 < mesh.volume < 15694 + 600
