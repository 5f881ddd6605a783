"""The same task and seed give the same run with any number of workers: the same structures
evaluated in the same order with the same outcomes and the same first-success index,
although parallel workers finish in another order each time, and after a kill -9 and a
resume (results are observed in proposal order and the lag is a run setting:
config/run.yaml schedule). Real evaluations repeat bit for bit, and a run that reads them
from the machine's outcome store sees exactly what evaluating them again gives."""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from processes import ROOT, repo_env
from task_path import any_simulated_task

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path

SYNTH = ["--evaluator", "hot_core.run.evaluators:synthetic", "--evaluator-option", "sleep_s=0.02",
         "--evaluator-option", "jitter_s=0.12", "--evaluator-option", "success_rate=0.02"]


def _design(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "hot_core.cli", "design", *args, "--json", "--no-progress"],
                            cwd=ROOT, env=repo_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _sequence(run_dir):
    if not (run_dir / "run.sqlite").exists():
        return []
    con = sqlite3.connect(f"file:{run_dir / 'run.sqlite'}?mode=ro", uri=True, timeout=10)
    try:
        return con.execute("SELECT eval_index, proposal_id, space_id, milestones, success, valid, round(progress, 9), "
                           "finished_at FROM run_evaluations ORDER BY eval_index").fetchall()
    except sqlite3.OperationalError:
        return []
    finally:
        con.close()


def _finish(proc, timeout=240):
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode in (0, 1), err[-2000:]
    return json.loads(out)


@pytest.mark.timeout(300)
def test_parallel_runs_and_a_resumed_run_repeat_themselves(tmp_path):
    args = [TASK, "--grammar", "max_head_links=2", "--budget", "48", "--calibration", "8",
            "--seed", "6", "--keep-going", *SYNTH]
    a = _finish(_design(*args, "--workers", "1", "--out", str(tmp_path / "a")))
    b = _finish(_design(*args, "--workers", "2", "--out", str(tmp_path / "b")))
    args += ["--workers", "2"]
    # the third is killed mid-run (coordinator and workers, no chance to clean up), then resumed
    c = _design(*args, "--out", str(tmp_path / "c"), start_new_session=True)
    end = time.monotonic() + 120
    while len(_sequence(tmp_path / "c")) < 20:
        assert c.poll() is None, c.communicate()
        assert time.monotonic() < end, "the run made no progress"
        time.sleep(0.05)
    os.killpg(c.pid, signal.SIGKILL)
    c.wait()
    c = _finish(_design("--resume", str(tmp_path / "c")))
    assert c["sessions"] == 2
    seqs = {k: _sequence(tmp_path / k) for k in "abc"}
    same = {k: [r[:7] for r in s] for k, s in seqs.items()}
    assert len(same["a"]) == 48 and same["a"] == same["b"] == same["c"]
    assert sum(r[5] for r in same["a"]) == 48 and {r[3] for r in same["a"]} >= {0, 1}   # valid, varied outcomes
    assert a["first_success_index"] == b["first_success_index"] == c["first_success_index"]
    # ... although results came back out of proposal order (the check above could fail)
    inversions = sum(1 for k in "bc" for x, y in zip(seqs[k], seqs[k][1:]) if x[7] > y[7])
    assert inversions > 0, "the workers finished in proposal order: nothing was reordered"


@pytest.mark.timeout(400)
def test_real_evaluations_repeat_with_one_or_two_workers_and_from_the_outcome_store(tmp_path):
    """`hot design TASK --seed 0` with real MuJoCo evaluations (a task from the task path): with 1 worker and no
    outcome store, with 2 workers filling a fresh store, and with 2 workers reading it back (a
    small budget and the 2-head grammar keep it to seconds)."""
    store = tmp_path / "outcomes.sqlite"
    args = [TASK, "--seed", "0", "--budget", "12", "--calibration", "6", "--grammar", "max_head_links=2"]
    runs = [_finish(_design(*args, "--workers", "1", "--outcome-store", "off", "--out", str(tmp_path / "a"))),
            _finish(_design(*args, "--workers", "2", "--outcome-store", str(store), "--out", str(tmp_path / "b"))),
            _finish(_design(*args, "--workers", "2", "--outcome-store", str(store), "--out", str(tmp_path / "c")))]
    seqs = [[r[:7] for r in _sequence(tmp_path / k)] for k in "abc"]
    assert len(seqs[0]) == runs[0]["evaluations"] >= 6 and seqs[0] == seqs[1] == seqs[2]
    assert runs[0]["first_success_index"] == runs[1]["first_success_index"] == runs[2]["first_success_index"]
    # outcomes that differ (milestones, or progress within the first): the comparison says something
    assert len({(r[3], r[6]) for r in seqs[0]}) > 3, "every evaluation ended alike: the comparison says little"
    assert runs[0]["outcome_store"] is None and runs[1]["from_outcome_store"] == 0
    assert runs[2]["from_outcome_store"] == runs[2]["evaluations"], runs[2]
    # every stored result is the one a fresh evaluation gave, loss and all, bit for bit
    def losses(k):
        con = sqlite3.connect(f"file:{tmp_path / k / 'run.sqlite'}?mode=ro", uri=True)
        try:
            return con.execute("SELECT space_id, loss, core_s, reason FROM run_evaluations ORDER BY eval_index").fetchall()
        finally:
            con.close()
    a, b, c = losses("a"), losses("b"), losses("c")
    assert [(r[0], r[1], r[3]) for r in a] == [(r[0], r[1], r[3]) for r in b]
    assert c == b        # read back: the same outcome, and the cost the evaluation had
