"""The compliant wrist's force limits may lie in the task drive's frame: the drive's
slides hang in the task's root frame and do not roll, the wrist's slides roll with joint 7. A
task that asks for it (arm.wrist_limits: task_frame) gets the drive's force box on the arm."""
import dataclasses

import mujoco
import numpy as np
import pytest

from hot_core.arm.config import load_arm_config
from hot_core.arm.execute import _wrist_servo
from hot_core.arm.model import ArmIndex, Wrist, build_arm_spec


def _pressed(limit_frame, roll):
    """The wrist's force in the world with the flange rolled `roll` rad by joint 7 (its axis
    horizontal, along world x, as Hammer's handle) and the tool held 50 mm above where the
    wrist puts it (the saturated press of a strike)."""
    cfg = load_arm_config()
    wrist = dataclasses.replace(Wrist.from_config(cfg), limit_frame=limit_frame)
    m = build_arm_spec(cfg, wrist=wrist).compile()
    ix = ArmIndex.of(m, cfg)
    d = mujoco.MjData(m)
    d.qpos[ix.qpos] = np.radians([0, 30, 0, 90, 0, -30, 0])
    d.qpos[ix.qpos[6]] += roll
    mujoco.mj_forward(m, d)
    assert np.allclose(np.abs(d.xaxis[ix.joints[6]]), [1.0, 0.0, 0.0], atol=1e-9)
    axes = d.xaxis[ix.wrist_joints[:3]]
    d.qpos[ix.wrist_qpos[:3]] = axes @ np.array([0.0, 0.0, 0.05])   # the tool 50 mm up (world +z)
    mujoco.mj_forward(m, d)
    servo = _wrist_servo(m, ix)
    if servo is None:
        mujoco.mj_forward(m, d)
        f = d.actuator_force[ix.wrist_actuators[:3]]
    else:
        servo(d)
        f = d.ctrl[ix.wrist_actuators[:3]]
    return axes.T @ f, wrist.slide["force_limit"]


def test_a_task_frame_limit_presses_like_the_drive_whatever_the_roll():
    for roll in (0.0, 0.3):
        f, lim = _pressed((1.0, 0.0, 0.0, 0.0), roll)
        assert f[2] == pytest.approx(-lim, rel=1e-9)                  # down with the limit, no more
        assert np.abs(f[:2]).max() < 1e-9 * lim                        # and nothing sideways
    # the wrist's own box, turned with the flange, pushes otherwise once saturated: harder, and sideways
    f, lim = _pressed(None, 0.3)
    assert np.linalg.norm(f - [0.0, 0.0, -lim]) > 0.1 * lim


def test_a_tool_held_still_in_the_world_needs_no_wrist_force_while_the_arm_accelerates():
    """The unit's moving mass (the drive's slide armature) moves with the tool: a tool that does
    not move in the world takes no force from the wrist, however the arm behind it accelerates,
    as stage 1's drive, whose slides stand in the world, takes none. As armature of the wrist's
    slides, the same mass pushed the tool with itself times the arm's acceleration."""
    cfg = load_arm_config()
    wrist = Wrist.from_config(cfg)
    m = build_arm_spec(cfg, wrist=wrist).compile()
    m.opt.gravity[:] = 0.0                                  # the unit's inertia alone (its weight: below)
    ix = ArmIndex.of(m, cfg)
    d = mujoco.MjData(m)
    d.qpos[ix.qpos] = np.radians([0, 30, 0, 90, 0, -30, 0])
    mujoco.mj_forward(m, d)
    arm, slides = np.asarray(ix.qvel), np.asarray(ix.wrist_qvel[:3])
    qacc = np.zeros(m.nv)
    qacc[arm] = [0.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0]         # joint 2, near its 6 rad/s^2 limit
    jacp = np.zeros((3, m.nv))
    mujoco.mj_jacBody(m, d, jacp, None, m.body("arm/tool").id)
    # the slides move the tool back against the arm's acceleration: its origin (the hinge's
    # centre, where the unit's mass sits) is still in the world
    qacc[slides] = np.linalg.solve(jacp[:, slides], -jacp[:, arm] @ qacc[arm])
    d.qacc[:] = qacc
    mujoco.mj_inverse(m, d)
    relative = np.linalg.norm(qacc[slides])
    assert relative > 1.0                                   # m/s^2 of the tool against the flange
    assert np.linalg.norm(d.qfrc_inverse[slides]) < 0.01 * wrist.slide["armature"] * relative


