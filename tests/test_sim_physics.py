"""Simulator honesty: divergence is invalid (not a crash), initial overlap with the
scene is infeasible, a self-overlapping tool is refused before simulation, contact sensors agree with MuJoCo's contact list
(each task's own: tests/tasks/)."""
import numpy as np
import pytest
from task_path import TASKS, any_simulated_task, need_simulated, stored_action

from hot_core.tasks import reference_design
from hot_core.evaluate import evaluate, replay
from hot_core.geometry import Body, Group, ToolGeometry
from hot_core.tasks import load_task

TASK = any_simulated_task()   # one function group: the self-overlap test names it


def test_exploding_model_is_reported_invalid():
    # a drive far too stiff for the step and without its force limit diverges within steps
    boom = {"drive": {"slide": {"armature": 1e-4, "kp": 1e9, "kv": 0.0}, "hinge": {"armature": 1e-9, "kp": 1e6, "kv": 0.0}}}
    ev = evaluate(TASK, reference_design(TASK), optimizer="cma", seed=0, budget_steps=48000, overrides=boom)
    assert ev.valid is False
    assert not ev.success
    assert ev.reason


@pytest.mark.parametrize("task", TASKS)
def test_contact_sensor_matches_contact_list(task):
    need_simulated(task)
    _, tr, sim, tk = replay(task, reference_design(task), stored_action(task))
    tr2, pen, names = sim.certify_run(np.asarray(stored_action(task)))
    touched = 0.0
    for body in tk.b.contact_sensor:
        if body not in names:
            continue
        sensed = tk.penetration(tr, body)[0]
        listed = pen[:, names.index(body)]
        touched = max(touched, listed.max())
        assert np.allclose(sensed, listed, atol=1e-9), body
    assert touched > 0.0               # the tool really touches the scene
    assert np.allclose(tr.qpos[0], tr2.qpos[0], atol=1e-9)   # C rollout and Python stepping agree






def test_water_callback_runs_in_c_when_a_compiler_exists():
    import shutil
    from hot_core.sim import passive as water
    if shutil.which("gcc") is None:
        return
    assert water.install() == "c"


def test_self_overlapping_tool_is_refused():
    handle = Body("handle", np.zeros(3), np.array([0.0045, 0.04, 0.0045]), np.eye(3), -1, None, False)
    a = Body("cube", np.array([0.0, -0.0505, 0.0]), np.full(3, 0.0105), np.eye(3), 0, None, False)
    b = Body("cube", np.array([0.0, -0.0505, 0.01]), np.full(3, 0.0105), np.eye(3), 0, 0, True)   # half inside a
    g = ToolGeometry("roll", (handle, a, b), (Group(load_task(TASK).functions[0], 2, (2,), np.array([0.0, -0.061, 0.01])),))
    ev = evaluate(TASK, g)
    assert not ev.valid and not ev.feasible
    assert ev.reason == "design: body 1 (cube) and body 2 (cube) overlap by 11.000 mm (parts may touch, never overlap)"
