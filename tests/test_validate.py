"""hot_core.validate: an illegal Design or tool geometry is refused with its reason
(an invalid evaluation, "design: ..."), before any simulation, on every path."""
from __future__ import annotations

import copy
import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hot_core.design import Design
from hot_core.tasks import load_task, reference_design
from hot_core.evaluate import evaluate, replay
from hot_core.geometry import ToolGeometry
from hot_core.validate import DesignInvalid, check_tool, validated_geometry

ROOT = Path(__file__).resolve().parents[1]
HAMMER = "hammer_extract_nail"


def cube_in_both_groups() -> Design:
    """The issue's Hammer design: one cube, listed in both function groups."""
    s = {"rotation_mode": "roll",
         "links": [{"asset": "cube", "parent": 0, "parent_face": 3, "parent_dock": 0, "child_face": 0,
                    "child_dock": 0, "facing": 0, "starts_group": True}],
         "groups": [{"label": "hammer", "root": 1, "leaves": [1]}, {"label": "extract", "root": 1, "leaves": [1]}]}
    return Design(task=HAMMER, structure=s)


def with_body(g: ToolGeometry, i: int, **changes) -> ToolGeometry:
    bodies = list(g.bodies)
    bodies[i] = dataclasses.replace(bodies[i], **changes)
    return dataclasses.replace(g, bodies=tuple(bodies))


def refused(task, tool) -> str:
    geometry, why = check_tool(load_task(task), tool)
    assert geometry is None and why.startswith("design: "), why
    return why


# ---- Designs ---------------------------------------------------------------------------------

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


def test_grammar_replay_refuses_an_illegal_dock_and_facing():
    d = copy.deepcopy(reference_design("torque_bolt"))
    d.structure["links"][0]["parent_face"] = 2            # the handle's grip end is blocked
    assert "handle has no free out-dock face 2" in refused("torque_bolt", d)
    d = copy.deepcopy(reference_design("torque_bolt"))
    d.structure["links"][0]["facing"] = 1                 # the cube's centre in-dock allows facing 0 only
    assert "is not a placement the grammar offers" in refused("torque_bolt", d)


def test_design_of_another_task_and_malformed_structure_are_refused():
    assert "the design is for 'torque_bolt'" in refused(HAMMER, reference_design("torque_bolt"))
    d = copy.deepcopy(reference_design("torque_bolt"))
    del d.structure["links"][1]["facing"]
    assert refused("torque_bolt", d) == "design: structure.links[1].facing: missing"


# ---- raw geometry (the Python API) -----------------------------------------------------------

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
    why = refused(HAMMER, reference_design("sweep_balls").geometry())
    assert why == "design: body 1 (panel): asset 'panel' is not one of the task's assets ['cube', 'small_cuboid']"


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


def test_legal_tools_pass_and_the_raising_form_names_the_rule():
    for task in ("torque_bolt", "sweep_balls", "scoop_balls", HAMMER):
        assert check_tool(load_task(task), reference_design(task))[1] == ""
    with pytest.raises(DesignInvalid, match="^design: "):
        validated_geometry(load_task(HAMMER), cube_in_both_groups())
    with pytest.raises(TypeError):
        check_tool(load_task(HAMMER), 42)


# ---- every path --------------------------------------------------------------------------------

def test_python_api_evaluate_and_replay_refuse():
    ev = evaluate(HAMMER, cube_in_both_groups(), seed=0)
    assert not ev.valid and not ev.success and ev.reason.startswith("design: ") and ev.core_seconds < 1.0
    g = reference_design("torque_bolt").geometry()
    floating = with_body(g, 1, center=g.bodies[1].center + [0, -0.01, 0])
    assert evaluate("torque_bolt", floating).reason.startswith("design: body 1 (cube): not welded")
    with pytest.raises(DesignInvalid):
        replay(HAMMER, cube_in_both_groups(), np.zeros((24, 4)))


def _hot(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hot_core.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_hot_evaluate_file_writes_an_invalid_evaluation(tmp_path):
    f = tmp_path / "both.design.json"
    cube_in_both_groups().to_json(f)
    r = _hot("evaluate", HAMMER, "--design", str(f), "--json", "--out", str(tmp_path / "out.json"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr   # refused before any simulation: a bad input, its refusal still written
    summary = json.loads(r.stdout)
    assert summary["valid"] is False and summary["success"] is False
    assert summary["reason"].startswith("design: structure.groups: body 1 is in two function groups")
    written = json.loads((tmp_path / "out.json").read_text())
    assert written["evaluation"]["valid"] is False and written["action"] is None


def test_hot_refine_refuses_before_stage_2(tmp_path):
    f = tmp_path / "both.design.json"
    cube_in_both_groups().to_json(f)
    r = _hot("refine", str(f), "--json", cwd=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    out = json.loads(r.stdout)
    assert out["valid"] is False and out["reason"].startswith("design: ")
    from hot_core.shape.simulate import refine_design, task_rollout
    with pytest.raises(DesignInvalid):
        refine_design(cube_in_both_groups())
    g = reference_design("torque_bolt").geometry()
    with pytest.raises(DesignInvalid, match="not welded"):
        task_rollout("torque_bolt", with_body(g, 1, center=g.bodies[1].center + [0, -0.01, 0]))


def test_design_run_worker_records_the_refusal():
    from hot_core.run.worker import run_job
    job = {"proposal_id": 7, "task": HAMMER, "design": cube_in_both_groups().to_dict(), "seed": 0,
           "evaluator": "hot_core.evaluate:evaluate", "options": {}}
    res = run_job(job)
    assert res["valid"] is False and res["reason"].startswith("design: structure.groups: body 1")


def test_a_panel_held_by_a_seam_alone_is_refused():
    """The scoop's side walls touch their base panel along a seam line (the grammar's edge
    butt joint) and are held by the floor's faces; without the floor they hang by lines."""
    g = reference_design("scoop_balls").geometry()
    assert check_tool(load_task("scoop_balls"), g)[1] == ""
    walls = dataclasses.replace(g, bodies=g.bodies[:4], groups=(dataclasses.replace(
        g.groups[0], leaves=(2, 3), marker=np.mean([g.bodies[2].center, g.bodies[3].center], axis=0)),))
    assert ("body 2 (panel): touches the rest of the tool only along edges or at corners"
            in refused("scoop_balls", walls))
