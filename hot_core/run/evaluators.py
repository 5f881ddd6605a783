"""Stand-in evaluators for tests and quick checks: the `--evaluator` test hook.

`hot design TASK --evaluator MODULE:FUNCTION [--evaluator-option KEY=VALUE ...]`
replaces hot_core.evaluate.evaluate in every worker. An evaluator is called as
FUNCTION(task, design, seed=..., **options) and returns an Evaluation (or a
dict with at least valid, milestones and progress). These two need no physics:

- `synthetic`: a deterministic score from the structure's canonical id, with an
  optional sleep, so a run's scheduling, store and resume can be exercised in
  seconds. Success is planted on a fraction of structures.
- `faulty`: wraps another evaluator and misbehaves on chosen proposal ids
  (provenance.proposal_id): raises, hangs (sleeps far past any timeout),
  returns a NaN progress or loss, or kills its own process.
"""
from __future__ import annotations

import hashlib
import os
import time

from hot_core.evaluate import Evaluation


def _unit(text: str, salt: str) -> float:
    h = hashlib.sha256(f"{salt}|{text}".encode()).digest()
    return int.from_bytes(h[:8], "big") / 2 ** 64


def synthetic(task: str, design, seed: int = 0, sleep_s: float = 0.0, success_rate: float = 0.05,
              stages: int | None = None, busy: bool = False, jitter_s: float = 0.0) -> Evaluation:
    """Milestones from a hash of the structure's canonical id (not the seed: the same tool
    scores the same). sleep_s of wall time per call; busy=True spins the CPU instead.
    jitter_s adds a sleep drawn from the OS's entropy (never repeatable), so that results
    come back in another order each run, as real evaluations of different lengths do."""
    if jitter_s > 0:
        sleep_s = sleep_s + jitter_s * int.from_bytes(os.urandom(4), "big") / 2 ** 32
    from hot_core.tasks import load_task
    t = load_task(task)
    n = int(stages if stages is not None else len(t.milestones))
    key = t.grammar().structure_key(design.structure) if hasattr(design, "structure") else str(design)
    if sleep_s > 0:
        if busy:
            end = time.perf_counter() + sleep_s
            while time.perf_counter() < end:
                pass
        else:
            time.sleep(sleep_s)
    u = _unit(key, "success")
    success = u < success_rate
    if success:
        m, prog = n, 1.0
    else:
        # Geometric milestone depth: most tools fail early, a few get close.
        v = _unit(key, "milestones")
        m = min(n - 1, int(v * v * n))
        prog = _unit(key, "progress")
    return Evaluation(task=task, valid=True, feasible=True, success=success, milestones=m, milestones_total=n,
                      progress=prog, loss=float(10.0 * (n - m) - prog), core_seconds=0.0,
                      optimizer="synthetic", seed=seed, reason="synthetic evaluator")


def _ids(x) -> set:
    if x is None:
        return set()
    if isinstance(x, (int, float)):
        return {int(x)}
    if isinstance(x, str):
        return {int(v) for v in x.split(",") if v.strip()}
    return {int(v) for v in x}


def faulty(task: str, design, seed: int = 0, raise_on=None, hang_on=None, nan_on=None, nan_loss_on=None,
           exit_on=None, hang_s: float = 3600.0, inner: str = "hot_core.run.evaluators:synthetic",
           **inner_options):
    """Misbehave on the listed proposal ids (ints, lists or 'a,b,c'); otherwise call `inner`."""
    from hot_core.run.worker import load_evaluator
    pid = int((getattr(design, "provenance", None) or {}).get("proposal_id", -1))
    if pid in _ids(raise_on):
        raise RuntimeError(f"injected fault: evaluator raised on proposal {pid}")
    if pid in _ids(hang_on):
        time.sleep(hang_s)
    if pid in _ids(exit_on):
        os._exit(17)  # a worker that dies without a word (segfault-like)
    ev = load_evaluator(inner)(task, design, seed=seed, **inner_options)
    if pid in _ids(nan_on):
        ev.progress = float("nan")
    if pid in _ids(nan_loss_on):
        ev.loss = float("nan")
    return ev
