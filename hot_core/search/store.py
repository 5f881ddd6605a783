"""SQLite record of a search: its settings, every proposal and every evaluation.

The searcher is deterministic given its seed and the order of its calls, so
the store keeps that order (the events table) and a resumed searcher replays
it, checking each regenerated proposal against the recorded terminal.
"""
from __future__ import annotations

import hashlib
import json
import sqlite3
from pathlib import Path

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (seq INTEGER PRIMARY KEY, kind TEXT NOT NULL, payload TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS proposals (
    id INTEGER PRIMARY KEY, phase TEXT NOT NULL, terminal_digest TEXT NOT NULL,
    terminal_key TEXT NOT NULL, batch_seq INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    proposal_id INTEGER PRIMARY KEY REFERENCES proposals(id), eval_index INTEGER NOT NULL,
    milestones INTEGER, progress REAL, success INTEGER, valid INTEGER, feasible INTEGER,
    category INTEGER);
"""
FORMAT = "hot-search-store-v1"


def key_digest(key) -> str:
    return hashlib.sha256(repr(key).encode()).hexdigest()[:32]


class SearchStore:
    """One search per file. Every write is committed before the call returns."""

    def __init__(self, path: str | Path, busy_timeout_s: float = 30.0):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path), timeout=busy_timeout_s, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        self.db.execute("PRAGMA synchronous=NORMAL")
        self.db.executescript(SCHEMA)

    def close(self):
        self.db.close()

    # -- settings -----------------------------------------------------------
    def meta(self) -> dict:
        return {k: json.loads(v) for k, v in self.db.execute("SELECT key, value FROM meta")}

    def init_meta(self, settings: dict):
        """Record the settings of a new search, or check them against a stored one."""
        old = self.meta()
        settings = json.loads(json.dumps(dict(settings, format=FORMAT)))
        if old:
            diff = sorted(k for k in set(old) | set(settings) if old.get(k) != settings.get(k))
            if diff:
                raise ValueError(f"{self.path}: the stored search has other settings ({', '.join(diff)}); "
                                 f"stored {[old.get(k) for k in diff]}, asked {[settings.get(k) for k in diff]}")
            return
        with self.db:
            self.db.execute("BEGIN")
            self.db.executemany("INSERT INTO meta VALUES (?, ?)",
                                [(k, json.dumps(v)) for k, v in settings.items()])

    # -- events -------------------------------------------------------------
    def events(self):
        for seq, kind, payload in self.db.execute("SELECT seq, kind, payload FROM events ORDER BY seq"):
            yield seq, kind, json.loads(payload)

    def log_propose(self, k: int, proposals, digests):
        self.db.execute("BEGIN IMMEDIATE")
        try:
            cur = self.db.execute("INSERT INTO events (kind, payload) VALUES ('propose', ?)",
                                  (json.dumps({"k": k, "ids": [p.id for p in proposals], "digests": digests}),))
            seq = cur.lastrowid
            self.db.executemany("INSERT INTO proposals VALUES (?, ?, ?, ?, ?)",
                                [(p.id, p.phase, d, repr(p.terminal.key)[:2000], seq) for p, d in zip(proposals, digests)])
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise

    def log_observe(self, proposal_id: int, outcome, category, eval_index: int):
        o = outcome.as_dict()
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute("INSERT INTO events (kind, payload) VALUES ('observe', ?)",
                            (json.dumps({"id": proposal_id, "outcome": o}),))
            self.db.execute("INSERT INTO evaluations VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                            (proposal_id, eval_index, o["milestones"], o["progress"], int(o["success"]),
                             int(o["valid"]), int(o["feasible"]), category))
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise

    def evaluations(self) -> list[dict]:
        cols = ("proposal_id", "eval_index", "milestones", "progress", "success", "valid", "feasible", "category")
        rows = self.db.execute(f"SELECT {', '.join(cols)} FROM evaluations ORDER BY eval_index")
        return [dict(zip(cols, r)) for r in rows]
