"""A_2 against a brute-force two-step expectation on small frontiers."""

import numpy as np
import pytest

from hot_core.search.posterior import PosteriorTable


def mu_of(alpha, beta):
    return float(np.prod(beta / (alpha + beta)))


def predictive(alpha, beta):
    """P(C = c) for c = 0..L by walking the hazards one level at a time."""
    L = len(alpha)
    out, reach = [], 1.0
    for l in range(L):
        q = beta[l] / (alpha[l] + beta[l])
        out.append(reach * (1 - q))
        reach *= q
    out.append(reach)
    return out


def updated(alpha, beta, c):
    a, b = alpha.copy(), beta.copy()
    b[:c] += 1
    if c < len(a):
        a[c] += 1
    return a, b


def brute_a2(params):
    """E[success now] + E[best success mean after the outcome], over every outcome."""
    scores = []
    for v, (a, b) in enumerate(params):
        total = 0.0
        for c, p in enumerate(predictive(a, b)):
            if c == len(a):
                total += p  # success: the search is done
                continue
            a2, b2 = updated(a, b, c)
            j1 = max(mu_of(a2, b2) if w == v else mu_of(*params[w]) for w in range(len(params)))
            total += p * j1
        scores.append(total)
    return np.array(scores)


@pytest.mark.parametrize("seed", range(6))
def test_a2_matches_brute_force(seed):
    rng = np.random.default_rng(seed)
    L = int(rng.integers(2, 6))
    alpha0, beta0 = rng.uniform(0.2, 2.0, L), rng.uniform(0.2, 2.0, L)
    t = PosteriorTable(alpha0, beta0)
    n = int(rng.integers(2, 7))
    ids = [t.add_node() for _ in range(n)]
    for i in ids:
        for _ in range(int(rng.integers(0, 6))):
            t.observe([i], int(rng.integers(0, L + 1)))
    got = t.lookahead_scores()
    want = brute_a2([t.alpha_beta(i) for i in ids])
    assert got == pytest.approx(want, rel=1e-10)
    assert t.best_lookahead() == int(np.argmax(want))


def test_inactive_nodes_are_not_candidates_and_not_best_other():
    t = PosteriorTable(np.ones(2), np.ones(2))
    a, b, c = (t.add_node() for _ in range(3))
    for _ in range(4):
        t.observe([a], 2)   # a becomes the clear best
    t.observe([c], 0)
    t.set_active(a, False)
    got = t.lookahead_scores()
    assert got[a] == -np.inf
    want = brute_a2([t.alpha_beta(b), t.alpha_beta(c)])
    assert got[[b, c]] == pytest.approx(want)


def test_pending_scales_score_and_lowers_best_other():
    t = PosteriorTable(np.ones(3), np.ones(3))
    a, b, c = (t.add_node() for _ in range(3))
    for _ in range(3):
        t.observe([a], 3)
    t.observe([b], 2)
    t.add_pending([a], 3)
    idx = t.indices()
    assert idx[a] < t.mu(a)
    got = t.lookahead_scores()
    # by hand for b: best other is max(index a, mu c)
    ab, bb = t.alpha_beta(b)
    mu, pis = mu_of(ab, bb), predictive(ab, bb)[:-1]
    bo = max(idx[a], t.mu(c))
    want_b = mu + sum(p * max(mu_of(*updated(ab, bb, k)), bo) for k, p in enumerate(pis))
    assert got[b] == pytest.approx(want_b)
    # a's own score is its pending-free A_2 times index / mu
    aa, ba = t.alpha_beta(a)
    top_other = max(t.mu(b), t.mu(c))
    raw = mu_of(aa, ba) + sum(p * max(mu_of(*updated(aa, ba, k)), top_other)
                              for k, p in enumerate(predictive(aa, ba)[:-1]))
    assert got[a] == pytest.approx(raw * idx[a] / t.mu(a))


def test_greedy_takes_largest_parallel_index():
    t = PosteriorTable(np.ones(2), np.ones(2))
    a, b = t.add_node(), t.add_node()
    t.observe([a], 2)
    t.observe([a], 2)
    t.observe([b], 2)
    assert t.best_greedy() == a
    t.add_pending([a], 5)
    assert t.best_greedy() == b


@pytest.mark.parametrize("seed", range(25))
def test_fast_selection_equals_full_scan(seed):
    """The signature-level argmax agrees with scoring every node, with shared
    posteriors, pending runs and exhausted nodes mixed in."""
    rng = np.random.default_rng(100 + seed)
    L = int(rng.integers(2, 5))
    t = PosteriorTable(rng.uniform(0.3, 2, L), rng.uniform(0.3, 2, L))
    n = int(rng.integers(1, 40))
    ids = [t.add_node() for _ in range(n)]
    for _ in range(int(rng.integers(0, 3 * n))):
        t.observe([ids[int(rng.integers(n))]], int(rng.integers(0, L + 1)))
    for i in ids:
        u = rng.random()
        if u < 0.15:
            t.set_active(i, False)
        elif u < 0.3:
            t.add_pending([i], int(rng.integers(1, 4)))
    full = t.lookahead_scores()
    want = int(np.argmax(full)) if full.max() > -np.inf else -1
    assert t.select_lookahead() == want
    assert t.select_greedy() == t.best_greedy()
