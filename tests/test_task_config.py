"""One place per task: its YAML holds the reference tool and the milestone count the search uses,
and validates against the schema; one function names the file; optimizers sit behind one
registry that every simulated task configures. On every task on the task path."""
from __future__ import annotations

import copy

import pytest
import yaml
from task_path import TASKS, any_simulated_task, need_reference, need_simulated

import hot_core
from hot_core import task_yaml_path
from hot_core.errors import ConfigError, UnknownTask
from hot_core.optimize import OPTIMIZERS, optimizer_names, stage_optimizer
from hot_core.search.config import stages_for
from hot_core.tasks import load_task, reference_design, schema, task_names


@pytest.mark.parametrize("name", TASKS)
def test_the_task_file_validates_against_the_schema(name):
    path = task_yaml_path(name)
    raw = yaml.safe_load(path.read_text())
    assert schema.validate(raw, path) is raw
    task = load_task(name)
    assert task.name == name == path.stem and task.path == path
    if task.simulated:
        assert task.rules is task.rules          # its rules module loads, once, and names what it reads
        for section, keys in (("thresholds", task.rules.THRESHOLDS), ("loss", task.rules.LOSS)):
            assert set(keys) <= set(task.cfg[section])


@pytest.mark.parametrize("name", TASKS)
def test_reference_tool_is_the_task_yamls(name):
    need_reference(name)
    raw = yaml.safe_load(task_yaml_path(name).read_text())
    assert reference_design(name).structure == raw["reference_tool"]


def _task_copy(tmp_path, task, edit):
    raw = yaml.safe_load(task_yaml_path(task).read_text())
    edit(raw)
    p = tmp_path / f"{task}.yaml"   # a task file is named after its task
    p.write_text(yaml.safe_dump(raw))
    module = load_task(task)._module_spec()[2]
    if module is not None:          # a rules module beside the YAML goes along with it
        (tmp_path / module.name).write_text(module.read_text())
    return p


def test_a_malformed_or_illegal_reference_tool_names_the_key(tmp_path):
    name = any_simulated_task()
    p = _task_copy(tmp_path, name, lambda r: r["reference_tool"]["links"][0].pop("facing"))
    with pytest.raises(ValueError, match=r"reference_tool\.links\[0\]\.facing: missing"):
        reference_design(str(p))
    p = _task_copy(tmp_path, name, lambda r: r["reference_tool"]["links"][0].update(parent_face=2))
    with pytest.raises(ConfigError, match=r"reference_tool: design: grammar: link 1: handle has no free out-dock face 2"):
        reference_design(str(p))
    p = _task_copy(tmp_path, name, lambda r: r.pop("reference_tool"))
    with pytest.raises(ValueError, match="has no reference_tool section"):
        reference_design(str(p))


@pytest.mark.parametrize("name", TASKS)
def test_search_stages_are_the_milestone_count(name):
    assert stages_for(load_task(name)) == len(load_task(name).config()["milestones"])


def test_a_new_task_gets_its_milestone_count_without_a_search_yaml_entry(tmp_path, monkeypatch):
    (tmp_path / "tasks").mkdir()
    four = copy.deepcopy(load_task(any_simulated_task()).config())
    four["name"] = "four_steps"
    four["milestones"] = [{"name": f"m{i}", "end_knot": i + 1} for i in range(4)]
    (tmp_path / "tasks" / "four_steps.yaml").write_text(yaml.safe_dump(four))
    (tmp_path / "tasks" / "no_milestones.yaml").write_text(yaml.safe_dump({"name": "no_milestones"}))
    monkeypatch.setattr(hot_core, "config_dir", lambda: tmp_path)
    assert stages_for(load_task("four_steps")) == 4
    with pytest.raises(ConfigError, match=r"no_milestones\.yaml: grammar: missing"):
        load_task("no_milestones")


def test_unknown_task_names_the_known_ones():
    with pytest.raises(UnknownTask, match="unknown task 'no_such_task'.*" + ".*".join(task_names())) as exc:
        task_yaml_path("no_such_task")
    assert isinstance(exc.value, ValueError) and isinstance(exc.value, FileNotFoundError)
    assert not task_yaml_path("no_such_task", must_exist=False).exists()


def test_optimizers_come_from_one_registry():
    from hot_core.cli import build_parser
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    evaluate_opt = next(a for a in sub.choices["evaluate"]._actions if a.dest == "optimizer")
    assert list(evaluate_opt.choices) == optimizer_names() == list(OPTIMIZERS)
    bench_sub = next(a for a in sub.choices["bench"]._actions if isinstance(a.choices, dict))
    bench_opt = next(a for a in bench_sub.choices["evaluate"]._actions if a.dest == "optimizer")
    assert list(bench_opt.choices) == [*optimizer_names(), "all"]
    for name in optimizer_names():
        assert callable(stage_optimizer(name).load())
    with pytest.raises(ValueError, match="optimizer must be one of cma, trust_region, got 'sgd'"):
        stage_optimizer("sgd")


@pytest.mark.parametrize("name", TASKS)
def test_every_registered_optimizer_is_configured(name):
    """Every simulated task's YAML configures every registered optimizer (its per-stage count)."""
    task = need_simulated(name)
    for opt in optimizer_names():
        steps = task.config()["optimizer"][opt][stage_optimizer(opt).steps_key]
        assert len(steps) in (1, len(task.milestones)), (opt, steps)
