"""Hammer&ExtractNail's own physics and rules (config/tasks/hammer_extract_nail.yaml,
hot_core/tasks/hammer_extract_nail.py): the nails' dry friction, a strike against a press, the
claw that straddles the shank, the two function groups, its geometric oracle, the gripper probe
in its scene, and the reference tool's success under the arm. The generic tests run on it too
(tests/task_path.py); these are the ones that only it has."""
import copy
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import trimesh
from sim_helpers import push, refused, with_body
from task_path import stored_action

from hot_core.arm.config import load_arm_config
from hot_core.cli import main
from hot_core.design import Design
from hot_core.errors import ConfigError
from hot_core.evaluate import _setup, replay
from hot_core.execution.wrist import setpoint_series, task_wrist
from hot_core.sim.scene import build_model, drive_filtered
from hot_core.space import Space
from hot_core.tasks import load_task, reference_design
from hot_core.tasks.boxes import TerminalGeometry


TASK = HAMMER = "hammer_extract_nail"
HERE = Path(__file__).resolve().parent


def cube_in_both_groups() -> Design:
    """A Hammer design of one cube, listed in both function groups."""
    s = {"rotation_mode": "roll",
         "links": [{"asset": "cube", "parent": 0, "parent_face": 3, "parent_dock": 0, "child_face": 0,
                    "child_dock": 0, "facing": 0, "starts_group": True}],
         "groups": [{"label": "hammer", "root": 1, "leaves": [1]}, {"label": "extract", "root": 1, "leaves": [1]}]}
    return Design(task=HAMMER, structure=s)






def test_one_cube_in_both_groups_is_refused():
    why = refused(HAMMER, cube_in_both_groups())
    assert "body 1 is in two function groups, 'hammer' and 'extract'" in why


def test_stored_groups_must_be_the_grammars():
    d = reference_design(HAMMER)
    swapped = copy.deepcopy(d)
    swapped.structure["groups"][0]["label"], swapped.structure["groups"][1]["label"] = "extract", "hammer"
    assert "groups[0].label: 'extract'" in refused(HAMMER, swapped)
    short = copy.deepcopy(d)
    short.structure["groups"][1]["leaves"] = [3]
    assert "groups[1].leaves: [3], but the leaves of group 'extract'" in refused(HAMMER, short)
    rooted = copy.deepcopy(d)
    rooted.structure["groups"][1]["root"] = 3
    assert "groups[1].root: body 3" in refused(HAMMER, rooted)


def test_function_groups_of_a_geometry_are_checked():
    g = reference_design(HAMMER).geometry()
    both = dataclasses.replace(g, groups=(g.groups[0], dataclasses.replace(g.groups[1], root=1, leaves=(1,))))
    assert "body 1 (cube) is in two function groups, 'hammer' and 'extract'" in refused(HAMMER, both)
    one = dataclasses.replace(g, groups=g.groups[:1])
    assert "function groups ['hammer']: the task needs exactly one group per function" in refused(HAMMER, one)
    far = dataclasses.replace(g, groups=(dataclasses.replace(g.groups[0], marker=g.groups[0].marker + [0, 0, 0.05]),
                                         g.groups[1]))
    assert "group 'hammer': marker" in refused(HAMMER, far) and "off the group's bodies" in refused(HAMMER, far)
    ungrouped = with_body(g, 3, group=None)
    assert "body 3 (small_cuboid): group None, but it lies under root 2" in refused(HAMMER, ungrouped)


