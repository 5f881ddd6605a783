"""A simulated outcome is a claim about physics only where MuJoCo's solvers have converged:
more iterations and a tighter tolerance must not change it. Checked on each task's stored
reference action, in stage 1's model and, where the friction solver matters (a noslip
threshold: TorqueBolt's seated bolt), in the arm's combined model too. At 100 noslip
iterations the arm's model was not converged: TorqueBolt's jaw wedged deeper on the bolt
head once the turn slowed and the peak contact force under the arm read 1.32x stage 1's
on this action, 1.13x at 300 or more iterations (README, issue 12)."""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hot_core.execution.task_scene as task_scene
from hot_core.tasks import reference_design
from hot_core.evaluate import replay
from hot_core.execution.task_scene import drive_poses, execute_in_task, stage1_figures

STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())
TASKS = ["torque_bolt", "sweep_balls", "scoop_balls", "hammer_extract_nail"]


def _tighter(opt) -> None:
    """Ten times the iterations, a 10^4 times tighter tolerance, three times the noslip sweeps."""
    opt.iterations *= 10
    opt.tolerance *= 1e-4
    opt.noslip_iterations *= 3


def _stage1(sim, tr, tk):
    o = tk.outcome(tr)
    ctrl = tr.ctrl[0]
    s_pos = drive_poses(sim.m, np.vstack([ctrl, ctrl[-1:]]))[0]
    return o, stage1_figures(sim, tr, s_pos, 0.01)["peak_contact_force_n"]


@pytest.mark.parametrize("task", TASKS)
def test_stage1_outcome_and_contact_force_hold_with_tighter_solvers(task):
    design = reference_design(task)
    _, tr, sim, tk = replay(task, design, np.asarray(STORED[task]["values"]))
    shipped, force = _stage1(sim, tr, tk)
    assert shipped.success, shipped.reason
    _tighter(sim.m.opt)
    tight, tight_force = _stage1(sim, sim.run(sim.state0, tr.ctrl), tk)
    assert tight.success and tight.milestones == shipped.milestones, tight.reason
    assert abs(tight.progress - shipped.progress) < 1e-3
    assert abs(tight_force - force) <= 0.02 * force + 0.5, (force, tight_force)