def test_the_arm_carries_the_weight_the_wrist_springs_are_preloaded_for():
    """The unit's springs hold the tool and the unit's moving mass up (gravity_compensated), but
    the arm behind them carries that weight, as it carries a real compliance unit: held still,
    each joint pushes what the plan's rigid model (tool and moving mass) needs, and the wrist
    does not sag. MuJoCo's body gravcomp on the tool would have lifted the weight off the arm's
    joints as well (a model that used it had 5.9 N m less at joint 2 here, 2.9 at joint 6)."""
    from hot_core.arm.execute import feedforward, run_servo, servo_commands
    cfg = load_arm_config()
    wrist = Wrist.from_config(cfg)
    assert wrist.gravity_compensated
    m = build_arm_spec(cfg, wrist=wrist).compile()
    carried = build_arm_spec(cfg, wrist=wrist, wrist_rigid=True).compile()
    bare = build_arm_spec(cfg).compile()
    assert not m.body_gravcomp.any() and carried.nv == bare.nv == 7
    q = np.radians([0, 30, 0, 90, 0, -30, 0])
    still = np.zeros((1, 7))
    need = feedforward(carried, cfg, q[None], still, still)[0]
    without_unit = feedforward(bare, cfg, q[None], still, still)[0]
    assert abs(need[1] - without_unit[1]) > 0.5 * wrist.slide["armature"] * 9.81 * 0.3   # the unit weighs on joint 2
    dt = float(m.opt.timestep)
    n = int(0.5 / dt)
    grid = np.arange(n + 1) * dt
    sample = lambda t: (np.tile(q, (len(t), 1)), np.zeros((len(t), 7)), np.zeros((len(t), 7)))
    setpoint, q_cmd = servo_commands(carried, cfg, sample, grid, dt)
    rec = run_servo(m, cfg, setpoint[:n], q, q_cmd=q_cmd)
    assert np.allclose(rec["tau"][-2], need, atol=0.01 * np.abs(need).max())
    assert np.linalg.norm(rec["tool_position"][-1] - rec["handle_position"][-1]) < 1e-5   # the wrist holds the weight
    assert np.abs(rec["wrist_force"][-2]).max() < 1e-3


def test_the_wrist_pushes_at_most_its_cap_whichever_way_it_is_pressed():
    """force_limit_max is what the arm's wrist joints hold, so it caps the slides' force as a
    magnitude: pressed along all three slides at once, each saturated at its own limit, the
    unit pushes with the cap (a per-axis box alone: sqrt(3) times it), in the direction the
    per-axis law gives; pressed lightly, the spring's own force."""
    cfg = load_arm_config()
    wrist = Wrist.from_config(cfg)
    assert wrist.force_cap == cfg.raw["compliant_wrist"]["force_limit_max"]["slide"]
    m = build_arm_spec(cfg, wrist=wrist).compile()
    ix = ArmIndex.of(m, cfg)
    d = mujoco.MjData(m)
    d.qpos[ix.qpos] = np.radians([0, 30, 0, 90, 0, -30, 0])
    servo = _wrist_servo(m, ix)
    lim, kp = wrist.slide["force_limit"], wrist.slide["kp"]
    for push, expect in ((np.full(3, 0.05), -wrist.force_cap * np.ones(3) / np.sqrt(3.0)),
                         (np.array([0.004, 0.0, 0.0]), np.array([-kp * 0.004, 0.0, 0.0]))):
        d.qpos[ix.wrist_qpos[:3]] = push
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        servo(d)
        f = d.ctrl[ix.wrist_actuators[:3]]
        assert np.allclose(f, expect, rtol=1e-9, atol=1e-9)
        mujoco.mj_forward(m, d)
        assert np.allclose(d.actuator_force[ix.wrist_actuators[:3]], f)    # within the actuators' range
    assert np.sqrt(3.0) * lim > 1.5 * wrist.force_cap                     # the box alone would push much harder
