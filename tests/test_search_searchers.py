"""Searcher behaviour on the toy DAG: no repeats, batches, phases, baselines."""
import numpy as np
import pytest

from hot_core.search import METHODS, Outcome, make_searcher
from hot_core.search.oracles import SyntheticOracle
from hot_core.search.runner import run_to_success
from hot_core.search.toy import ToySpace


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
                      **({"task": "torque_bolt"} if k == 7 else {}))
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


def test_batch_stops_at_calibration_boundary(small, oracle):
    s = make_searcher("bass2", small, 5, seed=1)
    first = s.propose(4)
    assert [p.phase for p in first] == ["calibration"] * 4
    second = s.propose(4)
    assert [p.phase for p in second] == ["calibration"]
    assert s.propose(4) == []          # the prior needs every calibration outcome
    for p in first + second:
        s.observe(p.id, oracle(p.terminal))
    assert s.calibration is not None and s.phase == "guided"
    batch = s.propose(6)
    assert len(batch) == 6 and {p.phase for p in batch} == {"guided"}
    assert len({p.terminal.key for p in batch}) == 6


def test_pending_runs_spread_a_batch(small, oracle):
    s = make_searcher("bass2", small, 30, seed=2)
    while s.phase == "calibration":
        for p in s.propose(10):
            s.observe(p.id, oracle(p.terminal))
    batch = s.propose(8)
    # pending counts are on every node of each proposal's update path
    pend = s.table.pending[: s.table.n]
    assert pend.sum() == sum(len(s._records[p.id].update_ids) for p in batch)
    for p in batch:
        s.observe(p.id, oracle(p.terminal))
    assert s.table.pending[: s.table.n].sum() == 0


def test_bad_calls_are_clear_errors(small, oracle):
    with pytest.raises(ValueError, match="unknown search method"):
        make_searcher("annealing", small, 0, 0)
    with pytest.raises(ValueError, match="calibration_budget"):
        make_searcher("bass2", small, -1, 0)
    with pytest.raises(ValueError, match="rollout policy"):
        make_searcher("bass2", small, 0, 0, rollout="sideways")
    s = make_searcher("bass2", small, 2, 0)
    with pytest.raises(ValueError):
        s.propose(0)
    p = s.propose(1)[0]
    s.observe(p.id, oracle(p.terminal))
    with pytest.raises(ValueError, match="already observed"):
        s.observe(p.id, oracle(p.terminal))
    with pytest.raises(ValueError, match="unknown"):
        s.observe(999, Outcome(0))
    q = s.propose(1)[0]
    with pytest.raises(ValueError, match="milestones"):
        s.observe(q.id, Outcome(9))


def test_invalid_outcomes_give_no_evidence(small):
    s = make_searcher("bass2", small, 0, seed=0)
    p = s.propose(1)[0]
    before = s.table.counts[: s.table.n].copy()
    s.observe(p.id, Outcome(0, 0.0, valid=False))
    assert s.evaluations == 1
    assert np.array_equal(s.table.counts[: before.shape[0]], before)


def test_guided_search_beats_random_on_planted_toy():
    sp = ToySpace(n_items=14, max_links=4)
    fsi = {m: [] for m in ("bass2", "random")}
    for seed in range(5):
        o = SyntheticOracle(sp, seed, 3, success_density=1e-4)
        for m in fsi:
            got, _ = run_to_success(m, sp, o, 100, seed, sp.terminal_count())
            fsi[m].append(got)
    assert np.median(fsi["bass2"]) * 3 < np.median(fsi["random"])
