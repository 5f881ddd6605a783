"""Arm replay in MuJoCo: tracking, limits, the scene hook and the observer."""
import json

import mujoco
import numpy as np
import pytest
from task_path import any_simulated_task

from hot_core.arm import execute_plan, plan_and_execute, plan_trajectory, synthetic
from hot_core.tasks import reference_design


@pytest.fixture(scope="module")
def circle_report():
    tool = reference_design(any_simulated_task()).geometry()
    return plan_and_execute(synthetic.circle(), tool)


def test_reachable_path_is_tracked_within_a_millimetre(circle_report):
    r = circle_report
    assert r.success, r.reasons
    assert r.tracking_rms_m <= 1e-3          # the tolerance is 2 mm, the aim 1 mm
    assert r.tracking_max_m <= 2e-3
    assert r.orientation_max_rad < np.radians(0.5)
    assert r.n_points == 401


def test_execution_stays_inside_every_limit(circle_report):
    r = circle_report
    assert r.limit_violations == 0 and not any(r.violations.values())
    assert min(r.joint_position_margin_rad) > 0
    assert min(r.velocity_margin) > 0 and min(r.acceleration_margin) >= 0
    assert min(r.jerk_margin) >= -1e-9       # ruckig runs jerk-limited phases right at the limit
    assert min(r.effort_margin) > 0 and r.effort_saturated_steps == 0
    # the executed joint trajectory itself, checked here rather than trusted
    cfg = r.plan.cfg
    q, qd = r.executed["q"], r.executed["qd"]
    assert np.all(q >= cfg.q_min) and np.all(q <= cfg.q_max)
    assert np.all(np.abs(qd) <= cfg.v_max)
    assert np.all(np.abs(r.executed["tau"]) <= cfg.effort + 1e-9)


def test_plan_is_quick_and_keeps_the_design_timing(circle_report):
    r = circle_report
    # target 0.2 s (hot bench arm); loose here because CI machines are shared
    assert r.plan_seconds < 0.6
    assert r.duration_s >= r.nominal_duration_s - 1e-9 and r.time_stretch < 1.1


def test_report_is_json_ready_with_the_plan_and_the_executed_trajectory(circle_report):
    full = json.loads(json.dumps(circle_report.as_dict(full=True)))
    for key in ("success", "tracking_rms_m", "limit_violations", "plan_seconds", "duration_s"):
        assert key in full
    assert len(full["timed_plan"]["t"]) == len(full["timed_plan"]["positions"])
    assert len(full["executed"]["q"][0]) == 7
    assert full["executed"]["t"][-1] >= full["duration_s"]


class CountingObserver:
    def __init__(self, ok=True):
        self.steps = 0
        self.ball_z = []
        self.ok = ok

    def __call__(self, model, data):
        self.steps += 1
        self.ball_z.append(float(data.body("scene/ball").xpos[2]))

    def summary(self):
        return {"success": self.ok, "steps": self.steps}


def scene(spec: mujoco.MjSpec):
    """A small task scene in the task world: a table far below the path and a ball resting on it."""
    world = spec.worldbody
    table = world.add_body(name="scene/table", pos=[0.0, 0.0, -0.25])
    table.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.3, 0.3, 0.02])
    ball = world.add_body(name="scene/ball", pos=[0.1, 0.1, -0.21])
    ball.add_freejoint()
    ball.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.02, 0, 0], mass=0.05)


def test_scene_hook_and_observer_see_the_task_world():
    plan = plan_trajectory(synthetic.line(length=0.15, duration=1.0))
    obs = CountingObserver()
    r = execute_plan(plan, scene_hook=scene, observer=obs)
    assert r.success and r.tracking_rms_m <= 1e-3
    n_steps = len(r.executed["t"]) - 1
    assert obs.steps == n_steps
    assert r.task == {"success": True, "steps": n_steps}
    # the scene is simulated with the arm (the ball rests on the table), not merely added
    assert abs(obs.ball_z[-1] - (-0.21)) < 0.005
    # a task observer that reports failure makes the execution fail
    r2 = execute_plan(plan, scene_hook=scene, observer=CountingObserver(ok=False))
    assert not r2.success and "task not achieved under arm execution" in r2.reasons


def test_explicit_base_pose_is_used():
    tr = synthetic.line(length=0.1, duration=1.0)
    auto = plan_trajectory(tr)
    pos = auto.base.pos + [0.0, 0.03, 0.0]
    plan = plan_trajectory(tr, base_pose=(pos, 0.1))
    assert not plan.base.auto and np.allclose(plan.base.pos, pos) and abs(plan.base.yaw - 0.1) < 1e-12
    r = execute_plan(plan)
    assert r.success and r.base["auto"] is False