@pytest.mark.parametrize("dt", [0.002, 0.001])
def test_nails_hold_a_dry_friction_threshold(dt):
    cfg = {b["name"]: b["joint"]["frictionloss"] for b in load_task("hammer_extract_nail").config()["scene"]["bodies"]}
    assert max(abs(v) for v in push("hammer_extract_nail", "nail_up", force=0.0, dt=dt).values()) < 1e-6  # gravity
    # a steady 5 N pull for 1 s: under 0.5 mm (a damper-like friction pulled it fully out)
    assert abs(push("hammer_extract_nail", "nail_up", force=5.0, dt=dt)["nail_up"]) < 0.0005
    # just below / above the threshold
    assert abs(push("hammer_extract_nail", "nail_up", force=cfg["nail_up"] - 1.0, dt=dt)["nail_up"]) < 1e-5
    assert push("hammer_extract_nail", "nail_up", force=cfg["nail_up"] + 1.0, dt=dt)["nail_up"] > 0.015
    # the down-nail: the drive's hardest press does nothing, more than its friction drives it
    press = load_task("hammer_extract_nail").config()["drive"]["slide"]["force_limit"]
    assert press < cfg["nail_down"]
    assert abs(push("hammer_extract_nail", "nail_down", force=-press, dt=dt)["nail_down"]) < 1e-5
    assert push("hammer_extract_nail", "nail_down", force=-(cfg["nail_down"] + 2.0), dt=dt)["nail_down"] > 0.015


def test_the_stored_hammer_success_pries_with_a_claw_that_straddles_the_shaft():
    """The stored Hammer action: the nail comes out while the claw grips the cap on both sides of
    the shaft with nothing under its middle column (the reference claw on docks 3 and 4)."""
    out, tr, sim, tk = replay(TASK, reference_design(TASK), stored_action(TASK))
    assert out.success
    k0 = tk.knot_index(tk.stages[-1].k0 - 1, 0) + 1
    assert tk.pried_share(tr, k0, tr.qpos.shape[1] - 1)[0] >= tk.thr("pried_share")
    assert tk.pry_grip(tr)[0].max() >= tk.thr("pry_force")


def test_the_stored_hammer_success_holds_at_a_quarter_of_the_step():
    """The strike's outcome holds under finer steps: the stored success (optimized at 2 ms,
    certified at 1 and 0.5 ms) succeeds at 0.25 ms too, and the down-nail's depth has converged
    there (0.5 -> 0.25 ms within 15 %). The 2 ms step drives the nail further than the converged
    depth (its dry friction relaxes over 4 ms, as long as the blow): the certification steps,
    not stage 1's, decide whether a blow drove the nail."""
    values = stored_action(TASK)
    depth = {}
    for dt in (0.002, 0.0005, 0.00025):
        out, tr, sim, tk = replay(TASK, reference_design(TASK), values, timestep=dt)
        assert out.success, dt
        depth[dt] = float(tk.scene_q(tr, "nail_down")[0, tk.knot_index(tk.stages[1].k1, 0)])
    assert abs(depth[0.00025] - depth[0.0005]) <= 0.15 * depth[0.0005]
    assert depth[0.00025] >= tk.thr("down_depth")
    assert depth[0.002] >= depth[0.0005]          # the coarse step over-drives, never under-drives


def test_hammer_penetration_counts_at_every_step():
    """No holding window: one step deeper than max_penetration anywhere in the rollout fails the
    success, one step deeper than severe_penetration makes the rollout infeasible."""
    out, tr, sim, tk = replay(TASK, reference_design(TASK), stored_action(TASK))
    feasible, within, why, _ = tk.penetration_verdict(tr)
    assert feasible and within, why
    a = tk.b.contact_sensor[next(iter(tk.b.contact_sensor))]
    j = tr.sensor.shape[1] // 2
    for depth, ok in ((0.5 * tk.thr("max_penetration"), (True, True)),
                      (1.2 * tk.thr("max_penetration"), (True, False)),
                      (1.2 * tk.thr("severe_penetration"), (False, False))):
        tr.sensor[0, j, a], tr.sensor[0, j, a + 1] = 1.0, -depth     # one step, that deep
        assert tk.penetration_verdict(tr)[:2] == ok, depth


