"""Small things a user trips on, each checked where it is decided."""
import json
import numpy as np
import pytest

from hot_core import task_yaml_path
from hot_core.arm.config import load_arm_config
from hot_core.arm.timing import Limits, check_limits
from hot_core.cli import main
from hot_core.run import DesignRun
from hot_core.run.design_run import reason_key
from hot_core.tasks import load_task, task_names


def test_invalid_reasons_are_counted_by_the_key_they_name():
    assert reason_key("structure.unrealizable: no dock sequence builds it") == "structure.unrealizable"
    # as stores written before the worker said so itself hold it
    assert reason_key("raised ValueError: proposal 7: structure.unrealizable: ...") == "structure.unrealizable"
    assert reason_key("raised RuntimeError: injected fault") == "raised RuntimeError"
    assert reason_key("timed out after 120 s; worker killed and replaced") == "timed out after 120 s; worker killed and replaced"
    assert reason_key("") == "invalid"


def test_one_list_of_known_tasks_and_fixtures_outside_config():
    with pytest.raises(ValueError) as ei:
        task_yaml_path("no_such_task")
    assert str(ei.value).endswith("known tasks: " + ", ".join(task_names()))
    assert "holding" in task_names()
    # the test-only grammar fixture lives in tests/fixtures/tasks (HOT_TASK_PATH, tests/conftest.py)
    assert task_yaml_path("holding").parent.name == "tasks" and task_yaml_path("holding").parents[1].name == "fixtures"


def test_margins_within_the_check_tolerance_are_not_negative():
    lim = Limits.published(load_arm_config())
    n = 50
    q = np.zeros((n, 7))
    qd = np.tile(lim.v * (1 + 1e-13), (n, 1))        # at the limit, up to rounding
    qdd = np.zeros((n, 7))
    c = check_limits(q, qd, qdd, 0.002, lim)
    assert c.violations == 0 and np.all(c.velocity_margin == 0.0) and np.all(c.jerk_margin >= 0.0)
    c = check_limits(q, np.tile(lim.v * 1.01, (n, 1)), qdd, 0.002, lim)
    assert c.violations > 0 and np.all(c.velocity_margin < 0)   # a real violation still reads as one


def test_plot_finds_the_run_inside_a_demo_folder(tmp_path, capsys):
    DesignRun.create("holding", tmp_path / "demo_out" / "run", budget=3, calibration=2, backend="serial",
                     evaluator="hot_core.run.evaluators:synthetic", progress=False).run()
    assert main(["plot", str(tmp_path / "demo_out")]) == 0
    assert (tmp_path / "demo_out" / "run" / "milestones.png").stat().st_size > 1000
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    assert "hot: error: no design run in" in capsys.readouterr().err


def test_the_demo_executes_its_design_on_the_arm(tmp_path, capsys):
    """The demo's last step, on a stored reference design (its search is too long for a test)."""
    from hot_core.commands.demo import execute_on_arm
    from task_path import any_simulated_task, stored_design
    task = any_simulated_task()
    r = execute_on_arm(stored_design(task), tmp_path)
    assert r["refused"] is False and r["success"] is True, r.get("reasons")
    assert json.loads((tmp_path / "execution_report.json").read_text())["milestones"] == len(load_task(task).milestones)
    assert "arm execution: success=True" in capsys.readouterr().out


def test_a_refused_structure_is_infeasible_evidence_not_silence():
    """A structure refused before simulation (validate's "design: ...", the space's unrealizable
    terminals) is a verdict on that terminal: the searcher gets an infeasible outcome (category 0);
    a crash or a timeout stays an invalid one (no evidence)."""
    refused = [{"valid": False, "reason": "design: body 3 (panel): touches the rest of the tool only along edges"},
               {"valid": False, "reason": "structure.unrealizable: no construction of this terminal has actual docks"}]
    for r in refused:
        o, why = DesignRun._outcome(None, r)
        assert o.valid and not o.feasible and o.milestones == 0 and why == ""
    o, why = DesignRun._outcome(None, {"valid": False, "reason": "timed out after 120 s; worker killed and replaced"})
    assert not o.valid and why.startswith("timed out")
