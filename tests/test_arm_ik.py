"""IK along long paths: continuous, inside the limits, redundancy spent on posture."""
import numpy as np
import pytest

from hot_core.arm import ArmIndex, ToolMount, build_arm_spec, load_arm_config, synthetic
from hot_core.arm.ik import PathIK
from hot_core.arm.placement import place_base
from hot_core.rotations import axis_angle_quat, quat_mul


def figure_eight(duration=30.0, rate=100.0):
    """A long wandering path: a figure eight in the Y-Z plane, a slow drift in X,
    and the tool pitching and rolling all the way."""
    n = int(duration * rate) + 1
    t = np.linspace(0, duration, n)
    w = 2 * np.pi / 10.0
    p = np.column_stack([0.05 * np.sin(0.3 * w * t), 0.12 * np.sin(w * t), 0.1 + 0.06 * np.sin(2 * w * t)])
    roll = axis_angle_quat([1, 0, 0], np.radians(60) * np.sin(0.5 * w * t))
    pitch = axis_angle_quat([0, 1, 0], np.radians(20) * np.sin(0.7 * w * t))
    q = quat_mul(pitch, quat_mul(roll, np.tile(synthetic.HANDLE_ALONG_X, (n, 1))))
    return t, p, q


def solver_for(p, q, cfg):
    mount = ToolMount.from_config(cfg)
    base = place_base(p, q, mount, cfg)
    m = build_arm_spec(cfg, None, base.pos, base.quat).compile()
    return PathIK(m, ArmIndex.of(m, cfg), cfg)


@pytest.fixture(scope="module")
def long_path():
    cfg = load_arm_config()
    t, p, q = figure_eight()
    ik = solver_for(p, q, cfg)
    return cfg, t, p, q, ik, ik.solve_path(p, q, t)


def test_long_path_is_solved_everywhere(long_path):
    cfg, t, p, q, ik, res = long_path
    assert len(res.q) == 3001
    assert res.position_error.max() < 1e-4
    assert res.orientation_error.max() < 1e-3


def test_long_path_has_no_joint_jumps(long_path):
    cfg, t, p, q, ik, res = long_path
    step = np.abs(np.diff(res.q, axis=0))
    # 10 ms apart: the joints move continuously, no branch flips
    assert step.max() < 0.02
    speed = step / np.diff(t)[:, None]
    assert np.all(speed.max(axis=0) < cfg.v_max)
    # the largest step is not an outlier against the typical one (a flip would be)
    assert step.max(axis=1).max() < 15 * np.median(step.max(axis=1)) + 1e-3


def test_long_path_stays_inside_the_joint_limits_with_margin(long_path):
    cfg, t, p, q, ik, res = long_path
    margin = np.radians(cfg.ik["limit_margin_deg"])
    assert np.all(res.q >= cfg.q_min + margin - 1e-12) and np.all(res.q <= cfg.q_max - margin + 1e-12)


def test_forward_kinematics_of_the_solution_reproduces_the_path(long_path):
    cfg, t, p, q, ik, res = long_path
    for k in range(0, len(t), 250):
        pos, quat = ik.fk(res.q[k])
        assert np.linalg.norm(pos - p[k]) < 1e-4
        assert 2 * np.arccos(min(1.0, abs(float(np.dot(quat, q[k]))))) < 1e-3


def test_null_space_moves_the_redundant_dof_towards_the_preferred_posture():
    cfg = load_arm_config()
    t, p, q = figure_eight(duration=6.0)
    off = cfg.with_overrides({"ik": {"null_gain": 0.0, "null_rate_per_s": 0.0}})
    seed = np.radians([40, 30, 60, 90, -30, 60, 0])     # far off the preferred swivel
    with_null = solver_for(p, q, cfg).solve_path(p, q, t, q_seed=seed)
    without = solver_for(p, q, off).solve_path(p, q, t, q_seed=seed)
    ik = solver_for(p, q, cfg)

    def cost(Q):
        return np.sum(ik.w_pref * (Q - ik.q_pref) ** 2, axis=1)

    assert with_null.position_error.max() < 1e-4 and without.position_error.max() < 1e-4
    assert cost(with_null.q).mean() < 0.7 * cost(without.q).mean()


def test_a_roll_about_the_handle_is_carried_by_joint7():
    cfg = load_arm_config()
    tr = synthetic.twist(angle_deg=300.0, push=0.0, duration=4.0)
    p, q, t = np.asarray(tr["position"]), np.asarray(tr["quaternion"]), np.asarray(tr["t"])
    res = solver_for(p, q, cfg).solve_path(p, q, t)
    travel = np.ptp(res.q, axis=0)
    assert abs(travel[6] - np.radians(300)) < np.radians(15)
    assert travel[:6].max() < np.radians(20)
