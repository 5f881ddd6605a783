"""Structural search over the canonical design DAG (BASS and baselines).

Usage from a design-run loop::

    from hot_core.search import make_searcher, Outcome
    searcher = make_searcher("bass2", space, calibration_budget=980, seed=8,
                             store="run/search.sqlite")
    while searcher.first_success_index is None:
        for p in searcher.propose(k=workers):      # pending-aware batch
            ...dispatch p.terminal (p.phase is "calibration" or "guided")...
        searcher.observe(p.id, Outcome(milestones=m, progress=x, success=s,
                                       valid=True, feasible=True))

Methods: "pooled" (BASS's A_2 selection with geometric feature posteriors
guiding completions, progress bins on every stage and mode twins of near
misses: hot_core/search/pooled.py), "bass2" (= "bass", the paper's two-step
lookahead A_2), "bass1" (greedy on the parallel index), "thompson", "uct",
"random". The first `calibration_budget`
proposals of every method are uniformly random unseen terminals; their
outcomes set the progress bins and the prior, and are replayed as evidence.

propose(k) returns up to k proposals. It returns fewer only while the last
calibration outcomes are still outstanding (guided proposals need the prior)
or when every terminal has been proposed. No terminal is ever proposed twice.
observe(id, outcome) must be called once per proposal, in any order.

Attributes: evaluations (outcomes observed), successes, first_success_index
(the evaluation count at the first success, calibration included; None
before), pending ({id: Proposal} not yet observed), calibration (after the
calibration phase), phase.

With store=<path> every proposal and evaluation is written to SQLite as it
happens; constructing a searcher on an existing store (same method, seed,
budget and settings) replays it and continues exactly as an uninterrupted
run would. Proposals that were pending at the kill are pending again: call
`searcher.pending` to dispatch them anew.

Options (keyword): task (for the rollout policy and stage count; default
space.task), stages, rollout ("uniform" | "depth_biased" | "factorized" or a
mapping like the task YAML's grammar.rollout), kappa, smoothing,
bins_per_stage, config (path of an alternative search.yaml).
"""
from hot_core.search.categories import Calibration, Outcome, calibrate
from hot_core.search.searchers import (BassSearcher, Proposal, RandomSearcher, Searcher,
                                       ThompsonSearcher, UCTSearcher)
from hot_core.search.store import SearchStore

METHODS = ("pooled", "bass2", "bass1", "thompson", "uct", "random")


def make_searcher(method: str, space, calibration_budget: int, seed: int, store=None, **options) -> Searcher:
    """Build a searcher by name; see the module docstring."""
    m = str(method).lower()
    if m in ("bass", "bass2", "bass_n2"):
        return BassSearcher(space, calibration_budget, seed, store, lookahead=2, **options)
    if m in ("bass1", "bass_n1", "greedy"):
        return BassSearcher(space, calibration_budget, seed, store, lookahead=1, **options)
    if m == "pooled":
        from hot_core.search.pooled import PooledSearcher
        return PooledSearcher(space, calibration_budget, seed, store, **options)
    if m == "thompson":
        return ThompsonSearcher(space, calibration_budget, seed, store, **options)
    if m in ("uct", "mcts"):
        return UCTSearcher(space, calibration_budget, seed, store, **options)
    if m in ("random", "uniform", "uniform_random"):
        return RandomSearcher(space, calibration_budget, seed, store, **options)
    raise ValueError(f"unknown search method {method!r}; choose one of {', '.join(METHODS)}")


__all__ = ["make_searcher", "METHODS", "Searcher", "Proposal", "Outcome", "Calibration", "calibrate",
           "SearchStore"]
