"""Searcher behaviour on the toy DAG: no repeats, batches, phases, baselines."""
import numpy as np
import pytest

from hot_core.search import METHODS, Outcome, make_searcher
from planted_oracle import SyntheticOracle
from hot_core.search.toy import ToySpace
from hot_core.tasks import load_task, task_names


# a task on the task path whose rollout policy is depth_biased: its addlink and reuse tables
DEPTH_BIASED = next(n for n in task_names() if load_task(n).cfg["grammar"].get("rollout", {}).get("policy") == "depth_biased")


@pytest.fixture(scope="module")
def small():
    return ToySpace(n_items=6, max_links=3)


@pytest.fixture(scope="module")
def oracle(small):
    return SyntheticOracle(small, 3, 3, success_density=0.01)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("k", [1, 7])
def test_every_terminal_once_then_exhausted(small, oracle, method, k):
    s = make_searcher(method, small, 20, seed=5, rollout="depth_biased" if k == 7 else "uniform",
                      **({"task": DEPTH_BIASED} if k == 7 else {}))
    seen = []
    while True:
        props = s.propose(k)
        if not props:
            if not s.pending:
                break
            props = list(s.pending.values())
        else:
            seen += [p.terminal.key for p in props]
        for p in props:
            s.observe(p.id, oracle(p.terminal))
    assert len(seen) == len(set(seen)) == small.terminal_count()
    assert s.exhausted and s.evaluations == small.terminal_count()
    assert s.propose(3) == []
    if hasattr(s, "table"):
        assert s.frontier_size() == 0      # every region was pruned as it ran dry
        assert s.table.pending[: s.table.n].sum() == 0


def test_pruning_removes_exhausted_nodes_from_frontier(small, oracle):
    """Exhaustion propagates eagerly up the path just walked; a node emptied through
    another parent (a transposition) is caught the first time it is selected."""
    s = make_searcher("bass1", small, 10, seed=9)
    for _ in range(120):
        for p in s.propose(1):
            s.observe(p.id, oracle(p.terminal))
    t, dag = s.table, s.dag
    stale = []
    for i in range(t.n):
        node = dag.nodes[i]
        live = any(e.child.key not in dag.disabled for e in small.children(node))
        if not t.active[i]:
            assert not live                      # pruned nodes really are empty
        elif not live:
            stale.append(i)
    for i in stale:
        assert dag.rollout(dag.nodes[i], s.policy, s.rng) is None
        assert not t.active[i]
    assert t.active[: t.n].sum() > 0
    inactive = t.n - int(t.active[: t.n].sum())
    assert inactive > 0                          # something was pruned in 120 evaluations


def test_rollout_policies_follow_their_rules(small):
    from collections import Counter

    from hot_core.search.dag import RolloutPolicy
    node = small.children(small.children(small.root)[0].child)[2].child   # one item placed
    edges = list(small.children(node))
    kinds = Counter(e.action.kind for e in edges)
    assert kinds["end"] == 1 and kinds["add"] >= 2
    rng = np.random.default_rng(0)
    never_add = RolloutPolicy("depth_biased", [0.0] * 6, [1.0] * 6)
    assert all(never_add.choose(node, edges, rng).action.kind == "end" for _ in range(50))
    always_add = RolloutPolicy("depth_biased", [1.0] * 6, [1e-9] * 6)
    picks = [always_add.choose(node, edges, rng).action for _ in range(300)]
    assert all(a.kind == "add" for a in picks)
    fresh = [e for e in edges if e.action.kind == "add" and not e.action.reuses_face]
    if fresh:   # a tiny reuse penalty keeps the walk off reused faces
        assert sum(a.reuses_face for a in picks) <= 3
    fac = RolloutPolicy("factorized")
    share = Counter(fac.choose(node, edges, rng).action.kind for _ in range(2000))
    assert abs(share["end"] / 2000 - 0.5) < 0.05     # classes first, then inside the class
    uni = Counter(RolloutPolicy("uniform").choose(node, edges, rng).action.kind for _ in range(2000))
    assert abs(uni["end"] / 2000 - 1 / len(edges)) < 0.05
    with pytest.raises(ValueError, match="addlink_prob"):
        RolloutPolicy("depth_biased")


def test_pooled_tries_mode_twins_of_a_near_miss(small):
    """A guided outcome at the top failing category (all stages but success) sends the
    same tool under every other rotation mode next; other outcomes do not."""
    s = make_searcher("pooled", small, 10, seed=2)
    items = next(t.key[2] for t in small.terminals() if len(t.key[2]) == 2)
    near = lambda t: Outcome(3, 1.0) if t.key[2] == items else Outcome(0, 0.1)
    while s.phase == "calibration":
        for p in s.propose(1):
            s.observe(p.id, Outcome(0, 0.1) if p.terminal.key[2] != items else Outcome(1, 0.5))
    while True:
        props = s.propose(1)
        if not props:
            pytest.fail("the near miss was never proposed")
        p = props[0]
        s.observe(p.id, near(p.terminal))
        if p.phase == "guided" and p.terminal.key[2] == items:
            nxt = [q.terminal.key for q in s.propose(len(small.modes) - 1)]
            assert sorted(k[1] for k in nxt) == sorted(m for m in small.modes if m != p.terminal.key[1])
            assert all(k[0] == "T" and k[2] == items for k in nxt)
            break


def _pooled_keys(space, oracle, seed, n=80):
    s = make_searcher("pooled", space, 15, seed=seed)
    keys = []
    for _ in range(n):
        (p,) = s.propose(1)
        keys.append(p.terminal.key)
        s.observe(p.id, oracle(p.terminal))
    return keys


def test_pooled_is_deterministic_per_seed(small, oracle):
    assert _pooled_keys(small, oracle, 7) == _pooled_keys(small, oracle, 7)
    assert _pooled_keys(small, oracle, 8) != _pooled_keys(small, oracle, 7)


def _calibration_draws(searcher, outcome) -> int:
    n = 0
    while searcher.phase == "calibration":
        for p in searcher.propose(1):
            n += 1
            searcher.observe(p.id, outcome(p.terminal))
    return n


def test_pooled_calibration_stops_once_the_last_stage_is_seen():
    sp = ToySpace(n_items=14, max_links=4)
    reach = lambda t: Outcome(2, 0.5) if len(t.key[2]) == 4 else Outcome(0, 0.3)
    s = make_searcher("pooled", sp, 1000, seed=1)
    cal = _calibration_draws(s, reach)
    hits, need = s._last_stage_hits, s.calibration_last_stage_hits
    assert need > 0 and hits >= need and max(need, s.calibration_min) <= cal < 1000
    # switched off, the same run calibrates to the budget
    s = make_searcher("pooled", sp, 1000, seed=1, calibration_last_stage_hits=0)
    assert _calibration_draws(s, reach) == 1000
