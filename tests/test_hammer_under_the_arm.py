"""Why Hammer's stage-1 successes are lost under the RM75-B (issue 12, the strict xfail in
test_arm_task.py): the hardest strike the arm's motion limits allow, replayed in stage 1's own
scene with the stored success's tool pose at its main blow. The drive's set-point (the arm's
undeflected wrist) comes down from 10 cm above that pose with a jerk-limited ramp to the arm's
acceleration at the tool, meets the cap, and brakes at the same limits past it.

- with stage 1's 40 N press behind it, that strike drives the down-nail (no thrash needed);
- with the 25 N the arm's compliant wrist pushes with (config/arm.yaml force_limit_max), it
  does not: the 45 N nail is beyond what the arm can hammer;
- and the arm cannot brake from that speed within the gripper's clearance to the board.

If any of these stops holding, Hammer's task or the arm model changed: re-measure
`hot bench arm-tasks --tasks hammer_extract_nail` and the README's verdict."""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hot_core.arm.config import load_arm_config
from hot_core.tasks import reference_design
from hot_core.evaluate import replay
from hot_core.tasks import load_task

TASK = "hammer_extract_nail"
STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())[TASK]
DROP_M = 0.10                  # the action's z bound: the longest wind-up there is
REACH_M = 0.5                  # the tool's distance from joint 2 at Hammer's base placement (about)


def strike_scene():
    """(model, task, nail joint, the main blow's tool pose, the drive's world-down sign along z,
    the arm's acceleration and jerk at the tool)."""
    _, tr, sim, tk = replay(TASK, reference_design(TASK), STORED["values"], timestep=0.001)
    m = sim.m
    nail = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "nail_down")
    blow = int(np.argmax(tr.qvel[0][:, m.jnt_dofadr[nail]]))       # the main blow: the nail at its fastest
    pose = tr.qpos[0][blow, tk.b.tool_qpos].copy()
    d = mujoco.MjData(m)
    d.qpos[tk.b.tool_qpos] = pose
    mujoco.mj_forward(m, d)
    probe = mujoco.MjData(m)
    probe.qpos[tk.b.tool_qpos] = pose + np.array([0.0, 0.0, 0.01, 0.0])
    mujoco.mj_forward(m, probe)
    down = 1.0 if probe.xpos[m.body("tool").id][2] < d.xpos[m.body("tool").id][2] else -1.0
    cfg = load_arm_config()
    accel, jerk = float(cfg.a_max[1]) * REACH_M, float(cfg.j_max[1]) * REACH_M
    return m, tk, nail, pose, down, accel, jerk


@pytest.fixture(scope="module")
def scene():
    return strike_scene()


def strike(scene, press_n: float, nail_n: float):
    """(tool speed at the cap m/s, nail depth m, the set-point's travel past the cap m: it keeps
    its acceleration until the tool meets the cap, so this is more than the arm needs)."""
    m, tk, nail, pose, down, accel, jerk = scene
    saved = m.dof_frictionloss.copy(), m.actuator_forcerange.copy()
    try:
        m.dof_frictionloss[m.jnt_dofadr[nail]] = nail_n
        m.actuator_forcerange[:3] = [-press_n, press_n]
        d = mujoco.MjData(m)
        start = pose.copy()
        start[2] -= down * DROP_M
        d.qpos[tk.b.tool_qpos] = start
        mujoco.mj_forward(m, d)
        nail_q, dt = m.jnt_qposadr[nail], m.opt.timestep
        s = v = a = 0.0
        hit, v_hit, s_hit = None, 0.0, 0.0
        for k in range(int(2.5 / dt)):
            if hit is None:
                a = min(accel, a + jerk * dt)
            elif v > 0.0:
                a = max(-accel, a - jerk * dt)
            v = max(0.0, v + a * dt) if hit is not None else v + a * dt
            s += v * dt
            ctrl = start.copy()
            ctrl[2] += down * s
            d.ctrl[:4] = ctrl
            mujoco.mj_step(m, d)
            if hit is None and d.qpos[nail_q] > 2e-4:
                hit, v_hit, s_hit = k, abs(float(d.qvel[tk.b.tool_qvel[2]])), s
            if hit is not None and k - hit > 0.75 / dt and v == 0.0:
                break
        return v_hit, float(d.qpos[nail_q]), s - s_hit
    finally:
        m.dof_frictionloss[:], m.actuator_forcerange[:] = saved


def test_the_ideal_drive_press_lets_an_arm_paced_strike_drive_the_nail(scene):
    need = load_task(TASK).config()["thresholds"]["down_depth"]
    speed, depth, _ = strike(scene, 40.0, 45.0)
    assert 0.5 < speed < 1.0, speed
    assert depth >= need, depth


def test_the_arm_wrist_press_does_not(scene):
    cap = load_arm_config().raw["compliant_wrist"]["force_limit_max"]["slide"]
    need = load_task(TASK).config()["thresholds"]["down_depth"]
    friction = float(load_task(TASK).config()["scene"]["bodies"][0]["joint"]["frictionloss"])
    speed, depth, _ = strike(scene, cap, friction)
    assert depth < 0.75 * need, (speed, depth)


def test_the_arm_cannot_brake_that_strike_before_its_gripper_meets_the_board(scene):
    """At its acceleration limit the arm needs at least v^2 / 2a to stop from the strike's speed;
    the gripper housing, a tool's length behind the head, is closer than that to the board."""
    m, tk, _, pose, _, accel, _ = scene
    speed, _, _ = strike(scene, 40.0, 45.0)
    d = mujoco.MjData(m)
    d.qpos[tk.b.tool_qpos] = pose
    mujoco.mj_forward(m, d)
    clearance = mujoco.mj_geomDistance(m, d, m.geom("gripper_housing").id, m.geom("board").id, 0.5, None)
    assert 0.0 < clearance < speed ** 2 / (2.0 * accel), (clearance, speed)
