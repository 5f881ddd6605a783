"""Stage 1's start (an ablation option): 'kinematic' begins each stage at the task's IK target
or scripted guess, 'zero' at holding the previous pose; the Design records which."""
import numpy as np
import pytest
from task_path import any_simulated_task

from hot_core.tasks import reference_design
from hot_core.evaluate import _setup, evaluate
from hot_core.optimize.stage1 import _ik_start, _Problem, optimize


def test_the_zero_start_holds_the_pose_where_the_kinematic_one_moves_to_the_target():
    name = any_simulated_task()
    _, sim, tk = _setup(name, reference_design(name).geometry())
    x = np.zeros((sim.K, 4))
    zero = _ik_start(_Problem(tk, sim, x, 0, "zero"))
    kinematic = _ik_start(_Problem(tk, sim, x, 0, "kinematic"))
    assert np.allclose(zero, 0.0)                   # hold the start pose
    assert np.abs(kinematic).max() > 0.05           # a ramp toward the first stage's target
    with pytest.raises(ValueError, match="start"):
        optimize(tk, sim, start="bogus")


def test_evaluate_records_its_start():
    name = any_simulated_task()
    ev = evaluate(name, reference_design(name), seed=0, start="zero", budget_steps=96000)
    assert ev.valid and ev.details["start"] == "zero"
    assert evaluate(name, reference_design(name), seed=0, budget_steps=96000).details["start"] == "kinematic"