# Hammer&ExtractNail: a cube hammer on the handle's -x side; a claw: a cube on +x with two small
# cuboids on its +x face, 7.07 mm apart along y (docks 3 and 4), their 6.93 mm along z
H_CUBE = (-0.0255, -0.0505, -0.0105, -0.0045, -0.0295, 0.0105)


C_ROOT = (0.0045, -0.0505, -0.0105, 0.0255, -0.0295, 0.0105)


PRONG_1 = (0.0255, -0.050465, -0.003465, 0.03957, -0.043535, 0.003465)


PRONG_2 = (0.0255, -0.036465, -0.003465, 0.03957, -0.029535, 0.003465)


def _hammer_geom(mode, boxes, hammer, extract):
    b = np.asarray(boxes, float)
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], np.asarray([hammer, extract], bool))


def test_hammer_needs_a_face_and_a_claw():
    from hot_core.tasks.hammer_extract_nail import geometric_outcome as hammer_extract_nail
    c = load_task("hammer_extract_nail").cfg["oracle"]
    tool = [H_CUBE, C_ROOT, PRONG_1, PRONG_2]
    hammer, extract = [True, False, False, False], [False, False, True, True]
    assert hammer_extract_nail(_hammer_geom("roll", tool, hammer, extract), c) == (5, 1.0)
    assert hammer_extract_nail(_hammer_geom("pitch", tool, hammer, extract), c) == (4, 0.999)
    # prongs 3 mm further apart: a slot too wide for the shank (nail_down, no transfer)
    wide = (0.0255, -0.033465, -0.003465, 0.03957, -0.026535, 0.003465)
    assert hammer_extract_nail(_hammer_geom("roll", [H_CUBE, C_ROOT, PRONG_1, wide], hammer, extract), c)[0] == 2
    # prongs apart along z, 14 mm along x (an earlier reference claw, on docks 1, 2): a slot
    # (transfer) whose shank would run along the handle, or whose prongs are too thick to sit
    # under the cap: no engage
    ref = [H_CUBE, C_ROOT, (0.0255, -0.043465, -0.010465, 0.03957, -0.036535, -0.003535),
           (0.0255, -0.043465, 0.003535, 0.03957, -0.036535, 0.010465)]
    assert hammer_extract_nail(_hammer_geom("roll", ref, hammer, extract), c)[0] == 3
    # a hammer on the end cap faces along the handle: no striking face
    end = (-0.0105, -0.061, -0.0105, 0.0105, -0.040, 0.0105)
    assert hammer_extract_nail(_hammer_geom("roll", [end, C_ROOT, PRONG_1, PRONG_2], hammer, extract), c)[0] == 0
    # a small-cuboid hammer: a face too small for the cap (6.93 x 14.07 mm): contact, not nail_down
    small = (-0.0114, -0.047035, -0.003465, -0.0045, -0.032965, 0.003465)
    assert hammer_extract_nail(_hammer_geom("roll", [small, C_ROOT, PRONG_1, PRONG_2], hammer, extract), c)[0] == 0
    # something in front of the striking face
    block = (-0.0325, -0.0505, -0.0105, -0.0255, -0.0295, 0.0105)
    got = hammer_extract_nail(_hammer_geom("roll", tool + [block], hammer + [False], extract + [False]), c)
    assert got[0] == 0






def test_hammer_can_ask_for_the_drive_frame_and_a_bad_value_names_the_key():
    task = "hammer_extract_nail"
    built = build_model(load_task(task), reference_design(task).geometry())
    cfg = load_task(task).config()
    own = task_wrist(load_arm_config(), built.model, dict(cfg, arm={"wrist_limits": "wrist"}))
    assert own.limit_frame is None                                    # the wrist's own box
    w = task_wrist(load_arm_config(), built.model, cfg)               # shipped: the drive's frame
    assert np.allclose(w.limit_frame, cfg["mount"]["root_quat"])
    with pytest.raises(ConfigError, match="arm.wrist_limits"):
        task_wrist(load_arm_config(), built.model, dict(cfg, arm={"wrist_limits": "flange"}))


