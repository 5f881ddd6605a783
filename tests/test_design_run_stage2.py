"""A design run is the whole pipeline: after the search's first verified success it refines
the tool (stage 2), certifies it, has the arm execute it, and writes the refined Design (naming
the stage-1 design it came from) and its STL; a resumed run does not refine again, and
`hot execute` of the refined Design agrees with its stage-2 verdict."""
import json

import pytest
import trimesh
from task_path import any_simulated_task

from hot_core.design import Design, verification
from hot_core.execution import execute_design
from hot_core.run import DesignRun
from hot_core.run.refinement import REFINED_NAME, REFINED_STL
from hot_core.run.store import RunStore


@pytest.fixture(scope="module")
def refined_run(tmp_path_factory):
    task = any_simulated_task()
    out = tmp_path_factory.mktemp("stage2") / "run"
    events = []
    run = DesignRun.create(task, out, budget=120, calibration=10, seed=0, workers=1, progress=False,
                           outcome_store=False, on_status=events.append)
    return task, out, run.run(), events


def test_the_run_refines_certifies_and_arm_verifies_its_tool(refined_run):
    task, out, s, events = refined_run
    assert s["first_success_index"] is not None, s
    st2 = s["stage2"]
    assert st2["status"] == "finished" and st2["candidates"] >= 1
    tool = st2["tool"]
    refined = json.loads((out / REFINED_NAME).read_text())
    ok, why = verification(refined)
    assert ok, why
    assert refined["evaluation"]["certified"] is True and refined["evaluation"]["arm"]["success"] is True
    rep = refined["evaluation"]["stage2"]
    assert rep["loss_after"] <= rep["loss_before"] and tool["loss_after"] == rep["loss_after"]
    # the stage-1 design it came from travels with it
    stage1 = refined["provenance"]["stage2"]["stage1_design"]
    best = json.loads((out / "best_design.json").read_text())
    assert stage1["structure"] == best["structure"] == refined["structure"]
    assert stage1["evaluation"]["success"] is True
    if rep["improved"]:
        assert refined["shape"] and refined["shape"]["offsets"]
    mesh = trimesh.load(out / REFINED_STL)
    assert mesh.is_watertight and mesh.body_count == 1
    # every step reported as it happened
    stage2_msgs = [e["message"] for e in events if e["phase"] == "stage2"]
    assert any("refining success 1/1" in m for m in stage2_msgs)
    assert any("the arm executes the refined tool" in m for m in stage2_msgs)


def test_execute_agrees_with_the_stage2_verdict(refined_run):
    task, out, s, _ = refined_run
    refined = json.loads((out / REFINED_NAME).read_text())
    r = execute_design(refined, task_scene=True)
    assert r["success"] is True and r["milestones"] == r["milestones_total"]
    assert r["ideal"]["milestones"] == r["milestones_total"]        # replayed with its shape


def test_a_resumed_run_does_not_refine_again(refined_run):
    task, out, s, _ = refined_run
    before = RunStore(out).stage2("refined")
    again = DesignRun.resume(out, workers=1, progress=False, outcome_store=False).run()
    after = RunStore(out).stage2("refined")
    assert before.keys() == after.keys() and len(after) == 1
    pid = next(iter(after))
    assert after[pid]["report"] == before[pid]["report"]
    assert again["stage2"]["tool"]["loss_after"] == s["stage2"]["tool"]["loss_after"]


def test_no_refine_stops_after_the_search(tmp_path):
    task = any_simulated_task()
    s = DesignRun.create(task, tmp_path / "run", budget=120, calibration=10, seed=0, workers=1, progress=False,
                         outcome_store=False, refine=False).run()
    assert s["first_success_index"] is not None
    assert s["stage2"] is None and not (tmp_path / "run" / REFINED_NAME).exists()
    assert Design.from_json(tmp_path / "run" / "best_design.json").shape is None
