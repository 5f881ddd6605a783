"""The MuJoCo RM75-B against its published modified-DH table and the tool mount."""
import mujoco
from task_path import any_simulated_task
import numpy as np
import pytest

from hot_core.arm import ArmIndex, ToolMount, build_arm_spec, load_arm_config
from hot_core.rotations import quat_mul, quat_to_mat
from hot_core.tasks import reference_design


def mdh_fk(cfg, q):
    """Craig's modified DH, written out independently of the model builder."""
    T = np.eye(4)
    for (a, alpha, d), th in zip(cfg.mdh, q):
        ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(th), np.sin(th)
        T = T @ np.array([[ct, -st, 0, a],
                          [st * ca, ct * ca, -sa, -sa * d],
                          [st * sa, ct * sa, ca, ca * d],
                          [0, 0, 0, 1]])
    return T


@pytest.fixture(scope="module")
def arm():
    cfg = load_arm_config()
    m = build_arm_spec(cfg).compile()
    return cfg, m, mujoco.MjData(m), ArmIndex.of(m, cfg)


def test_zero_pose_flange_height_matches_datasheet(arm):
    cfg, m, d, ix = arm
    mujoco.mj_kinematics(m, d)
    want = cfg.kinematics["flange_height_zero_pose_mm"] * 1e-3
    assert np.allclose(d.site_xpos[ix.flange_site], [0, 0, want], atol=1e-9)


def test_flange_pose_equals_modified_dh_at_random_configurations(arm):
    cfg, m, d, ix = arm
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.uniform(cfg.q_min, cfg.q_max)
        d.qpos[ix.qpos] = q
        mujoco.mj_kinematics(m, d)
        T = mdh_fk(cfg, q)
        assert np.allclose(d.site_xpos[ix.flange_site], T[:3, 3], atol=1e-9)
        assert np.allclose(d.site_xmat[ix.flange_site].reshape(3, 3), T[:3, :3], atol=1e-9)


def test_limits_masses_and_actuators_are_the_published_ones(arm):
    cfg, m, d, ix = arm
    # joint ranges in radians (MjSpec defaults to degrees; a wrong unit shrinks them 57x)
    assert np.allclose(m.jnt_range[ix.joints], np.column_stack([cfg.q_min, cfg.q_max]))
    assert np.allclose(np.degrees(cfg.q_max), [178, 130, 178, 135, 178, 128, 360])
    links = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"arm/link{i}") for i in range(1, 7)]
    assert np.allclose(m.body_mass[links], cfg.link_mass[:6])
    assert np.allclose(m.actuator_forcerange[ix.actuators], np.column_stack([-cfg.effort, cfg.effort]))
    arm_mass = cfg.links["base_mass_kg"] + cfg.link_mass.sum()
    assert abs(arm_mass - 7.8) < 0.1     # the datasheet's arm weight


def test_tool_mount_puts_the_handle_where_the_mount_says():
    cfg = load_arm_config()
    tool = reference_design(any_simulated_task()).geometry()
    m = build_arm_spec(cfg, tool).compile()
    d = mujoco.MjData(m)
    ix = ArmIndex.of(m, cfg)
    mount = ToolMount.from_config(cfg, tool)
    d.qpos[ix.qpos] = np.radians([10, 40, -20, 80, 30, -50, 70])
    mujoco.mj_kinematics(m, d)
    hq = np.empty(4)
    mujoco.mju_mat2Quat(hq, d.site_xmat[ix.handle_site])
    p_f, q_f = mount.handle_to_flange(d.site_xpos[ix.handle_site][None], hq[None])
    assert np.allclose(p_f[0], d.site_xpos[ix.flange_site], atol=1e-9)
    R_f = quat_to_mat(q_f[0])
    assert np.allclose(R_f, d.site_xmat[ix.flange_site].reshape(3, 3), atol=1e-9)
    # the handle's +Y (grip end) points back along the flange's -Z
    R_h = d.site_xmat[ix.handle_site].reshape(3, 3)
    assert np.allclose(R_h[:, 1], -R_f[:, 2], atol=1e-9)
    # the grasp centre sits grip_inset in from the +Y end, gripper_length out from the flange
    grip = d.site_xpos[ix.handle_site] + R_h[:, 1] * (tool.bodies[0].half_extents[1] - cfg.tool_mount["grip_inset_m"])
    assert np.allclose(grip, d.site_xpos[ix.flange_site] + R_f[:, 2] * cfg.gripper["length_m"], atol=1e-9)
    # heads are real geoms with printed-PLA mass
    heads = [g for g in range(m.ngeom) if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g).startswith("arm/tool/head")]
    assert len(heads) == len(tool.heads)
    assert 0 < m.body_mass[ix.tool_body] < 0.05


def test_quaternion_helpers_agree_with_mujoco():
    rng = np.random.default_rng(0)
    a, b = rng.normal(size=(2, 4))
    a /= np.linalg.norm(a)
    b /= np.linalg.norm(b)
    ref = np.empty(4)
    mujoco.mju_mulQuat(ref, a, b)
    assert np.allclose(quat_mul(a, b), ref)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, a)
    assert np.allclose(quat_to_mat(a), R.reshape(3, 3))
