"""Task milestones on fixed trajectories: a tool that never moves, and the
reference tools replaying a stored optimized action (tests/test_tasks_reference_actions.json)."""
import json
from pathlib import Path

import numpy as np
import pytest

from hot_core.tasks import reference_design
from hot_core.evaluate import evaluate, replay

TASKS = ["torque_bolt", "sweep_balls", "scoop_balls", "hammer_extract_nail"]
STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())


@pytest.mark.parametrize("task", TASKS)
def test_tool_that_never_moves_reaches_no_real_milestone(task):
    out, tr, sim, tk = replay(task, reference_design(task), np.zeros((sim_knots(task), 4)))
    assert tr.valid[0]
    assert not out.success
    if task == "torque_bolt":
        # the reference mount holds the jaw exactly at the pre-engage point, so 'align'
        # holds at rest by construction (the reference calibration: 99.5 % reach it);
        # engaging and turning need motion
        assert out.milestones == 1
        # engage's progress (1 - distance / 13 mm): the jaw is still 13 mm off the head
        assert out.details["engage"] < 0.1
    else:
        assert out.milestones == 0
    assert 0.0 <= out.progress <= 1.0


def sim_knots(task):
    from hot_core.tasks import load_task
    return int(load_task(task).config()["action"]["knots"])


@pytest.mark.parametrize("task", TASKS)
def test_reference_tool_with_stored_action_reaches_every_milestone(task):
    out, tr, sim, tk = replay(task, reference_design(task), STORED[task]["values"])
    assert tr.valid[0]
    assert out.feasible
    assert out.milestones == tk.milestones_total
    assert out.success
    # certified at the 2 ms step with shallow contact at the check instants
    assert sim.dt <= 0.002
    assert out.details["max_penetration_m"] <= tk.thr("severe_penetration")


@pytest.mark.parametrize("hold,msg", [({"engagement": 0.05}, "names no milestone"), ({"engage": -1}, "seconds >= 0")])
def test_a_malformed_gate_hold_names_its_key(hold, msg):
    from hot_core.errors import ConfigError
    from hot_core.evaluate import _setup
    from hot_core.tasks import load_task
    from hot_core.validate import validated_geometry
    opt = dict(load_task("torque_bolt").config()["optimizer"], gate_hold_s=hold)
    with pytest.raises(ConfigError, match=f"optimizer.gate_hold_s.{list(hold)[0]}.*{msg}"):
        _setup("torque_bolt", validated_geometry(load_task("torque_bolt"), reference_design("torque_bolt")), overrides={"optimizer": opt})
