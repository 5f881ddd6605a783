"""Posterior updates, calibration and the pending index against hand-computed values."""
import math

import numpy as np
import pytest

from hot_core.search import Outcome, calibrate
from hot_core.search.categories import hazard_prior
from hot_core.search.posterior import PosteriorTable, concentration, derive, parallel_index


def table(L=3, a=1.0, b=1.0):
    return PosteriorTable(np.full(L, a), np.full(L, b))


def test_update_adds_survival_below_and_stop_at_category():
    t = table()
    i = t.add_node()
    t.observe([i], 2)
    a, b = t.alpha_beta(i)
    assert a.tolist() == [1, 1, 2] and b.tolist() == [2, 2, 1]
    assert t.mu(i) == pytest.approx(2 / 3 * 2 / 3 * 1 / 3)
    t.observe([i], 3)  # success: survival evidence at every level
    a, b = t.alpha_beta(i)
    assert a.tolist() == [1, 1, 2] and b.tolist() == [3, 3, 2]
    assert t.mu(i) == pytest.approx(3 / 4 * 3 / 4 * 2 / 4)
    t.observe([i], 0)
    a, b = t.alpha_beta(i)
    assert a.tolist() == [2, 1, 2] and b.tolist() == [3, 3, 2]


def test_predictive_and_hypothetical_means_by_hand():
    mu, m2, pi, muc = derive(np.ones((1, 3)), np.ones((1, 3)))
    assert mu[0] == pytest.approx(1 / 8)
    assert pi[0].tolist() == pytest.approx([1 / 2, 1 / 4, 1 / 8])
    assert pi[0].sum() + mu[0] == pytest.approx(1.0)
    # after c=0: q0 = 1/3; after c=1: q0 = 2/3, q1 = 1/3; after c=2: 2/3, 2/3, 1/3
    assert muc[0].tolist() == pytest.approx([1 / 12, 1 / 9, 4 / 27])
    assert m2[0] == pytest.approx(1 / 27)


def test_pending_index_is_moment_matched_beta_with_pessimistic_failures():
    t = table()
    i = t.add_node()
    # var = 1/27 - 1/64 = 37/1728; c = (1/8)(7/8)/var - 1 = 152/37
    c = concentration(np.array([1 / 8]), np.array([1 / 27]), 1e-12, 1e15)[0]
    assert c == pytest.approx(152 / 37)
    t.add_pending([i], 2)
    assert t.index(i) == pytest.approx(19 / 226)
    assert parallel_index(1 / 8, c, 0) == pytest.approx(1 / 8)
    t.add_pending([i], -2)
    assert t.index(i) == pytest.approx(1 / 8)
    with pytest.raises(RuntimeError):
        t.add_pending([i], -1)


def test_degenerate_variance_gets_huge_concentration():
    c = concentration(np.array([0.5, 0.3]), np.array([0.25, 0.05]), 1e-12, 1e15)
    assert c[0] == 1e15
    assert c[1] == 1e15  # second moment below mu^2 is not a distribution


def test_signature_sharing_keeps_nodes_independent():
    t = table()
    ids = [t.add_node() for _ in range(4)]
    t.observe(ids[:2], 1)
    t.observe(ids[1:2], 3)
    assert t.mu(ids[0]) == pytest.approx(2 / 3 * 1 / 3 * 1 / 2)
    assert t.mu(ids[1]) == pytest.approx(3 / 4 * 2 / 4 * 2 / 3)
    assert t.mu(ids[2]) == t.mu(ids[3]) == pytest.approx(1 / 8)
    t.observe(ids[1:2], 3, sign=-1)
    assert t.mu(ids[1]) == t.mu(ids[0])
    t.set_active(ids[0], False)
    assert t.indices()[ids[0]] == -np.inf


def test_hazard_prior_reproduces_a_reference_calibration():
    # the reference implementation's calibration of its bolt-turning task: its category counts and
    # continuation means, as it printed them
    at_risk, survived, means = hazard_prior([3103, 2991, 2995, 15, 13, 14, 0, 0], 0.5)
    assert at_risk[0] == 9131 and survived[0] == 6028
    assert means == pytest.approx([0.66015, 0.50381, 0.01399, 0.63953, 0.51786, 0.03333, 0.5], abs=5e-6)
    assert math.prod(means) == pytest.approx(2.57e-5, rel=5e-3)


def test_calibrate_bins_categories_and_prior():
    outs = ([Outcome(0, p) for p in (0.1, 0.2, 0.3, 0.4, 0.5)]
            + [Outcome(1, 0.5), Outcome(2, 0.0), Outcome(0, 0.0, feasible=False),
               Outcome(0, 0.0, valid=False), Outcome(3, 1.0, success=True)])
    cal = calibrate(outs, stages=3, kappa=2.0, smoothing=0.5, max_bins=2)
    # stage 0: 5 interior samples -> 2 bins at the 1/3 and 2/3 quantiles (linear interpolation)
    assert cal.thresholds[0] == pytest.approx([0.1 + 0.4 / 3, 0.1 + 0.8 / 3])
    assert cal.thresholds[1] == [] and cal.thresholds[2] == []  # one sample: min(2, 1-1) = 0; none
    assert cal.levels == 5
    assert cal.category(Outcome(0, 0.05)) == 0 and cal.category(Outcome(0, 0.3)) == 1
    assert cal.category(Outcome(0, 0.9)) == 2 and cal.category(Outcome(1, 0.9)) == 3
    assert cal.category(Outcome(3, 1.0)) == 4          # all stages, no success: L - 1
    assert cal.category(Outcome(3, 1.0, success=True)) == 5
    assert cal.category(Outcome(2, 0.5, feasible=False)) == 0
    assert cal.category(Outcome(0, 0.0, valid=False)) is None
    assert cal.runs == 10 and cal.accepted == 9
    assert sum(cal.category_counts) == 9
    assert cal.alpha0 + cal.beta0 == pytest.approx(np.full(5, 2.0))
    assert cal.beta0 / 2 == pytest.approx(cal.continuation_means)


def test_bad_outcomes_are_rejected():
    with pytest.raises(ValueError):
        Outcome(4, 0.0).check(3)
    with pytest.raises(ValueError):
        Outcome(1, float("nan")).check(3)
    with pytest.raises(ValueError):
        Outcome(1, 0.5, success=True).check(3)
    with pytest.raises(ValueError):
        calibrate([], stages=3, kappa=0.0, smoothing=0.5)
