"""Task physics every task shares (each task's own, its nails, its bolt, its water:
tests/tasks/test_NAME.py): a tool-scene contact uses the friction the config states, and the
optimizer's settings are checked. On every simulated task on the task path."""
import mujoco
import pytest

from task_path import TASKS, any_simulated_task, need_simulated

from hot_core.tasks import reference_design
from hot_core.evaluate import _setup
from hot_core.sim.scene import build_model
from hot_core.tasks import load_task




@pytest.mark.parametrize("task", TASKS)
def test_tool_scene_contacts_use_the_configured_tool_friction(task):
    need_simulated(task)
    built = build_model(load_task(task), reference_design(task).geometry())
    m = built.model
    tool_mu = float(load_task(task).config()["sim"]["tool_friction"][0])
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == built.tool_body:
            assert m.geom_contype[g] != 0, "every part of the tool collides, the handle included"
            assert m.geom_friction[g][0] == pytest.approx(tool_mu)
            scene = [h for h in range(m.ngeom) if m.geom_bodyid[h] != built.tool_body and m.geom_conaffinity[h] & 2]
            # no tie with a scene geom the tool touches: a tie would take the larger friction; the
            # tool outranks the scene except where a scene geom says otherwise (smooth steel shanks)
            for h in scene:
                assert m.geom_priority[h] != m.geom_priority[g], mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, h)


def test_a_stage_guess_ramp_from_must_be_a_known_value():
    from hot_core.errors import ConfigError
    from hot_core.optimize.stage1 import optimize
    name = any_simulated_task()
    built, sim, tk = _setup(name, reference_design(name).geometry())
    tk.cfg = dict(tk.cfg, optimizer=dict(tk.cfg["optimizer"], ramp_from="elsewhere"))
    with pytest.raises(ConfigError, match="optimizer.ramp_from"):
        optimize(tk, sim, budget_steps=10000)


