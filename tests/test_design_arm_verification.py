"""Arm-verified successes: in a design run a stage-1 success counts only once
the arm has executed it in its task scene; one the arm loses is stored with its reason,
the searcher sees no success, and the search goes on."""
import json
from pathlib import Path

import numpy as np
import yaml

from hot_core import config_dir
from hot_core.evaluate import Evaluation, replay
from hot_core.execution import arm_verification
from hot_core.run.design_run import DesignRun
from hot_core.tasks import load_task
from task_path import any_simulated_task, colliding_design, stored_design

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path


def still_success(task, design, seed=0, **_):
    """A stage-1 result that claims success for a tool held still: every milestone, and
    the (real) rest action and its handle path. The arm will find it achieves nothing."""
    knots = int(load_task(task).config()["action"]["knots"])
    action = np.zeros((knots, 4))
    _, tr, sim, tk = replay(task, design, action)
    ev = Evaluation(task=task, valid=True, feasible=True, success=True, milestones=tk.milestones_total,
                    milestones_total=tk.milestones_total, progress=1.0, loss=0.0, core_seconds=0.0,
                    optimizer="still", seed=seed, reason="claims success")
    ev.action = {"values": action.tolist()}
    ev.trajectory = sim.handle_path(tr, 0, 5)
    return ev


def test_the_arm_confirms_a_real_success_and_refuses_a_colliding_one():
    d = stored_design(TASK).to_dict()
    v = arm_verification(TASK, d)
    assert v["success"] is True and v["milestones"] == len(load_task(TASK).milestones) and v["reason"] == "", v
    assert v["peak_contact_force_n"] > 0 and v["stage1_peak_contact_force_n"] > 0
    assert 0 < v["wall_s"] < 30
    bad = arm_verification(TASK, colliding_design(TASK).to_dict())
    assert bad["success"] is False and bad["refused"] is True and "collision" in bad["reason"], bad


def test_a_design_run_counts_only_arm_verified_successes(tmp_path):
    cfg = yaml.safe_load((config_dir() / "run.yaml").read_text())
    evaluator = "test_design_arm_verification:still_success"
    cfg["arm_verification"]["evaluators"] = [evaluator]
    conf = tmp_path / "run.yaml"
    conf.write_text(yaml.safe_dump(cfg))
    run = DesignRun.create(TASK, tmp_path / "run", evaluator=evaluator, calibration=3, seed=1, backend="serial",
                           budget=3, progress=False, config=conf, grammar={"max_head_links": 1})
    s = run.run()
    # every claimed success was executed by the arm and lost: the search went on to its budget
    assert s["evaluations"] == 3 and s["successes"] == 0 and s["first_success_index"] is None
    assert s["arm_verification"]["enabled"] and s["arm_verification"]["lost"] == 3
    assert s["arm_verification"]["seconds_per_verification"] > 0
    from hot_core.run.store import RunStore
    store = RunStore(tmp_path / "run", create=False)
    try:
        rows = store.rows(with_design=True)
    finally:
        store.close()
    assert len(rows) == 3
    for r in rows:
        assert r["success"] == 0 and r["reason"].startswith("stage-1 success lost under the arm")
        design = r["design"] if isinstance(r["design"], dict) else json.loads(r["design"])
        arm = design["evaluation"]["arm"]
        assert arm["success"] is False and arm["reason"], arm
        assert design["evaluation"]["success"] is False
    best = json.loads(Path(s["best_design"]).read_text())
    assert best["evaluation"]["arm"]["success"] is False