def test_design_round_trip(tmp_path):
    d = reference_design("hammer_extract_nail")
    d.action = {"knots": [[0.1, 0.2, 0.3, 0.4]], "dt": 0.002}
    d.trajectory = {"t": [0.0, 0.5], "position": [[0, 0, 0], [0.01, 0, 0]], "quaternion": [[1, 0, 0, 0]] * 2}
    d.evaluation = {"success": True, "milestones": 5}
    path = tmp_path / "d.json"
    d.to_json(path)
    back = Design.from_json(path)
    assert back.to_dict() == d.to_dict()
    g = load_task("hammer_extract_nail").grammar()
    assert g.structure_key(back.structure) == g.structure_key(d.structure)
    geo = back.geometry()
    assert [b.asset for b in geo.bodies] == ["handle", "cube", "cube", "small_cuboid", "small_cuboid"]
    with pytest.raises(ValueError, match="version"):
        Design.from_dict({**d.to_dict(), "version": 99})
    with pytest.raises(ValueError, match=r"links\[0\].facing"):
        bad = d.to_dict()
        del bad["structure"]["links"][0]["facing"]
        Design.from_dict(bad)


def test_hot_export_writes_closed_mm_solids(tmp_path, capsys):
    stl, obj, xml = tmp_path / "t.stl", tmp_path / "t.obj", tmp_path / "t.xml"
    assert main(["export", "hammer_extract_nail", "--stl", str(stl), "--obj", str(obj), "--mjcf", str(xml), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for kind in ("stl", "obj"):
        r = out[kind]
        assert r["watertight"] and r["winding_consistent"] and r["bodies"] == 1
        assert r["volume_error"] < 0.01
    mesh = trimesh.load(stl)
    assert mesh.is_watertight and mesh.body_count == 1 and mesh.volume > 0
    assert "<mujoco" in xml.read_text()


# ---- the gripper probe: the shipped Hammer carries the arm's gripper along the drive's filtered set-points ----

def _hammer():
    built, sim, tk = _setup(TASK, reference_design(TASK).geometry())
    assert built.gripper_probe is not None
    assert all(built.model.geom(i).name != "gripper_housing" for i in range(built.model.ngeom))  # not on the tool
    return built, sim, tk


def _descent(sim, depth_m):
    """The tool held still, then its set-point lowered by depth_m over the second half (root z is world -z)."""
    x = np.zeros((sim.K, 4))
    x[sim.K // 2:, 2] = depth_m
    return x[None]


def test_the_probe_follows_the_path_the_arm_is_commanded():
    built, sim, tk = _hammer()
    x = _descent(sim, 0.08)
    tr = sim.rollout_action(x)
    wrist = task_wrist(load_arm_config(), sim.m, load_task(TASK).config())   # its kv / kp is the drive's
    _, w = setpoint_series(tr, wrist, sim.dt, prefilter=True)
    assert np.abs(tr.followed[0] - w[1:]).max() < 1e-12
    # the fixed-step filter (scipy's lfilter) is the recursion the arm's own pacing uses
    s = np.vstack([tr.ctrl[0], tr.ctrl[0, -1:]])
    tau = wrist.slide["kv"] / wrist.slide["kp"], wrist.hinge["kv"] / wrist.hinge["kp"]
    steps = np.full(len(s) - 1, sim.dt)
    assert np.abs(drive_filtered(s, [tau[0]] * 3 + [tau[1]], steps) - w).max() < 1e-12
    # a stage's window starts from the filter's state there, not from rest
    k0 = int(sim.knot_steps[sim.K // 2])
    part = sim.rollout_action(x, k0, sim.nstep, sim.state_at(x[0], k0))
    assert np.abs(part.followed[0] - tr.followed[0, k0:]).max() < 1e-12
    assert np.abs(part.followed[0] - part.ctrl[0]).max() > 0.005     # the filter lags the set-point


def test_a_set_point_below_the_ground_is_the_grippers_penetration():
    built, sim, tk = _hammer()
    tr = sim.rollout_action(_descent(sim, 0.10))
    grip = tk.gripper_penetration(tr)[0]
    tool = np.maximum.reduce([tk.penetration(tr, n) for n in built.contact_sensor])[0]
    assert grip[: int(sim.knot_steps[sim.K // 2])].max() == 0.0       # held clear at the start
    assert grip.max() > 0.02 > tool.max()                             # the tool stays on the board, the gripper goes in
    feasible, within, why, det = tk.penetration_verdict(tr)
    assert not feasible and "the arm's gripper" in why
    depth, into = built.gripper_probe.depth(tr.qpos[0, -1:], tr.followed[0, -1:])
    assert depth[0] == pytest.approx(grip[-1]) and into[0] in ("ground", "board")


def test_the_set_point_probe_needs_an_arm_that_follows_the_set_points():
    geometry = reference_design(TASK).geometry()
    with pytest.raises(ConfigError, match="mount.gripper_housing"):
        build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "setpoint"}, "arm": {"follow": "tool_path"}})
    with pytest.raises(ConfigError, match="mount.gripper_housing"):
        build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "flange"}})
    # on the tool: the housing rides on the tool and collides there, and nothing probes
    built = build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "tool"}})
    assert built.gripper_probe is None
    assert any(built.model.geom(i).name == "gripper_housing" for i in range(built.model.ngeom))


