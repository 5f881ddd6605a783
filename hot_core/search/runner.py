"""Drive a searcher against an oracle until the first success (benchmarks, tests)."""
from __future__ import annotations

from hot_core.search import make_searcher


def run_to_success(method, space, oracle, calibration_budget: int, seed: int, budget: int,
                   batch: int = 1, **options):
    """Evaluations up to and including the first success, or None if `budget` ran out.

    With batch > 1 the searcher proposes `batch` at a time and the outcomes come
    back in proposal order, as with that many synchronous workers.
    """
    s = make_searcher(method, space, calibration_budget, seed, **options)
    while s.first_success_index is None and s.evaluations < budget:
        props = s.propose(min(batch, budget - s.evaluations - len(s.pending)) or 1)
        if not props and not s.pending:
            break  # exhausted
        for p in props or list(s.pending.values()):
            s.observe(p.id, oracle(p.terminal))
            if s.first_success_index is not None:
                break
    return s.first_success_index, s
