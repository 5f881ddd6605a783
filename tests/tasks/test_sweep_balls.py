"""SweepBalls' own physics and rules (config/tasks/sweep_balls.yaml, hot_core/tasks/sweep_balls.py):
its gate margins, its geometric oracle, its stored reference action under the arm. The generic
tests run on it too (tests/task_path.py); these are the ones that only it has."""
import numpy as np
import pytest
from sim_helpers import boxes, kept_under_arm, within_wrist
from task_path import stored_design, still_design

from hot_core.arm import synthetic
from hot_core.arm import execute_plan, plan_trajectory
from hot_core.design import Design
from hot_core.evaluate import _setup, evaluate
from hot_core.execution.task_scene import execute_in_task
from hot_core.tasks import load_task, reference_design
from hot_core.tasks.sweep_balls import geometric_outcome
from hot_core.validate import check_tool, grammar_groups

TASK = "sweep_balls"


@pytest.fixture(scope="module")
def sweep():
    built, sim, tk = _setup(TASK, reference_design(TASK).geometry())
    assert sim.envelope is not None, "config/tasks/sweep_balls.yaml declares action.envelope"
    return sim, tk


def test_the_reference_keeps_its_success_under_the_arm_at_close_to_its_own_timing():
    """The arm keeps every milestone within its tracking and limit bars; and with its drive envelope
    (action.envelope) the arm follows the designed motion at close to the design's own timing,
    not several times slower."""
    r = kept_under_arm(TASK, stored_design(TASK))
    assert r["time_stretch"] < 2.0


def test_stage_1_pushes_no_harder_than_the_arm_wrist():
    """At 40 N the arm met the balls with less than stage 1 had and lost 3 of 29 successes on
    seeds 0-31; at 25 N none."""
    within_wrist(TASK)


def test_a_tool_that_stays_put_reaches_no_milestone_under_the_arm():
    r = execute_in_task(TASK, still_design(TASK))
    assert r["refused"] is False and r["execution_ok"] is True
    assert r["success"] is False and r["task_success"] is False
    assert r["milestones"] == 0


def test_one_panel_on_a_side_face_fails_in_simulation():
    """The reference is one panel on the end cap; on a side face it sweeps nothing into the pan."""
    s = {"rotation_mode": "pitch", "links": [{"asset": "panel", "parent": 0, "parent_face": 0, "parent_dock": 0,
                                              "child_face": 0, "child_dock": 0, "facing": 0, "starts_group": True}],
         "groups": []}
    s["groups"] = grammar_groups(s, load_task(TASK).grammar().tg.functions)
    d = Design(task=TASK, structure=s)
    assert check_tool(load_task(TASK), d)[1] == ""
    ev = evaluate(TASK, d, seed=0)
    assert ev.valid and not ev.success


def test_gate_margin_makes_the_optimizer_gate_stricter_than_the_milestone(sweep):
    """Balls just past the goal line reach the milestone but not the optimizer's gate."""
    sim, tk = sweep
    assert tk.gate_margin.get("depth_min", 0) > 0
    X = np.zeros((1, sim.K, 4))
    tr = sim.rollout_action(X)
    b = tk.b
    j = tk.knot_index(tk.stages[0].k1, 0)
    goal = tk.thr("mouth_x") - tk.thr("depth_min")
    for name, dy in (("ball1", 0.005), ("ball2", -0.005)):
        q = b.scene_qpos[name]
        tr.qpos[0, j, q] = goal - 0.001                    # 1 mm past the line: inside the margin
        tr.qpos[0, j, q + 1] = dy
    ok, _ = tk._gate(tr, 0, 0)
    assert ok[0]                                           # the milestone itself is reached
    assert not tk.stage_gate(0, tr, 0)[0]                  # the optimizer wants 3 mm
    assert tk.thr("depth_min") == load_task(TASK).config()["thresholds"]["depth_min"]


def test_sweep_needs_a_wide_face_with_two_lips():
    c = load_task(TASK).cfg["oracle"]
    face = (-0.001, -0.080, -0.020, 0.001, -0.040, 0.020)       # a panel across both balls
    lip_m = (-0.041, -0.080, -0.022, -0.001, -0.040, -0.020)
    lip_p = (-0.041, -0.080, 0.020, -0.001, -0.040, 0.022)
    assert geometric_outcome(boxes("pitch", [face, lip_m, lip_p], [False, True, True]), c) == (3, 1.0)
    assert geometric_outcome(boxes("roll", [face, lip_m, lip_p], [False, True, True]), c) == (2, 0.999)
    ms, prog = geometric_outcome(boxes("pitch", [face, lip_m], [False, True]), c)
    assert ms == 2 and prog == pytest.approx(0.5)               # one lip of two
    narrow = (-0.001, -0.080, -0.008, 0.001, -0.040, 0.008)      # one ball wide, not two
    assert geometric_outcome(boxes("pitch", [narrow], [True]), c)[0] == 1
    dig = (-0.001, -0.090, -0.020, 0.001, -0.040, 0.020)         # into the table
    assert geometric_outcome(boxes("pitch", [dig], [True]), c) == (0, 0.0)


def test_planning_moves_the_base_when_the_first_placement_is_near_a_singularity():
    # this sweep, from the default placement, drives the wrist through q6 = 0;
    # planning keeps the clearest of its candidate placements instead
    from hot_core.arm import ArmIndex
    from hot_core.arm.ik import PathIK
    plan = plan_trajectory(synthetic.sweep(), reference_design("sweep_balls").geometry())
    solver = PathIK(plan.model, ArmIndex.of(plan.model, plan.cfg), plan.cfg)
    assert solver.clearance(plan.ik.q) > 0.3
    assert np.min(np.abs(plan.ik.q[:, 5])) > np.radians(6)
    r = execute_plan(plan)
    assert r.success and r.tracking_max_m < 1e-3
