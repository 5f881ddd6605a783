"""Real evaluation outcomes shared by every run on this machine: one SQLite file.

An evaluation is deterministic (hot_core.evaluate: every budget is a count), so
its result is a function of what went into it: the task's configuration, the
code that simulates and judges it, the tool's structure, the stage-1 seed, the
evaluator and its options. This store keys each real result (and the arm's
verdict on it, where the run verified one) by exactly that, so that a design
run, a benchmark or a resumed run never pays twice for the same evaluation:

    store = OutcomeStore(default_path())
    key = outcome_key(evaluation_digest(task, evaluator, options), design, seed)
    hit = store.get(key)          # {"result": {...}, "arm": {...} or None} or None
    store.put(key, task, result); store.put_arm(key, verdict)

The digest covers the parsed task YAML, config/assets.yaml and config/arm.yaml,
the source of every module below the search (everything but hot_core's run,
search, space, commands and benchmarks code and its CLI) and the versions of
the numerical libraries, so an edit to any of them starts a fresh set of
keys; the search's own code is left out, so a searcher tried anew replays the
outcomes it shares with earlier runs. Only results the evaluator itself
produced are stored: a worker killed on its crash guard, a lost Ray task, is
never evidence.
"""
from __future__ import annotations

import functools
import hashlib
import json
import sqlite3
import time
from pathlib import Path

FORMAT = "hot-outcomes-v1"
STORE_FILE = "outcomes.sqlite"

SCHEMA = """
CREATE TABLE IF NOT EXISTS outcomes (
    key TEXT PRIMARY KEY, task TEXT NOT NULL, digest TEXT NOT NULL, result TEXT NOT NULL,
    arm TEXT, created_at REAL NOT NULL);
CREATE INDEX IF NOT EXISTS outcomes_task ON outcomes (task, digest);
"""

# result fields that describe one execution of a job, not the evaluation's outcome
_RUN_FIELDS = ("proposal_id", "worker", "wall_s", "started_at", "finished_at", "cached")

# hot_core's parts no evaluation runs (the search, the CLI, stage 2, rendering): their code does
# not change what an evaluation returns, so a change there keeps the store
_NOT_EVALUATION = ("run", "search", "commands", "benchmarks", "space", "shape", "cli.py", "arguments.py", "render.py")


def default_path() -> Path:
    from hot_core.space import cache_dir
    return cache_dir() / STORE_FILE


class OutcomeStore:
    def __init__(self, path, busy_timeout_s: float = 30.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path), timeout=busy_timeout_s, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.executescript(SCHEMA)

    def close(self):
        self.db.close()

    def get(self, key: str) -> dict | None:
        r = self.db.execute("SELECT result, arm FROM outcomes WHERE key = ?", (key,)).fetchone()
        if r is None:
            return None
        return {"result": json.loads(r[0]), "arm": None if r[1] is None else json.loads(r[1])}

    def put(self, key: str, task: str, digest: str, result: dict):
        kept = {k: v for k, v in result.items() if k not in _RUN_FIELDS}
        self.db.execute("INSERT OR IGNORE INTO outcomes (key, task, digest, result, arm, created_at) "
                        "VALUES (?, ?, ?, ?, NULL, ?)",
                        (key, task, digest, json.dumps(kept, separators=(",", ":"), default=str), time.time()))

    def put_arm(self, key: str, verdict: dict):
        self.db.execute("UPDATE outcomes SET arm = ? WHERE key = ?",
                        (json.dumps(verdict, separators=(",", ":"), default=str), key))

    def count(self, task: str | None = None, digest: str | None = None) -> int:
        q, args = "SELECT COUNT(*) FROM outcomes WHERE 1", []
        if task is not None:
            q, args = q + " AND task = ?", args + [task]
        if digest is not None:
            q, args = q + " AND digest = ?", args + [digest]
        return int(self.db.execute(q, args).fetchone()[0])


def replayed(stored: dict, proposal_id: int) -> dict:
    """A stored outcome as the result of a job: what a worker would have returned, marked as
    read from the store (no worker ran; core_seconds stays what the evaluation cost)."""
    now = time.time()
    return dict(stored["result"], proposal_id=proposal_id, worker="outcome store", wall_s=0.0,
                started_at=now, finished_at=now, cached=True)


def _canonical(obj) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def _code_digest() -> str:
    import hot_core
    root = Path(hot_core.__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        rel = p.relative_to(root)
        if rel.parts[0] in _NOT_EVALUATION:
            continue
        h.update(str(rel).encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def _library_versions() -> dict:
    import cma
    import mujoco
    import numpy
    import scipy
    return {"mujoco": mujoco.__version__, "numpy": numpy.__version__, "scipy": scipy.__version__,
            "cma": getattr(cma, "__version__", "?")}


@functools.lru_cache(maxsize=64)
def evaluation_digest(task: str, evaluator: str, options_json: str = "{}") -> str:
    """What an evaluation's result depends on besides the structure and the seed (module
    docstring), as one hex digest."""
    import yaml

    from hot_core import config_dir
    from hot_core.tasks import load_task
    cfg = config_dir()
    parts = {"format": FORMAT, "task": load_task(task).digest,
             "assets": yaml.safe_load((cfg / "assets.yaml").read_text()),
             "arm": yaml.safe_load((cfg / "arm.yaml").read_text()),
             "evaluator": evaluator, "options": json.loads(options_json),
             "code": _code_digest(), "libraries": _library_versions()}
    return hashlib.sha256(_canonical(parts).encode()).hexdigest()


def outcome_key(digest: str, design: dict, seed: int) -> str:
    """The key of one evaluation: the digest, the tool as the simulator builds it (its
    structure and, after stage 2, its shape) and the stage-1 seed."""
    tool = {"structure": design.get("structure"), "shape": design.get("shape")}
    return hashlib.sha256(_canonical([digest, tool, int(seed)]).encode()).hexdigest()
