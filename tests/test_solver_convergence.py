"""A simulated outcome is a claim about physics only where MuJoCo's solvers have converged:
more iterations and a tighter tolerance must not change it. Checked on each task's stored
reference action in stage 1's model, on every simulated task on the task path; where the
friction solver matters in the arm's combined model too (the bolt task's seated bolt: its own
test in tests/tasks/). At 100 noslip iterations the arm's model was not converged: the bolt
task's jaw wedged deeper on the bolt head once the turn slowed and the peak contact force under
the arm read 1.32x stage 1's on this action, 1.13x at 300 or more iterations (README "What the simulator promised")."""
import numpy as np
import pytest
from sim_helpers import tighter
from task_path import TASKS, need_simulated, stored_action

from hot_core.tasks import reference_design
from hot_core.evaluate import replay
from hot_core.execution.figures import stage1_figures
from hot_core.execution.wrist import drive_poses



def _stage1(sim, tr, tk):
    o = tk.outcome(tr)
    ctrl = tr.ctrl[0]
    s_pos = drive_poses(sim.m, np.vstack([ctrl, ctrl[-1:]]))[0]
    return o, stage1_figures(sim, tr, s_pos, 0.01)["peak_contact_force_n"]


@pytest.mark.parametrize("task", TASKS)
def test_stage1_outcome_and_contact_force_hold_with_tighter_solvers(task):
    need_simulated(task)
    design = reference_design(task)
    _, tr, sim, tk = replay(task, design, np.asarray(stored_action(task)))
    shipped, force = _stage1(sim, tr, tk)
    assert shipped.success, shipped.reason
    tighter(sim.m.opt)
    tight, tight_force = _stage1(sim, sim.run(sim.state0, tr.ctrl), tk)
    assert tight.success and tight.milestones == shipped.milestones, tight.reason
    assert abs(tight.progress - shipped.progress) < 1e-3
    assert abs(tight_force - force) <= 0.02 * force + 0.5, (force, tight_force)


