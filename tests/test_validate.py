"""hot_core.validate: an illegal Design or tool geometry is refused with its reason
(an invalid evaluation, "design: ..."), before any simulation, on every path. The machinery on
tasks from the task path (tests/task_path.py); the rules shown on each task's own tools (a
wrench's prongs, the Hammer's two groups, a scoop's seams): tests/tasks/test_NAME.py."""
from __future__ import annotations

import copy
import json
import subprocess
import sys

import numpy as np
import pytest
from sim_helpers import refused, with_body
from task_path import TASKS, any_simulated_task, need_reference

from hot_core.design import Design
from hot_core.evaluate import evaluate, replay
from hot_core.tasks import load_task, reference_design
from hot_core.validate import DesignInvalid, check_tool, validated_geometry

TASK = any_simulated_task()     # the cheapest simulated task on the task path
BLOCKED = "design: grammar: link 1: handle has no free out-dock face 2"


def blocked(name=TASK) -> Design:
    """The task's reference tool with its first part on the handle's grip end (face 2, blocked)."""
    d = copy.deepcopy(reference_design(name))
    d.structure["links"][0]["parent_face"] = 2
    return d


def floating(name=TASK):
    """The reference tool's geometry with its first head 10 mm off where it is welded."""
    g = reference_design(name).geometry()
    return with_body(g, 1, center=g.bodies[1].center + [0, -0.01, 0])


def test_design_of_another_task_and_malformed_structure_are_refused():
    named = [n for n in TASKS if "reference_tool" in load_task(n).cfg]
    a, b = named[0], next(n for n in named[1:] if n != named[0])
    assert f"the design is for '{a}'" in refused(b, reference_design(a))
    d = copy.deepcopy(reference_design(TASK))
    del d.structure["links"][0]["facing"]
    assert refused(TASK, d) == "design: structure.links[0].facing: missing"


@pytest.mark.parametrize("name", TASKS)
def test_legal_tools_pass_and_the_raising_form_names_the_rule(name):
    task = need_reference(name)
    assert check_tool(task, reference_design(name))[1] == ""
    assert refused(name, blocked(name)).startswith(BLOCKED)
    with pytest.raises(DesignInvalid, match="^design: "):
        validated_geometry(task, blocked(name))
    with pytest.raises(TypeError):
        check_tool(task, 42)


# ---- every path --------------------------------------------------------------------------------

def test_python_api_evaluate_and_replay_refuse():
    ev = evaluate(TASK, blocked(), seed=0)
    assert not ev.valid and not ev.success and ev.reason.startswith(BLOCKED) and ev.core_seconds < 1.0
    assert evaluate(TASK, floating()).reason.startswith("design: body 1 (")
    assert "not welded" in evaluate(TASK, floating()).reason
    with pytest.raises(DesignInvalid):
        replay(TASK, blocked(), np.zeros((int(load_task(TASK).cfg["action"]["knots"]), 4)))


def _hot(*args, cwd):
    return subprocess.run([sys.executable, "-m", "hot_core.cli", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=300)


def test_hot_evaluate_file_writes_an_invalid_evaluation(tmp_path):
    f = tmp_path / "blocked.design.json"
    blocked().to_json(f)
    r = _hot("evaluate", TASK, "--design", str(f), "--json", "--out", str(tmp_path / "out.json"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr   # refused before any simulation: a bad input, its refusal still written
    summary = json.loads(r.stdout)
    assert summary["valid"] is False and summary["success"] is False
    assert summary["reason"].startswith(BLOCKED)
    written = json.loads((tmp_path / "out.json").read_text())
    assert written["evaluation"]["valid"] is False and written["action"] is None


def test_hot_refine_refuses_before_stage_2(tmp_path):
    f = tmp_path / "blocked.design.json"
    blocked().to_json(f)
    r = _hot("refine", str(f), "--json", cwd=tmp_path)
    assert r.returncode == 2, r.stdout + r.stderr
    out = json.loads(r.stdout)
    assert out["valid"] is False and out["reason"].startswith("design: ")
    from hot_core.shape.simulate import refine_design, task_rollout
    with pytest.raises(DesignInvalid):
        refine_design(blocked())
    with pytest.raises(DesignInvalid, match="not welded"):
        task_rollout(TASK, floating())


def test_design_run_worker_records_the_refusal():
    from hot_core.run.worker import run_job
    job = {"proposal_id": 7, "task": TASK, "design": blocked().to_dict(), "seed": 0,
           "evaluator": "hot_core.evaluate:evaluate", "options": {}}
    res = run_job(job)
    assert res["valid"] is False and res["reason"].startswith(BLOCKED)
