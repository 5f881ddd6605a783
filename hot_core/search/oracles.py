"""Oracles that replay recorded outcomes, and the exact statistics of random search.

ReplayOracle reads real evaluations, from a design run's store (run.sqlite,
opened read-only) or from a CSV, so a real run can be replayed under another
searcher. Terminals the record does not hold are invalid (or failures, per
config/search.yaml). The geometric oracles are in hot_core.search.geometric.

random_fsi_median(T, S) is the exact median of random search's first-success
index with S successes among T terminals drawn without replacement.
"""
from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from hot_core.search.categories import Outcome
from hot_core.search.config import search_config
from hot_core.search.store import key_digest


def terminal_id(space, node) -> str:
    """A process-independent id for a terminal (the space's stable id when it has one)."""
    f = getattr(space, "stable_id", None)
    return f(node) if f else key_digest(node.key)


def random_fsi(T: int, S: int, rng: np.random.Generator) -> int:
    """First-success index of uniform sampling without replacement, drawn exactly:
    the rank of the earliest of the S successes in a uniform random order of T."""
    # S distinct positions uniform in 0..T-1 (Floyd's method: no length-T permutation)
    chosen: set = set()
    for j in range(T - S, T):
        r = int(rng.integers(j + 1))
        chosen.add(j if r in chosen else r)
    return min(chosen) + 1


def random_fsi_median(T: int, S: int) -> int:
    """Exact median of the first-success index with S successes among T terminals:
    P(FSI > k) = C(T-k, S) / C(T, S)."""
    lg = math.lgamma
    logc = lambda n, k: lg(n + 1) - lg(k + 1) - lg(n - k + 1)
    lo, hi = 1, T - S + 1
    while lo < hi:
        mid = (lo + hi) // 2
        if math.exp(logc(T - mid, S) - logc(T, S)) <= 0.5:
            hi = mid
        else:
            lo = mid + 1
    return lo


class ReplayOracle:
    """Recorded outcomes by terminal. `path` is a design run's directory or its run.sqlite
    (table run_evaluations, read-only), or a CSV with columns terminal, milestones,
    progress, success, valid, feasible (terminal = the space's stable id; booleans as
    0/1 or true/false)."""

    def __init__(self, space, path, stages: int, missing=None, config=None):
        self.space, self.stages = space, int(stages)
        self.missing = missing or search_config(config)["oracle"]["replay"]["missing"]
        if self.missing not in ("invalid", "failure"):
            raise ValueError("replay oracle: missing must be 'invalid' or 'failure'")
        p = Path(path)
        if p.is_dir():
            # a design run's store (hot_core.run.store.STORE_NAME): named here, not imported, as
            # the run layer imports the search, never the other way (.importlinter)
            p = p / "run.sqlite"
        if not p.is_file():
            raise FileNotFoundError(f"replay record not found: {p}")
        self.records: dict[str, Outcome] = {}
        rows = _store_rows(p) if p.suffix in (".sqlite", ".db") else _csv_rows(p)
        for where, terminal, o in rows:
            try:
                if o.valid:
                    o.check(self.stages)
            except ValueError as exc:
                raise ValueError(f"{p}:{where}: {exc}") from None
            self.records[terminal] = o
        self.terminals = space.terminal_count()

    @property
    def successes(self) -> int:
        return sum(1 for o in self.records.values() if o.valid and o.success)

    def __call__(self, terminal) -> Outcome:
        o = self.records.get(terminal_id(self.space, terminal))
        if o is not None:
            return o
        if self.missing == "invalid":
            return Outcome(0, 0.0, False, False, True)
        return Outcome(0, 0.0, False, True, True)


def _csv_rows(p: Path):
    need = {"terminal", "milestones", "progress", "success", "valid", "feasible"}
    with open(p, newline="") as f:
        rd = csv.DictReader(f)
        lack = need - set(rd.fieldnames or [])
        if lack:
            raise ValueError(f"{p}: missing columns {sorted(lack)}")
        for i, row in enumerate(rd, start=2):
            try:
                o = Outcome(int(row["milestones"]), float(row["progress"]), _bool(row["success"]),
                            _bool(row["valid"]), _bool(row["feasible"]))
            except ValueError as exc:
                raise ValueError(f"{p}:{i}: {exc}") from None
            yield i, row["terminal"], o


def _store_rows(p: Path):
    """run_evaluations of a design run's store, opened read-only."""
    import sqlite3
    db = sqlite3.connect(f"file:{p}?mode=ro", uri=True)
    try:
        cur = db.execute("SELECT eval_index, space_id, milestones, progress, success, valid, feasible "
                         "FROM run_evaluations ORDER BY eval_index")
        for idx, sid, ms, prog, succ, valid, feas in cur:
            yield f"eval {idx}", sid, Outcome(int(ms), float(prog), bool(succ), bool(valid), bool(feas))
    finally:
        db.close()


def _bool(s) -> bool:
    v = str(s).strip().lower()
    if v in ("1", "true", "yes"):
        return True
    if v in ("0", "false", "no", ""):
        return False
    raise ValueError(f"not a boolean: {s!r}")
