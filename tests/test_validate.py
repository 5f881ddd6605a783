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


# ---- Designs ---------------------------------------------------------------------------------


def test_design_of_another_task_and_malformed_structure_are_refused():
    assert "the design is for 'torque_bolt'" in refused(HAMMER, reference_design("torque_bolt"))
    d = copy.deepcopy(reference_design("torque_bolt"))
    del d.structure["links"][1]["facing"]
    assert refused("torque_bolt", d) == "design: structure.links[1].facing: missing"


# ---- raw geometry (the Python API) -----------------------------------------------------------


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
    assert r.returncode == 0, r.stderr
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

