"""The Design document carries the optimized action, the handle's trajectory and the
evaluation record, and survives a JSON round trip that replays to the same outcome."""
import json

import numpy as np

from hot_core.commands.evaluate import attach
from hot_core.design import Design
from hot_core.tasks import reference_design
from hot_core.evaluate import evaluate, replay
from hot_core.tasks import load_task
from task_path import any_simulated_task

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path


def test_design_round_trip_with_action_and_trajectory(tmp_path):
    d = reference_design(TASK)
    ev = evaluate(TASK, d, seed=0)
    assert ev.success
    attach(d, ev)
    path = tmp_path / "reference.design.json"
    d.to_json(path)
    back = Design.from_json(path)
    assert back.action == json.loads(json.dumps(d.action))
    assert back.trajectory["t"] == d.trajectory["t"]
    assert np.allclose(back.trajectory["position"], d.trajectory["position"])
    total = len(load_task(TASK).milestones)
    assert back.evaluation["milestones"] == total and back.evaluation["success"] is True
    out, tr, sim, tk = replay(TASK, back, back.action)
    assert out.success and out.milestones == total
    # the stored trajectory is the replayed handle path (100 Hz)
    path_again = sim.handle_path(tr, 0, max(1, int(round(0.01 / sim.dt))))
    assert np.allclose(path_again["position"], back.trajectory["position"], atol=1e-6)
    assert np.asarray(back.trajectory["quaternion"]).shape[1] == 4


def test_evaluation_is_deterministic_for_a_seed():
    # the zero start: the search itself (not a first guess that passes at once) must repeat
    a = evaluate(TASK, reference_design(TASK), optimizer="cma", seed=3, start="zero")
    b = evaluate(TASK, reference_design(TASK), optimizer="cma", seed=3, start="zero")
    assert a.action["values"] == b.action["values"]
    assert a.milestones == b.milestones and a.loss == b.loss


def test_bad_optimizer_name_is_a_clear_error():
    import pytest
    with pytest.raises(ValueError, match="optimizer"):
        evaluate(TASK, reference_design(TASK), optimizer="adam")


def test_the_handle_path_runs_to_the_horizon_and_ends_at_the_final_state():
    import mujoco
    d = reference_design(TASK)
    ev = evaluate(TASK, d, seed=1)
    out, tr, sim, tk = replay(TASK, d, ev.action)
    path = sim.handle_path(tr, 0, 5)
    t = np.asarray(path["t"])
    assert np.isclose(t[-1], sim.nstep * sim.dt) and np.allclose(np.diff(t), 5 * sim.dt)
    # the last pose is the tool's pose after the last step (its body frame, from the final qpos)
    m = sim.m
    data = mujoco.MjData(m)
    data.qpos[:] = tr.qpos[0, -1]
    mujoco.mj_kinematics(m, data)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "handle_centre")
    assert np.allclose(path["position"][-1], data.site_xpos[site], atol=1e-6)
