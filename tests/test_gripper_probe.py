"""Where the arm will carry its gripper, stage 1 keeps it out of the scene (issue 12): with
mount.gripper_housing: setpoint the housing is measured at the drive's (filtered) set-points,
the path the arm moves the wrist along, not on the tool that lags behind it in contact.
No shipped task uses it yet (Hammer keeps it on the tool: README, issue 12), so these tests
switch it on for Hammer's scene, whose gripper runs close to the board."""
import numpy as np
import pytest

from hot_core.arm.config import load_arm_config
from hot_core.tasks import reference_design
from hot_core.errors import ConfigError
from hot_core.evaluate import _setup
from hot_core.execution.task_scene import setpoint_series, task_wrist
from hot_core.sim.scene import build_model, drive_filtered
from hot_core.tasks import load_task

TASK = "hammer_extract_nail"
AT_SETPOINTS = {"mount": {"gripper_housing": "setpoint"}, "arm": {"follow": "filtered_setpoints"}}


def _hammer():
    built, sim, tk = _setup(TASK, reference_design(TASK).geometry(), overrides=AT_SETPOINTS)
    assert built.gripper_probe is not None
    assert all(built.model.geom(i).name != "gripper_housing" for i in range(built.model.ngeom))  # not on the tool
    return built, sim, tk


def _descent(sim, depth_m):
    """The tool held still, then its set-point lowered by depth_m over the second half (root z is world -z)."""
    x = np.zeros((sim.K, 4))
    x[sim.K // 2:, 2] = depth_m
    return x[None]


def test_the_probe_follows_the_path_the_arm_is_commanded():
    built, sim, tk = _hammer()
    x = _descent(sim, 0.08)
    tr = sim.rollout_action(x)
    wrist = task_wrist(load_arm_config(), sim.m, load_task(TASK).config())   # its kv / kp is the drive's
    _, w = setpoint_series(tr, wrist, sim.dt, prefilter=True)
    assert np.abs(tr.followed[0] - w[1:]).max() < 1e-12
    # the fixed-step filter (scipy's lfilter) is the recursion the arm's own pacing uses
    s = np.vstack([tr.ctrl[0], tr.ctrl[0, -1:]])
    tau = wrist.slide["kv"] / wrist.slide["kp"], wrist.hinge["kv"] / wrist.hinge["kp"]
    steps = np.full(len(s) - 1, sim.dt)
    assert np.abs(drive_filtered(s, [tau[0]] * 3 + [tau[1]], steps) - w).max() < 1e-12
    # a stage's window starts from the filter's state there, not from rest
    k0 = int(sim.knot_steps[sim.K // 2])
    part = sim.rollout_action(x, k0, sim.nstep, sim.state_at(x[0], k0))
    assert np.abs(part.followed[0] - tr.followed[0, k0:]).max() < 1e-12
    assert np.abs(part.followed[0] - part.ctrl[0]).max() > 0.005     # the filter lags the set-point


def test_a_set_point_below_the_ground_is_the_grippers_penetration():
    built, sim, tk = _hammer()
    tr = sim.rollout_action(_descent(sim, 0.10))
    grip = tk.gripper_penetration(tr)[0]
    tool = np.maximum.reduce([tk.penetration(tr, n) for n in built.contact_sensor])[0]
    assert grip[: int(sim.knot_steps[sim.K // 2])].max() == 0.0       # held clear at the start
    assert grip.max() > 0.02 > tool.max()                             # the tool stays on the board, the gripper goes in
    feasible, within, why, det = tk.penetration_verdict(tr)
    assert not feasible and "the arm's gripper" in why
    depth, into = built.gripper_probe.depth(tr.qpos[0, -1:], tr.followed[0, -1:])
    assert depth[0] == pytest.approx(grip[-1]) and into[0] in ("ground", "board")


def test_the_set_point_probe_needs_an_arm_that_follows_the_set_points():
    geometry = reference_design(TASK).geometry()
    with pytest.raises(ConfigError, match="mount.gripper_housing"):
        build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "setpoint"}, "arm": {"follow": "tool_path"}})
    with pytest.raises(ConfigError, match="mount.gripper_housing"):
        build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "flange"}})
    # on the tool: the housing rides on the tool and collides there, and nothing probes
    built = build_model(load_task(TASK), geometry, overrides={"mount": {"gripper_housing": "tool"}})
    assert built.gripper_probe is None
    assert any(built.model.geom(i).name == "gripper_housing" for i in range(built.model.ngeom))
    # the shipped Hammer follows the drive's filtered set-points and probes the housing there
    built = build_model(load_task(TASK), geometry)
    assert built.gripper_probe is not None
    assert not any(built.model.geom(i).name == "gripper_housing" for i in range(built.model.ngeom))
