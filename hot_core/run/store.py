"""The run directory's SQLite store: one file, `run.sqlite`, shared with the searcher.

hot_core.search.SearchStore owns the tables meta/events/proposals/evaluations
(the searcher's replayable state). This module adds run_* tables beside them
in the same file: the run's settings, every finished evaluation in full (the
Design JSON with its action, trajectory and provenance, milestones, progress,
loss, success, valid, timings, worker), one row per session for
utilization across resumes, and each finished step of stage 2 (run_stage2).

Crash order: a result is committed here *before* the searcher observes it. If
the process dies between the two, the resumed run finds the proposal pending
in the searcher but finished here, and feeds the stored outcome back instead
of evaluating it again. So no finished evaluation is lost or repeated.

Results are recorded in proposal order (so that a run repeats itself, see
design_run.py). A result that arrives before those of earlier proposals is
parked (run_parked) the moment it arrives and moved to run_evaluations, in the
same transaction, when its turn comes; a resumed run takes parked results as
finished instead of evaluating them again.
"""
from __future__ import annotations

import json
import sqlite3
import time
from pathlib import Path

STORE_NAME = "run.sqlite"
FORMAT = "hot-run-store-v1"

SCHEMA = """
CREATE TABLE IF NOT EXISTS run_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS run_evaluations (
    proposal_id INTEGER PRIMARY KEY, eval_index INTEGER NOT NULL UNIQUE, phase TEXT NOT NULL,
    space_id TEXT NOT NULL, valid INTEGER NOT NULL, feasible INTEGER NOT NULL, success INTEGER NOT NULL,
    milestones INTEGER NOT NULL, milestones_total INTEGER, progress REAL NOT NULL, loss REAL,
    reason TEXT NOT NULL, worker TEXT NOT NULL, wall_s REAL NOT NULL, core_s REAL NOT NULL,
    started_at REAL NOT NULL, finished_at REAL NOT NULL, session INTEGER NOT NULL, design TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS run_sessions (
    id INTEGER PRIMARY KEY, started_at REAL NOT NULL, ended_at REAL, backend TEXT NOT NULL,
    workers INTEGER NOT NULL, evaluations_before INTEGER NOT NULL, evaluations_after INTEGER,
    loop_seconds REAL, busy_seconds REAL, status TEXT);
CREATE TABLE IF NOT EXISTS run_parked (
    proposal_id INTEGER PRIMARY KEY, result TEXT NOT NULL, parked_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS run_stage2 (
    proposal_id INTEGER NOT NULL, step TEXT NOT NULL, result TEXT NOT NULL, finished_at REAL NOT NULL,
    PRIMARY KEY (proposal_id, step));
"""

COLUMNS = ("proposal_id", "eval_index", "phase", "space_id", "valid", "feasible", "success", "milestones",
           "milestones_total", "progress", "loss", "reason", "worker", "wall_s", "core_s", "started_at",
           "finished_at", "session")


def store_path(run_dir) -> Path:
    return Path(run_dir) / STORE_NAME


def find_run_dir(path) -> Path:
    """The run directory at `path`, or the one run directory directly inside it (`hot demo`
    keeps its run in OUT/run): `hot plot demo_out` and `hot design --resume demo_out` work."""
    path = Path(path)
    if store_path(path).is_file() or not path.is_dir():
        return path
    inside = sorted(p for p in path.iterdir() if store_path(p).is_file())
    if len(inside) == 1:
        return inside[0]
    if inside:
        raise ValueError(f"{path} holds {len(inside)} design runs ({', '.join(p.name for p in inside)}); name one")
    return path


