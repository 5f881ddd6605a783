"""kill -9 a real `hot design` subprocess mid-way, resume it, and check that no finished
evaluation is lost or repeated (the synthetic evaluator keeps this to seconds)."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from hot_core.run import RunStore
from processes import repo_env, stored_evaluations

ROOT = Path(__file__).resolve().parents[1]
BUDGET = 48


def _cmd(*args):
    return [sys.executable, "-m", "hot_core.cli", "design", *args]


def test_kill9_then_resume_loses_and_repeats_nothing(tmp_path):
    run_dir = tmp_path / "run"
    db = run_dir / "run.sqlite"
    first = subprocess.Popen(
        _cmd("holding", "--budget", str(BUDGET), "--calibration", "8", "--workers", "2", "--seed", "3",
             "--evaluator", "hot_core.run.evaluators:synthetic", "--evaluator-option", "sleep_s=0.25",
             "--evaluator-option", "success_rate=0", "--out", str(run_dir), "--no-progress"),
        cwd=ROOT, env=repo_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 120
    while stored_evaluations(db) < 12:
        assert first.poll() is None, first.stderr.read().decode()
        assert time.monotonic() < deadline, "the first run made no progress"
        time.sleep(0.1)
    os.killpg(first.pid, signal.SIGKILL)  # the coordinator and its workers, no chance to clean up
    first.wait()
    assert first.returncode == -signal.SIGKILL

    store = RunStore(run_dir, create=False)
    before = {r["proposal_id"]: r for r in store.rows(with_design=True)}
    # The crash window between storing a result and the searcher observing it: a result
    # already stored for a proposal the searcher still holds as pending must be reused.
    pending = [pid for (pid,) in store.db.execute(
        "SELECT id FROM proposals WHERE id NOT IN (SELECT proposal_id FROM evaluations) ORDER BY id")]
    store.close()
    assert 12 <= len(before) < BUDGET
    assert pending, "a run killed mid-way has evaluations in flight"
    planted = pending[0]
    st = RunStore(run_dir)
    design = {"schema": "hot.design", "version": 1, "task": "holding", "structure": {}, "provenance": {"planted": True}}
    st.add({"proposal_id": planted, "eval_index": len(before) + 1, "phase": "calibration", "space_id": "planted",
            "valid": 1, "feasible": 1, "success": 0, "milestones": 0, "milestones_total": 1, "progress": 0.123,
            "loss": 1.0, "reason": "stored just before the kill", "worker": "test", "wall_s": 0.0, "core_s": 0.0,
            "started_at": 0.0, "finished_at": 0.0, "session": 1}, design)
    st.close()

    out = subprocess.run(_cmd("--resume", str(run_dir), "--json", "--no-progress"), cwd=ROOT, env=repo_env(),
                         capture_output=True, text=True, timeout=180)
    assert out.returncode == 1, out.stderr  # no success planted: 1 = budget spent without one
    summary = json.loads(out.stdout)
    assert summary["evaluations"] == BUDGET and summary["status"] == "finished"
    assert summary["recovered_results"] == 1 and summary["sessions"] == 2

    store = RunStore(run_dir, create=False)
    rows = store.rows(with_design=True)
    search_evals = store.db.execute("SELECT proposal_id, eval_index FROM evaluations ORDER BY eval_index").fetchall()
    sessions = store.sessions()
    store.close()
    assert [r["eval_index"] for r in rows] == list(range(1, BUDGET + 1))
    assert len({r["proposal_id"] for r in rows}) == BUDGET
    real = [r for r in rows if r["proposal_id"] != planted]
    assert len({r["space_id"] for r in real}) == len(real), "a terminal was evaluated twice"
    # The searcher's record and the run's agree evaluation by evaluation.
    assert [(r["proposal_id"], r["eval_index"]) for r in rows] == [tuple(x) for x in search_evals]
    after = {r["proposal_id"]: r for r in rows}
    for pid, r in before.items():
        assert after[pid] == r, f"finished evaluation {pid} changed on resume"
    assert after[planted]["reason"] == "stored just before the kill" and after[planted]["progress"] == 0.123
    assert {r["session"] for r in rows} == {1, 2}
    # the kill left no end mark: the resume closed that session as killed, at its last activity
    assert sessions[0]["status"] == "killed" and sessions[1]["status"] == "finished"
    assert sessions[0]["ended_at"] is not None and sessions[0]["ended_at"] <= sessions[1]["started_at"]
    # each stored Design carries its own evaluation and provenance
    d = after[real[-1]["proposal_id"]]["design"]
    assert d["schema"] == "hot.design" and d["provenance"]["eval_index"] == real[-1]["eval_index"]
    assert d["evaluation"]["milestones"] == real[-1]["milestones"]
    best = json.loads((run_dir / "best_design.json").read_text())
    assert best["evaluation"]["progress"] == max(r["progress"] for r in rows if r["valid"])


def test_resume_refuses_changed_settings_and_missing_runs(tmp_path):
    out = subprocess.run(_cmd("--resume", str(tmp_path / "nothing"), "--json"), cwd=ROOT, env=repo_env(),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "no design run" in out.stderr
    out = subprocess.run(_cmd("--resume", str(tmp_path), "--seed", "4"), cwd=ROOT, env=repo_env(),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--resume DIR continues a stored run" in out.stderr


def test_one_coordinator_per_run_dir(tmp_path):
    import fcntl

    from hot_core.run import DesignRun
    run_dir = tmp_path / "r"
    s = DesignRun.create("holding", run_dir, budget=3, calibration=2, backend="serial",
                         evaluator="hot_core.run.evaluators:synthetic", progress=False).run()
    assert s["evaluations"] == 3
    with open(run_dir / "run.lock", "a+") as held:  # as a live coordinator holds it
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(ValueError, match="in use by a running design run"):
            DesignRun.resume(run_dir, budget=5, backend="serial", progress=False).run()
    s = DesignRun.resume(run_dir, budget=5, backend="serial", progress=False).run()
    assert s["evaluations"] == 5 and s["sessions"] == 2
