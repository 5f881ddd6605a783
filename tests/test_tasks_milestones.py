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


def test_torque_reference_optimizes_to_success_quickly():
    ev = evaluate("torque_bolt", reference_design("torque_bolt"), optimizer="cma", seed=1)
    assert ev.valid and ev.feasible and ev.success
    assert ev.milestones == ev.milestones_total == 3
    assert ev.core_seconds < 10.0
    assert len(ev.trajectory["t"]) == len(ev.trajectory["position"]) == len(ev.trajectory["quaternion"])
    q = np.asarray(ev.trajectory["quaternion"])
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-6)


def test_turn_without_a_jaw_fails():
    """A single cube on the end cap cannot grip the bolt head: it must not reach 'turn'."""
    from hot_core.geometry import Body, Group, ToolGeometry
    handle = Body("handle", np.zeros(3), np.array([0.0045, 0.04, 0.0045]), np.eye(3), -1, None, False)
    cube = Body("cube", np.array([0.0, -0.0505, 0.0]), np.full(3, 0.0105), np.eye(3), 0, 0, True)
    g = ToolGeometry("roll", (handle, cube), (Group("torque", 1, (1,), np.array([0.0, -0.061, 0.0])),))
    ev = evaluate("torque_bolt", g, optimizer="cma", seed=0, budget_steps=192000)
    assert ev.valid
    assert not ev.success
    assert ev.milestones < 3


def test_a_held_gate_looks_back_over_its_window():
    """optimizer.gate_hold_s: TorqueBolt's engage gate must already hold over the stage's last
    50 ms. The stored action (optimized with it) passes with and without the hold; asked to hold
    over the whole engage stage it fails, because the jaw starts 10 mm off the head."""
    out, tr, sim, tk = replay("torque_bolt", reference_design("torque_bolt"), STORED["torque_bolt"]["values"])
    engage = [s.name for s in tk.stages].index("engage")
    assert tk.gate_hold_s == {"engage": 0.05}
    assert tk.stage_gate(engage, tr, 0)[0]
    tk.gate_hold_s = {}
    assert tk.stage_gate(engage, tr, 0)[0]
    st = tk.stages[engage]
    tk.gate_hold_s = {"engage": float(sim.knot_steps[st.k1] - sim.knot_steps[st.k0 - 1]) * sim.dt}
    assert not tk.stage_gate(engage, tr, 0)[0]
    assert tk._hold_shift == 0                  # the look-back leaves the outcome's indexing alone
    assert tk.outcome(tr).success
    # a stage's starting knot indexes the step before the trace (-1; windows add 1 to it)
    assert tk.knot_index(tk.stages[0].k0 - 1, 0) == -1


@pytest.mark.parametrize("hold,msg", [({"engagement": 0.05}, "names no milestone"), ({"engage": -1}, "seconds >= 0")])
def test_a_malformed_gate_hold_names_its_key(hold, msg):
    from hot_core.errors import ConfigError
    from hot_core.evaluate import _setup
    from hot_core.tasks import load_task
    from hot_core.validate import validated_geometry
    opt = dict(load_task("torque_bolt").config()["optimizer"], gate_hold_s=hold)
    with pytest.raises(ConfigError, match=f"optimizer.gate_hold_s.{list(hold)[0]}.*{msg}"):
        _setup("torque_bolt", validated_geometry(load_task("torque_bolt"), reference_design("torque_bolt")), overrides={"optimizer": opt})