def test_the_reference_is_a_success_of_its_geometric_oracle():
    from hot_core.search.geometric import GeometricOracle, terminal_geometry
    sp = Space.for_task(TASK)
    o = GeometricOracle(sp, 0, len(load_task(TASK).milestones), task=TASK)
    n = sp.node_for_structure(reference_design(TASK, check=False).structure)
    assert o.geometry_outcome(terminal_geometry(sp, n))[0] == len(load_task(TASK).milestones)


def test_pruned_census_finds_every_success_below_a_hammer_and_a_claw():
    """The pruned enumeration against the full one on sub-DAGs: below a hammer and a claw root,
    and below a hammer and a plain connector (which the prune cuts at once)."""
    from hot_core.search.geometric import dfs_census
    hs = Space.for_task(TASK, rotation_modes=["roll"])
    g = hs.grammar
    st = reference_design(TASK, check=False).structure
    _, actions, _ = g.actions_from_structure(st)
    s = g.initial_state("roll")
    for act in actions[:2]:                      # the hammer cube, then End
        s = g.apply(s, act)
    found = 0
    roots = [(a, ch) for a, ch in g.transitions(s) if a[0] == "add"]
    claw_root = g.apply(s, actions[2])
    plain = next(ch for a, ch in roots if not a[3])
    other = next(ch for a, ch in roots if a[3] and ch[2] != claw_root[2])
    for start in (claw_root, plain, other):
        f = dfs_census(hs, TASK, prune=False, start=start)
        p = dfs_census(hs, TASK, start=start)
        assert f["successes"] == p["successes"]
        found += f["successes"]
    assert found > 0


@pytest.mark.simulation
def test_hammer_and_claw_swapped_fails_in_simulation():
    """The hammer head and the claw swapped: the claw on -X, the hammer on +X."""
    from sim_helpers import fails_in_simulation
    s = copy.deepcopy(reference_design(TASK).structure)
    s["links"][0]["parent_face"], s["links"][1]["parent_face"] = 1, 3
    fails_in_simulation(TASK, Design(task=TASK, structure=s))


def test_the_reference_keeps_its_success_under_the_arm():
    from sim_helpers import kept_under_arm
    from task_path import stored_design
    kept_under_arm(TASK, stored_design(TASK))
