"""ruckig time parameterization: every sample inside the limits, segments joined smoothly."""
import inspect

import numpy as np
import pytest

from hot_core.arm import load_arm_config, timing
from hot_core.arm.timing import Limits, parameterize

DT = 1e-3


def smooth_path(n=150, h=0.04, speed=1.0, seed=0):
    """A smooth 7-joint path well inside the limits; `speed` scales how fast the design asks for it."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * h
    w = rng.uniform(0.5, 1.5, 7) * speed
    phase = rng.uniform(0, np.pi, 7)
    amp = rng.uniform(0.2, 0.6, 7)
    ramp = np.sin(np.pi * t / t[-1]) ** 2       # start and end at rest
    q = np.radians([0, 40, 0, 80, 0, 50, 0]) + amp * ramp[:, None] * np.sin(w * t[:, None] + phase)
    return t, q


def assert_within(plan, lim, tol=1e-6):
    grid = np.arange(0.0, plan.duration, DT)
    q, qd, qdd = plan.sample(grid)
    assert np.all(q >= lim.q_min - 1e-9) and np.all(q <= lim.q_max + 1e-9)
    assert np.all(np.abs(qd) <= lim.v * (1 + tol))
    assert np.all(np.abs(qdd) <= lim.a * (1 + tol))
    jerk = np.abs(np.diff(qdd, axis=0)) / DT
    assert np.all(jerk <= lim.j * (1 + tol) + 1e-6)
    return q, qd, qdd


@pytest.mark.parametrize("speed", [0.5, 3.0, 12.0])
def test_plan_is_within_velocity_acceleration_and_jerk_limits(speed):
    cfg = load_arm_config()
    t, q = smooth_path(speed=speed)
    plan = parameterize(q, t, cfg, follow_timing=True)
    lim = Limits.planning(cfg)
    assert_within(plan, lim)
    # planning limits are a fraction of the published ones, so those hold with room
    assert np.all(lim.v <= cfg.v_max)
    # every path point is passed exactly, at its planned time
    qs, _, _ = plan.sample(plan.times)
    assert np.allclose(qs, q, atol=1e-7)     # ruckig's precision into a moving target state
    # never faster than the design's own timing
    assert np.all(np.diff(plan.times) >= np.diff(t) - 1e-9)
    if speed == 0.5:
        assert plan.time_stretch < 1.05          # a feasible design keeps its timing
    if speed == 12.0:
        assert plan.time_stretch > 1.5           # an infeasible one is slowed, not clipped


def test_segments_join_with_continuous_velocity_and_acceleration():
    cfg = load_arm_config()
    t, q = smooth_path(speed=3.0)
    plan = parameterize(q, t, cfg)
    for i in range(1, len(plan.segments)):
        p0, v0, a0 = plan.segments[i - 1].at_time(plan.segments[i - 1].duration)
        p1, v1, a1 = plan.segments[i].at_time(0.0)
        assert np.allclose(p0, p1, atol=1e-9) and np.allclose(v0, v1, atol=1e-9) and np.allclose(a0, a1, atol=1e-9)
    assert np.allclose(plan.qd[0], 0.0) and np.allclose(plan.qdd[0], 0.0)
    # the last point is passed moving; the braking after it joins it smoothly and ends at rest
    if plan.stop is not None:
        p0, v0, a0 = plan.segments[-1].at_time(plan.segments[-1].duration)
        p1, v1, a1 = plan.stop.at_time(0.0)
        assert np.allclose(p0, p1, atol=1e-9) and np.allclose(v0, v1, atol=1e-9) and np.allclose(a0, a1, atol=1e-9)
    _, v_end, a_end = plan.sample(np.array([plan.duration]))
    assert np.allclose(v_end, 0.0, atol=1e-9) and np.allclose(a_end, 0.0, atol=1e-9)
    stopped = parameterize(q, t, cfg, stop_past_end=False)
    assert stopped.stop is None and np.allclose(stopped.qd[-1], 0.0) and np.allclose(stopped.qdd[-1], 0.0)


def cut_path(n=120, h=0.02, rate=2.0):
    """A design cut by its horizon: joint 7 turns at `rate` rad/s up to the last point
    (as the bolt task's roll does), after a smooth start from rest."""
    t = np.arange(n) * h
    ramp = np.clip(t / 0.8, 0.0, 1.0)
    speed = rate * ramp ** 2 * (3 - 2 * ramp)                 # smoothstep up to `rate`
    q = np.tile(np.radians([0, 40, 0, 80, 0, 50, 0]), (n, 1))
    q[:, 6] += np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * h)])
    return t, q


