"""The tasks the generic tests run on, taken from the task path and never named: every task
hot_core.tasks.task_names() finds (config/tasks, then $HOT_TASK_PATH, where tests/conftest.py
adds tests/fixtures/tasks). A task dropped into either is covered by every generic test with no
test edited. A generic test parametrizes over TASKS and skips, saying why, the tasks it cannot
apply to (need_simulated, need_reference, need_oracle); a test of generic machinery that needs
one real task takes any_simulated_task()."""
from __future__ import annotations

import pytest

from hot_core.tasks import load_task, task_names

TASKS = task_names()


def simulated_tasks() -> list[str]:
    """The tasks with physics (a scene and a rules module), in task-path order."""
    return [n for n in TASKS if load_task(n).simulated]


def need_simulated(name: str):
    """The Task, or skip: a grammar-only fixture (no scene, no rules) has nothing to simulate."""
    task = load_task(name)
    if not task.simulated:
        pytest.skip(f"{name} is a grammar-only task (no scene and no rules): nothing to simulate")
    return task


def need_reference(name: str):
    """The Task, or skip: a task without a reference_tool section has no reference tool to check."""
    task = load_task(name)
    if "reference_tool" not in task.cfg:
        pytest.skip(f"{name} has no reference_tool section")
    return task


def need_oracle(name: str):
    """The Task, or skip: only a task with an `oracle:` section has a geometric oracle."""
    task = need_simulated(name)
    if "oracle" not in task.cfg:
        pytest.skip(f"{name} has no oracle section: no geometric oracle to check")
    return task


def rollout_steps(name: str) -> int:
    cfg = load_task(name).cfg
    return int(round(float(cfg["action"]["horizon_s"]) / float(cfg["sim"]["timestep"])))


def any_simulated_task() -> str:
    """The one simulated task a test of generic machinery (a design run, the executor, the CLI)
    runs on, by a fixed rule: the one whose rollouts are cheapest (the fewest optimization steps
    per rollout, action.horizon_s / sim.timestep; then the smallest stage-1 budget, then the
    name). With tests/fixtures/tasks on the task path that is the fixture pull_back (600 steps).
    Its reference tool must succeed in stage 1, as every task's does."""
    found = [n for n in simulated_tasks() if "reference_tool" in load_task(n).cfg]
    if not found:
        pytest.skip("no simulated task with a reference tool on the task path")
    return min(found, key=lambda n: (rollout_steps(n), sum(load_task(n).cfg["optimizer"]["stage_budget_steps"]), n))
