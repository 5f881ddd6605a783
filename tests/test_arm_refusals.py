"""Every refusal: raised before anything moves, with a type, a reason code and a message."""
import json
import math

import numpy as np
import pytest

from hot_core.arm import (InvalidTrajectoryError, LimitViolationError, TrajectoryRefused, UnreachableError,
                          plan_and_execute, plan_trajectory, synthetic)


def _line(**kw):
    return synthetic.line(**kw)


def test_refusals_are_value_errors_with_reasons():
    assert issubclass(TrajectoryRefused, ValueError)
    for cls, reason in ((InvalidTrajectoryError, "invalid"), (UnreachableError, "unreachable"),
                        (LimitViolationError, "limit_violation")):
        assert issubclass(cls, TrajectoryRefused) and cls.reason == reason


@pytest.mark.parametrize("key", ["position", "quaternion", "t"])
def test_nan_or_inf_anywhere_is_refused(key):
    tr = _line()
    row = tr[key][17]
    if key == "t":
        tr["t"][17] = math.nan
    else:
        row[1] = math.inf if key == "quaternion" else math.nan
    with pytest.raises(InvalidTrajectoryError, match="NaN or infinite") as ei:
        plan_and_execute(tr)
    assert ei.value.index == 17


def test_non_increasing_times_are_refused():
    tr = _line()
    tr["t"][30] = tr["t"][29]
    with pytest.raises(InvalidTrajectoryError, match="increase strictly") as ei:
        plan_trajectory(tr)
    assert ei.value.index == 30
    tr = _line()
    tr["t"] = tr["t"][::-1]
    with pytest.raises(InvalidTrajectoryError, match="increase strictly"):
        plan_trajectory(tr)


def test_malformed_input_is_refused():
    with pytest.raises(InvalidTrajectoryError, match="mapping"):
        plan_trajectory([1, 2, 3])
    tr = _line()
    del tr["quaternion"]
    with pytest.raises(InvalidTrajectoryError, match="'quaternion'"):
        plan_trajectory(tr)
    tr = _line()
    tr["position"] = [p[:2] for p in tr["position"]]
    with pytest.raises(InvalidTrajectoryError, match="shape"):
        plan_trajectory(tr)
    tr = _line()
    tr["quaternion"][3] = [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(InvalidTrajectoryError, match="not a rotation"):
        plan_trajectory(tr)
    with pytest.raises(InvalidTrajectoryError, match="at least 2"):
        plan_trajectory({"t": [0.0], "position": [[0, 0, 0]], "quaternion": [[1, 0, 0, 0]]})


def test_absurd_size_and_duration_are_refused():
    n = 100_001
    big = {"t": np.arange(n) * 1e-3, "position": np.zeros((n, 3)), "quaternion": np.tile([1.0, 0, 0, 0], (n, 1))}
    with pytest.raises(InvalidTrajectoryError, match="100001 points; at most 100000"):
        plan_trajectory(big)
    long = _line()
    long["t"] = (np.asarray(long["t"]) * 2000.0).tolist()    # 4000 s
    with pytest.raises(InvalidTrajectoryError, match="at most 3600 s"):
        plan_trajectory(long)


def test_pose_out_of_reach_is_refused():
    with pytest.raises(UnreachableError, match="reaches"):
        plan_trajectory(_line(length=1.0, duration=5.0))


def test_handle_far_faster_than_the_tcp_limit_is_refused():
    # 0.5 m in 50 ms: about 19 m/s at its fastest, far beyond 4 x 1.8 m/s
    with pytest.raises(LimitViolationError, match="TCP speed limit of 1.8 m/s"):
        plan_trajectory(_line(length=0.5, duration=0.05))


def test_handle_somewhat_faster_than_the_tcp_limit_is_slowed_down():
    # 0.3 m in 0.3 s peaks at 1.9 m/s: executed at no more than the TCP limit, not refused
    plan = plan_trajectory(_line(length=0.3, duration=0.3))
    speeds = np.linalg.norm(np.diff(plan.path_position, axis=0), axis=1) / np.diff(plan.timed.times)
    assert speeds.max() <= 1.8 * 0.9 + 1e-6
    assert plan.timed.time_stretch > 1.0


def test_rolling_past_joint7_range_is_refused():
    # three turns about the handle axis: joint 7 carries the roll and has +-360 deg
    with pytest.raises(LimitViolationError, match="joint7") as ei:
        plan_trajectory(synthetic.twist(angle_deg=1080, push=0.0, duration=12.0))
    assert "joint7" in ei.value.detail["joints"]


def test_motion_the_arm_can_only_follow_much_slower_is_refused():
    with pytest.raises(LimitViolationError, match=r"x allowed\): the motion is beyond"):
        plan_trajectory(synthetic.twist(angle_deg=360, push=0.0, duration=0.3))


def test_refusal_as_dict_is_json_ready():
    try:
        plan_trajectory(_line(length=0.5, duration=0.05))
    except TrajectoryRefused as exc:
        d = json.loads(json.dumps(exc.as_dict()))
        assert d["reason"] == "limit_violation" and "m/s" in d["message"] and d["index"] >= 0
    else:
        pytest.fail("not refused")


def test_motion_needing_more_than_the_effort_limits_is_refused_before_any_step():
    from hot_core.arm import load_arm_config
    weak = load_arm_config().with_overrides({"joints": {"effort_limit_n_m": [60, 3, 30, 30, 10, 10, 10]}})
    steps = []
    with pytest.raises(LimitViolationError, match="joint2.*effort limit is 3 N m"):
        plan_and_execute(_line(), cfg=weak, observer=lambda m, d: steps.append(1))
    assert steps == []