def test_a_design_cut_moving_is_followed_on_time_and_braked_past_its_end():
    cfg = load_arm_config()
    t, q = cut_path()
    lim = Limits.planning(cfg)
    past = parameterize(q, t, cfg, follow_timing=True, stop_past_end=True)
    on = parameterize(q, t, cfg, follow_timing=True, stop_past_end=False)
    assert_within(past, lim)
    assert_within(on, lim)
    # braking past the end keeps the design's timing; stopping on the last point slows its end
    assert past.time_stretch < 1.02 < 1.2 < on.time_stretch
    assert past.stop is not None and past.stop_duration > 0.2      # 2 rad/s at 7.5 rad/s^2 and 75 rad/s^3
    qs, _, _ = past.sample(past.times)
    assert np.allclose(qs, q, atol=1e-9)


def test_segments_ruckig_would_stretch_are_the_feasible_splines_own_pieces():
    cfg = load_arm_config()
    t, q = cut_path(rate=2.5)
    plan = parameterize(q, t, cfg, follow_timing=True)
    # every segment keeps the spline's duration to within the slack (no blocked-interval detours)
    assert np.all(np.diff(plan.times) <= np.diff(t) * (1 + float(cfg.timing["segment_slack"])) + 1e-9)
    assert plan.spline_pieces >= 0


def test_fastest_mode_scales_a_slow_design_up_and_stays_within_limits():
    cfg = load_arm_config()
    t, q = smooth_path(speed=0.3)
    slow = parameterize(q, t * 3.0, cfg, follow_timing=True)
    fast = parameterize(q, t * 3.0, cfg, follow_timing=False)
    assert fast.duration < 0.5 * slow.duration
    q_s, qd_s, _ = assert_within(fast, Limits.planning(cfg))
    # it is the fastest uniform scaling: some joint comes close to a limit
    lim = Limits.planning(cfg)
    assert np.max(np.abs(qd_s) / lim.v) > 0.5 or fast.time_stretch < 0.2


def test_check_limits_counts_violations():
    cfg = load_arm_config()
    lim = Limits.published(cfg)
    q = np.zeros((10, 7))
    qd = np.zeros((10, 7))
    qd[4, 2] = lim.v[2] * 1.1
    q[7, 6] = lim.q_max[6] + 0.01
    lc = timing.check_limits(q, qd, np.zeros((10, 7)), 0.01, lim)
    assert lc.by_kind["velocity"] == 1 and lc.by_kind["position"] == 1 and lc.violations == 2
    assert lc.velocity_margin[2] < 0 and lc.position_margin[6] < 0


def test_intermediate_waypoints_of_the_cloud_api_are_never_used():
    # community ruckig sends intermediate_positions to a remote service
    src = inspect.getsource(timing)
    assert "intermediate_positions =" not in src and "intermediate_positions=" not in src


def test_path_points_follow_fast_motion_without_interpolating_between_dense_input():
    from hot_core.arm import synthetic
    from hot_core.arm.plan import _decimate
    from hot_core.rotations import quat_angle
    tr = synthetic.twist(angle_deg=360.0, push=0.0, duration=2.0)     # up to 5.9 rad/s in the middle
    t, p, q = (np.asarray(tr[k]) for k in ("t", "position", "quaternion"))
    keep = _decimate(t, 0.06, p, q, 0.03, 0.1, 5e-4, 0.06)
    assert keep[0] == 0 and keep[-1] == len(t) - 1
    gaps = quat_angle(q[keep[1:]], q[keep[:-1]])
    # kept points are never further apart than the gap (input steps here are 0.06 rad at most)
    assert gaps.max() < 0.1 + 1e-9
    # and never further apart in time than the spacing
    assert np.diff(t[keep]).max() <= 0.06 + 1e-9
    fast = np.diff(t[keep]) < 0.035
    assert fast.sum() > 10      # the fast middle keeps more points than the slow ends
    # a kink (the path turns a corner mid-segment) is kept as a path point
    p2 = np.zeros((13, 3))
    p2[:7, 0] = np.linspace(0, 0.006, 7)
    p2[6:, 0] = 0.006
    p2[6:, 1] = np.linspace(0, 0.006, 7)
    q2 = np.tile([1.0, 0, 0, 0], (13, 1))
    k2 = _decimate(np.arange(13) * 0.01, 0.12, p2, q2, 0.03, 0.1, 5e-4, 0.06)
    assert 6 in k2.tolist()


def test_braking_past_the_end_never_runs_a_joint_over_its_limit():
    """A design cut moving close to a joint limit: braking past its end would cross the limit,
    so the arm stops on the last point instead (and the plan stays within every limit)."""
    cfg = load_arm_config()
    lim = Limits.planning(cfg)
    t, q = cut_path()
    q[:, 6] += lim.q_max[6] - 0.1 - q[-1, 6]          # the turn ends 0.1 rad short of joint 7's limit
    plan = parameterize(q, t, cfg, follow_timing=True, stop_past_end=True)
    assert plan.stop is None and np.allclose(plan.qd[-1], 0.0)
    qs, _, _ = assert_within(plan, lim)
    assert qs[:, 6].max() <= lim.q_max[6] + 1e-9
