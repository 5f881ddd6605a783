"""The stage-2 loop's logic, driven by analytic rollouts (no simulator).

The rollouts here are honest functions of the shape they are given: a scripted
sequence of outcomes for the acceptance rule, and a quadratic loss in the shape
with a success region for the full loop."""
import dataclasses

import numpy as np
import pytest

from hot_core.shape import ToolShape
import tool_fixtures
from hot_core.shape.config import load_shape_settings
from hot_core.shape.refine import Outcome, acceptance_threshold, accepts, refine
from hot_core.shape.validity import SceneBox, check_shape

CFG = load_shape_settings()


def settings(**kw):
    return dataclasses.replace(CFG.refine, **kw)


def test_threshold_is_two_percent_of_max_one_abs_loss():
    assert acceptance_threshold(10.0, 0.02) == pytest.approx(10.2)
    assert acceptance_threshold(0.5, 0.02) == pytest.approx(0.52)
    assert acceptance_threshold(-50.0, 0.02) == pytest.approx(-49.0)
    assert accepts(Outcome(True, 10.2, None), 10.0, 0.02)
    assert not accepts(Outcome(True, 10.21, None), 10.0, 0.02)
    assert not accepts(Outcome(False, 1.0, None), 10.0, 0.02)          # success is required
    assert not accepts(Outcome(True, float("nan"), None), 10.0, 0.02)
    assert accepts(Outcome(True, 0.519, None), 0.5, 0.02) and not accepts(Outcome(True, 0.53, None), 0.5, 0.02)
    assert accepts(Outcome(True, -49.0, None), -50.0, 0.02) and not accepts(Outcome(True, -48.9, None), -50.0, 0.02)


class Scripted:
    """Returns the listed (success, loss) in order; the action it returns is its call number."""

    def __init__(self, seq):
        self.seq, self.calls, self.shapes, self.inits = list(seq), 0, [], []

    def __call__(self, shape, action_init):
        assert check_shape(shape) == []
        self.shapes.append(shape)
        self.inits.append(action_init)
        ok, loss = self.seq[self.calls]
        self.calls += 1
        return ok, loss, self.calls


def run_script(seq, stage1=10.0):
    s0 = ToolShape(tool_fixtures.wrench())
    ro = Scripted(seq)
    res = refine(s0, "stage1-action", ro, stage1_loss=stage1, seed=0,
                 settings=settings(max_rollouts=len(seq), try_opposite=False))
    return s0, ro, res


def test_sequence_with_a_lower_loss_is_kept():
    s0, ro, res = run_script([(True, 10.1), (True, 10.3), (True, 9.5), (True, 9.9)])
    assert [h["accepted"] for h in res.history] == [True, False, True, True]
    assert res.improved and res.loss_after == 9.5 and res.loss_before == 10.0
    assert res.shape is ro.shapes[2] and res.action == 3      # the best accepted pair, not the last
    # the action is re-optimized from the last accepted one
    assert ro.inits == ["stage1-action", 1, 1, 3]
    # the step grows on acceptance and shrinks on rejection
    steps = [h["step"] for h in res.history]
    assert steps[1] == pytest.approx(steps[0] * CFG.refine.grow)
    assert steps[2] == pytest.approx(steps[1] * CFG.refine.shrink)


def test_no_strict_improvement_keeps_stage1():
    s0, ro, res = run_script([(True, 10.1), (True, 10.15), (False, 5.0), (True, 10.0)])
    assert [h["accepted"] for h in res.history] == [True, True, False, True]
    assert not res.improved and res.loss_after == 10.0
    assert res.shape is s0 and res.shape.is_zero() and res.action == "stage1-action"
    assert res.dr_percent == 0.0


def test_failures_and_high_losses_are_never_accepted():
    _, _, res = run_script([(False, 1.0), (True, 10.21), (True, float("inf"))])
    assert not any(h["accepted"] for h in res.history)
    assert not res.improved and res.loss_after == 10.0


def quadratic_rollout(target, radius):
    """loss = 10 + 100 |x - target|^2 + action misfit; success while |x| stays inside `radius`."""
    def rollout(shape, a):
        assert check_shape(shape) == []
        x = shape.vector()
        want = float(np.sum(x[:6]))
        a = 0.5 * (a + want)                   # one relaxation step from the initial action
        ok = bool(np.linalg.norm(x) <= radius)
        return ok, float(10 + 100 * np.sum((x - target) ** 2) + (a - want) ** 2), a
    return rollout


def quadratic_case():
    s0 = ToolShape(tool_fixtures.wrench())
    rng = np.random.default_rng(11)
    target = s0.from_vector(rng.standard_normal(s0.dof) * 0.04).projected().vector()
    return s0, target


def test_quadratic_loss_is_lowered_inside_the_success_region():
    s0, target = quadratic_case()
    ro = quadratic_rollout(target, radius=0.6 * np.linalg.norm(target))
    l1 = ro(s0, 0.0)[1]
    res = refine(s0, 0.0, ro, stage1_loss=l1, seed=4)
    assert res.improved and res.success and res.loss_after < l1
    assert ro(res.shape, res.action)[0]                     # the kept shape is inside the success region
    assert res.dr_percent > 0 and set(res.dr_per_primitive) == {1, 2, 3}
    for h in res.history:
        if h["accepted"]:
            assert h["success"] and h["loss"] <= acceptance_threshold(l1, CFG.refine.epsilon)


def test_same_seed_same_result_other_seed_other_path():
    s0, target = quadratic_case()
    ro = quadratic_rollout(target, radius=1.0)
    l1 = ro(s0, 0.0)[1]
    short = settings(max_rollouts=12)
    a = refine(s0, 0.0, ro, stage1_loss=l1, seed=2, settings=short)
    b = refine(s0, 0.0, ro, stage1_loss=l1, seed=2, settings=short)
    c = refine(s0, 0.0, ro, stage1_loss=l1, seed=3, settings=short)
    assert np.array_equal(a.shape.vector(), b.shape.vector()) and a.loss_after == b.loss_after
    assert not np.array_equal(a.shape.vector(), c.shape.vector())


def test_penetrating_proposals_never_reach_the_rollout():
    s0, target = quadratic_case()
    # walls touching both x sides of the cube: many random moves push into one of them
    walls = [SceneBox(np.array([sx * (0.0105 + 0.005), -0.0505, 0.0]), np.array([0.005, 0.02, 0.02])) for sx in (-1, 1)]
    inner = quadratic_rollout(target, radius=1.0)
    seen = []

    def rollout(shape, a):
        assert check_shape(shape, walls) == []
        seen.append(shape)
        return inner(shape, a)

    res = refine(s0, 0.0, rollout, stage1_loss=inner(s0, 0.0)[1], seed=0, scene_boxes=walls)
    filtered = [h for h in res.history if h["reason"].startswith("scene_penetration")]
    assert filtered and len(seen) == res.rollouts
    assert res.proposals == res.rollouts + sum(1 for h in res.history if "loss" not in h)


def test_a_crashing_rollout_is_invalid_not_fatal():
    s0 = ToolShape(tool_fixtures.wrench())
    calls = []

    def rollout(shape, a):
        calls.append(1)
        if len(calls) % 2:
            raise RuntimeError("simulation diverged")
        return True, 9.0, a

    res = refine(s0, 0.0, rollout, stage1_loss=10.0, seed=0, settings=settings(max_rollouts=4))
    assert any("diverged" in h["reason"] for h in res.history)
    assert res.improved and res.loss_after == 9.0
