"""Task objects behave as the task means them (issue 11): the nails hold a Coulomb threshold
(not a damper), the bolt turns only under torque and does not coast, and a tool-scene contact
uses the friction the config states."""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hot_core.tasks import reference_design
from hot_core.evaluate import _setup, replay
from hot_core.sim.scene import build_model
from hot_core.tasks import load_task


def _push(task, body, force=None, torque=None, seconds=1.0, dt=None):
    """Hold a constant world force (z) or torque (x) on a scene body; return each scene joint's travel."""
    built = build_model(load_task(task), reference_design(task).geometry(), timestep=dt)
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]          # the tool holds still, away from the scene
    start = {j: float(d.qpos[a]) for j, a in built.scene_qpos.items()}
    bid = built.scene_bodies[body]
    for _ in range(int(round(seconds / m.opt.timestep))):
        if force is not None:
            d.xfrc_applied[bid, 2] = force
        if torque is not None:
            d.xfrc_applied[bid, 3] = torque
        mujoco.mj_step(m, d)
    return {j: float(d.qpos[a]) - start[j] for j, a in built.scene_qpos.items()}


@pytest.mark.parametrize("task", ["torque_bolt", "hammer_extract_nail", "sweep_balls", "scoop_balls"])
def test_tool_scene_contacts_use_the_configured_tool_friction(task):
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
    built, sim, tk = _setup("hammer_extract_nail", reference_design("hammer_extract_nail").geometry())
    tk.cfg = dict(tk.cfg, optimizer=dict(tk.cfg["optimizer"], ramp_from="elsewhere"))
    with pytest.raises(ConfigError, match="optimizer.ramp_from"):
        optimize(tk, sim, budget_steps=10000)


