"""A worker that raises, one that hangs past its timeout, one that returns NaN and one that
dies are each recorded as an invalid evaluation with its reason, and the run finishes.
Faults are injected through the documented --evaluator hook (hot_core.run.evaluators:faulty)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from hot_core.run import DesignRun, RunStore
from processes import repo_env

ROOT = Path(__file__).resolve().parents[1]


def test_local_backend_records_faults_invalid_and_finishes(tmp_path):
    run_dir = tmp_path / "faults"
    out = subprocess.run(
        [sys.executable, "-m", "hot_core.cli", "design", "holding", "--budget", "16", "--calibration", "6",
         "--workers", "2", "--timeout", "2.5", "--evaluator", "hot_core.run.evaluators:faulty",
         "--evaluator-option", "raise_on=1", "--evaluator-option", "hang_on=2", "--evaluator-option", "nan_on=4",
         "--evaluator-option", "exit_on=7", "--evaluator-option", "nan_loss_on=9",
         "--evaluator-option", "sleep_s=0.05", "--evaluator-option", "success_rate=0",
         "--out", str(run_dir), "--json", "--no-progress"],
        cwd=ROOT, env=repo_env(), capture_output=True, text=True, timeout=200)
    assert out.returncode == 1, out.stderr[-3000:]
    s = json.loads(out.stdout)
    assert s["evaluations"] == 16 and s["status"] == "finished"
    assert s["invalid"] == 5
    assert s["replaced_workers"] == 2  # the hung one and the dead one
    store = RunStore(run_dir, create=False)
    rows = {r["proposal_id"]: r for r in store.rows()}
    search = dict(store.db.execute("SELECT proposal_id, valid FROM evaluations").fetchall())
    store.close()
    why = {pid: rows[pid]["reason"] for pid in (1, 2, 4, 7, 9)}
    assert "raised RuntimeError: injected fault" in why[1]
    assert "timed out after 2.5 s" in why[2] and rows[2]["wall_s"] >= 2.5
    assert "non-finite progress" in why[4]
    assert "worker process died (exit code 17)" in why[7]
    assert "NaN loss" in why[9]
    for pid in why:
        assert rows[pid]["valid"] == 0 and search[pid] == 0  # no evidence for the searcher either
    assert sum(1 for r in rows.values() if r["valid"]) == 11


def test_serial_backend_records_raise_and_nan(tmp_path):
    dr = DesignRun.create("holding", tmp_path / "serial", budget=8, calibration=4, backend="serial",
                          evaluator="hot_core.run.evaluators:faulty",
                          evaluator_options={"raise_on": [0], "nan_on": [3], "success_rate": 0.0}, progress=False)
    s = dr.run()
    assert s["evaluations"] == 8 and s["invalid"] == 2 and s["workers"] == 1
    assert set(s["invalid_reasons"]) == {"raised RuntimeError", "evaluator returned a non-finite progress (nan)"}


def test_bad_input_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="unknown task 'no_such_task'"):
        DesignRun.create("no_such_task", tmp_path / "a")
    with pytest.raises(ValueError, match="cannot import"):
        DesignRun.create("holding", tmp_path / "b", evaluator="no_such_module:f")
    with pytest.raises(ValueError, match="MODULE:FUNCTION"):
        DesignRun.create("holding", tmp_path / "c", evaluator="hot_core.run.evaluators")
    with pytest.raises(ValueError, match="unknown backend"):
        DesignRun.create("holding", tmp_path / "d", backend="mpi")
    with pytest.raises(ValueError, match="budget must be at least 1"):
        DesignRun.create("holding", tmp_path / "e", budget=0)
    out = subprocess.run([sys.executable, "-m", "hot_core.cli", "design", "holding", "--budget", "-3"],
                         cwd=ROOT, env=repo_env(), capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "--budget must be at least 1" in out.stderr
