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


# ---- stored actions (tests/test_tasks_reference_actions.json, keyed by task: data that
# tests/make_reference_actions.py regenerates) ----

STORED_FILE = __import__("pathlib").Path(__file__).with_name("test_tasks_reference_actions.json")


def stored_action(name: str) -> list:
    """The stored stage-1 action of a task's reference tool (a certified success), or skip."""
    import json
    stored = json.loads(STORED_FILE.read_text())
    task = load_task(name)
    entry = stored.get(name)
    if entry is None:
        pytest.skip(f"no stored action for {name} in {STORED_FILE.name} (tests/make_reference_actions.py {name})")
    knots = int(task.cfg["action"]["knots"])
    if len(entry["values"]) != knots:
        pytest.fail(f"the stored action of {name} has {len(entry['values'])} knots, its YAML {knots}: stale, "
                    f"regenerate it (tests/make_reference_actions.py {name})")
    return entry["values"]


def stored_design(name: str):
    """The reference tool with its stored action (no trajectory: the executor replays it)."""
    d = load_task(name).reference_design()
    d.action = {"values": stored_action(name)}
    return d


def still_design(name: str):
    """The reference tool held at its start pose for the task's horizon (a replayed trajectory)."""
    import numpy as np
    from hot_core.evaluate import replay
    d = load_task(name).reference_design()
    knots = int(load_task(name).cfg["action"]["knots"])
    _, tr, sim, _ = replay(name, d, np.zeros((knots, 4)))
    path = sim.handle_path(tr, 0, 5)
    n = len(path["t"])
    d.trajectory = {"t": path["t"], "position": [path["position"][0]] * n, "quaternion": [path["quaternion"][0]] * n}
    return d


def colliding_design(name: str):
    """The task's reference tool held 1 cm above its ground at the mount's x, y: the arm's wrist
    must go through the ground to hold it there, from any base placement."""
    import numpy as np
    d = load_task(name).reference_design()
    cfg = load_task(name).cfg
    gz, x0, q0 = float(cfg["scene"]["ground_z"]), cfg["mount"]["root_pos"], cfg["mount"]["handle_quat"]
    n = 20
    d.trajectory = {"t": np.linspace(0.0, 1.0, n).tolist(), "position": [[x0[0], x0[1], gz + 0.01]] * n,
                    "quaternion": [q0] * n}
    return d
