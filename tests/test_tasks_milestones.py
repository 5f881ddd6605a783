"""Task milestones on fixed trajectories, on every simulated task on the task path: a tool that
never moves succeeds at nothing, and the reference tool replaying its stored optimized action
(tests/test_tasks_reference_actions.json) reaches every milestone; the penetration verdict and
the optimizer's gate settings, shared by every task's rules."""
import dataclasses

import numpy as np
import pytest
from task_path import TASKS, any_simulated_task, need_simulated, stored_action

from hot_core.errors import ConfigError
from hot_core.evaluate import _setup, replay
from hot_core.tasks import load_task
from hot_core.validate import validated_geometry


@pytest.mark.parametrize("name", TASKS)
def test_tool_that_never_moves_succeeds_at_nothing(name):
    """At most the milestones the mount holds by construction (tests/tasks/ say which), never
    the last one."""
    task = need_simulated(name)
    out, tr, sim, tk = replay(task, task.reference_design(), np.zeros((int(task.cfg["action"]["knots"]), 4)))
    assert tr.valid[0]
    assert not out.success and out.milestones < tk.milestones_total
    assert 0.0 <= out.progress <= 1.0


@pytest.mark.parametrize("name", TASKS)
def test_reference_tool_with_stored_action_reaches_every_milestone(name):
    task = need_simulated(name)
    out, tr, sim, tk = replay(task, task.reference_design(), stored_action(name))
    assert tr.valid[0]
    assert out.feasible
    assert out.milestones == tk.milestones_total
    assert out.success
    # certified at the 2 ms step with shallow contact at every step
    assert sim.dt <= 0.002
    assert out.details["max_penetration_m"] <= tk.thr("max_penetration")


@pytest.mark.parametrize("name", TASKS)
def test_the_penetration_verdict_reads_the_deepest_overlap_of_the_whole_rollout(name):
    """Rules.penetration_verdict, shared by every task: within max_penetration at every step a
    success may stand; deeper, it is not reached; deeper than severe_penetration, infeasible."""
    task = need_simulated(name)
    out, tr, sim, tk = replay(task, task.reference_design(), np.zeros((int(task.cfg["action"]["knots"]), 4)))
    ok, within, why, det = tk.penetration_verdict(tr)
    assert ok and within and why == "" and det["max_penetration_m"] <= tk.thr("max_penetration")
    contact = next(iter(tk.b.contact_sensor))       # a scene body (or the world) the tool is watched against
    a = tk.b.contact_sensor[contact]
    for depth, feasible, holds in ((0.5 * (tk.thr("max_penetration") + tk.thr("severe_penetration")), True, False),
                                   (1.5 * tk.thr("severe_penetration"), False, False)):
        deep = tr.sensor.copy()
        deep[0, 10, a], deep[0, 10, a + 1] = 1.0, -depth
        tr2 = dataclasses.replace(tr, sensor=deep, gripper_pen=None)
        ok, within, why, det = tk.penetration_verdict(tr2)
        assert (ok, within) == (feasible, holds), why
        assert det["max_penetration_m"] == pytest.approx(depth)
        assert ("severe overlap" if not feasible else "penetration:") in why


@pytest.mark.parametrize("hold,msg", [({"no_such_milestone": 0.05}, "names no milestone"), (None, "seconds >= 0")])
def test_a_malformed_gate_hold_names_its_key(hold, msg):
    name = any_simulated_task()
    task = load_task(name)
    hold = hold or {task.milestones[0]: -1}
    opt = dict(task.config()["optimizer"], gate_hold_s=hold)
    with pytest.raises(ConfigError, match=f"optimizer.gate_hold_s.{list(hold)[0]}.*{msg}"):
        _setup(name, validated_geometry(task, task.reference_design()), overrides={"optimizer": opt})