class RunStore:
    def __init__(self, run_dir, busy_timeout_s: float = 30.0, create: bool = True):
        self.path = store_path(run_dir)
        if not create and not self.path.is_file():
            raise FileNotFoundError(f"no design run in {run_dir} (missing {STORE_NAME})")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.db = sqlite3.connect(str(self.path), timeout=busy_timeout_s, isolation_level=None)
        self.db.execute("PRAGMA journal_mode=WAL")
        # FULL: a finished evaluation must survive a power cut, not only a kill -9.
        self.db.execute("PRAGMA synchronous=FULL")
        self.db.executescript(SCHEMA)

    def close(self):
        self.db.close()

    # -- settings -------------------------------------------------------------
    def settings(self) -> dict:
        return {k: json.loads(v) for k, v in self.db.execute("SELECT key, value FROM run_meta")}

    def init_settings(self, settings: dict):
        settings = json.loads(json.dumps(dict(settings, format=FORMAT)))
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.executemany("INSERT OR REPLACE INTO run_meta VALUES (?, ?)",
                                [(k, json.dumps(v)) for k, v in settings.items()])
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise

    # -- evaluations ----------------------------------------------------------
    def add(self, row: dict, design: dict):
        vals = [row[c] for c in COLUMNS] + [json.dumps(design, separators=(",", ":"))]
        self.db.execute("BEGIN IMMEDIATE")
        try:
            self.db.execute(f"INSERT INTO run_evaluations ({', '.join(COLUMNS)}, design) "
                            f"VALUES ({', '.join('?' * (len(COLUMNS) + 1))})", vals)
            self.db.execute("DELETE FROM run_parked WHERE proposal_id = ?", (int(row["proposal_id"]),))
            self.db.execute("COMMIT")
        except BaseException:
            self.db.execute("ROLLBACK")
            raise

    def rows(self, with_design: bool = False) -> list[dict]:
        cols = COLUMNS + (("design",) if with_design else ())
        out = []
        for r in self.db.execute(f"SELECT {', '.join(cols)} FROM run_evaluations ORDER BY eval_index"):
            d = dict(zip(cols, r))
            if with_design:
                d["design"] = json.loads(d["design"])
            out.append(d)
        return out

    def row(self, proposal_id: int, with_design: bool = False) -> dict | None:
        cols = COLUMNS + (("design",) if with_design else ())
        r = self.db.execute(f"SELECT {', '.join(cols)} FROM run_evaluations WHERE proposal_id = ?",
                            (int(proposal_id),)).fetchone()
        if r is None:
            return None
        d = dict(zip(cols, r))
        if with_design:
            d["design"] = json.loads(d["design"])
        return d

    def design(self, proposal_id: int) -> dict | None:
        r = self.db.execute("SELECT design FROM run_evaluations WHERE proposal_id = ?", (int(proposal_id),)).fetchone()
        return None if r is None else json.loads(r[0])

    # -- results waiting for their turn ----------------------------------------
    def park(self, result: dict):
        """Keep a finished result whose earlier proposals are still running (survives a kill)."""
        self.db.execute("INSERT OR REPLACE INTO run_parked VALUES (?, ?, ?)",
                        (int(result["proposal_id"]), json.dumps(result, separators=(",", ":"), default=str), time.time()))

    def parked(self) -> dict[int, dict]:
        return {int(pid): json.loads(r) for pid, r in self.db.execute("SELECT proposal_id, result FROM run_parked")}

    def count(self) -> int:
        return int(self.db.execute("SELECT COUNT(*) FROM run_evaluations").fetchone()[0])

    # -- stage 2 (hot_core.run.refinement) ---------------------------------------
    def put_stage2(self, proposal_id: int, step: str, result: dict):
        """A finished stage-2 step of one stage-1 success ("robustness" or "refined")."""
        self.db.execute("INSERT OR REPLACE INTO run_stage2 VALUES (?, ?, ?, ?)",
                        (int(proposal_id), step, json.dumps(result, separators=(",", ":"), default=float), time.time()))

    def stage2(self, step: str) -> dict[int, dict]:
        return {int(pid): json.loads(r) for pid, r in
                self.db.execute("SELECT proposal_id, result FROM run_stage2 WHERE step = ?", (step,))}

    # -- sessions -------------------------------------------------------------
    def begin_session(self, backend: str, workers: int, evaluations_before: int) -> int:
        cur = self.db.execute("INSERT INTO run_sessions (started_at, backend, workers, evaluations_before, status) "
                              "VALUES (?, ?, ?, ?, 'running')", (time.time(), backend, int(workers), int(evaluations_before)))
        return int(cur.lastrowid)

    def end_session(self, sid: int, evaluations_after: int, loop_seconds: float, busy_seconds: float, status: str):
        self.db.execute("UPDATE run_sessions SET ended_at = ?, evaluations_after = ?, loop_seconds = ?, "
                        "busy_seconds = ?, status = ? WHERE id = ?",
                        (time.time(), int(evaluations_after), float(loop_seconds), float(busy_seconds), status, int(sid)))

    def close_killed_sessions(self) -> list[int]:
        """Sessions still marked running when no coordinator holds the run (one killed with
        kill -9 never ended its session) are closed as "killed", ended at their last recorded
        activity: the last evaluation they finished, else their start. So the run's wall time
        counts only the time they were alive and working. Returns their ids."""
        rows = self.db.execute("SELECT id, started_at, evaluations_before FROM run_sessions "
                               "WHERE status = 'running' AND ended_at IS NULL").fetchall()
        for sid, started, before in rows:
            last, n, busy = self.db.execute("SELECT MAX(finished_at), COUNT(*), COALESCE(SUM(wall_s), 0) "
                                            "FROM run_evaluations WHERE session = ?", (sid,)).fetchone()
            ended = max(float(started), float(last)) if last is not None else float(started)
            self.db.execute("UPDATE run_sessions SET ended_at = ?, evaluations_after = ?, loop_seconds = ?, "
                            "busy_seconds = ?, status = 'killed' WHERE id = ?",
                            (ended, int(before) + int(n), ended - float(started), float(busy), int(sid)))
        return [int(r[0]) for r in rows]

    def sessions(self) -> list[dict]:
        cols = ("id", "started_at", "ended_at", "backend", "workers", "evaluations_before", "evaluations_after",
                "loop_seconds", "busy_seconds", "status")
        return [dict(zip(cols, r)) for r in self.db.execute(f"SELECT {', '.join(cols)} FROM run_sessions ORDER BY id")]
