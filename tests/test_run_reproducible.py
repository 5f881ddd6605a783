"""The same task, seed and worker count give the same run: the same structures evaluated in
the same order with the same outcomes and the same first-success index, although two
parallel workers finish in another order each time, and after a kill -9 and a resume
(results are observed in proposal order: config/run.yaml schedule)."""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from processes import ROOT, repo_env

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
    args = ["torque_bolt", "--grammar", "max_head_links=2", "--budget", "48", "--calibration", "8", "--workers", "2",
            "--seed", "6", "--keep-going", *SYNTH]
    a = _finish(_design(*args, "--out", str(tmp_path / "a")))
    b = _finish(_design(*args, "--out", str(tmp_path / "b")))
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
    inversions = sum(1 for k in "ab" for x, y in zip(seqs[k], seqs[k][1:]) if x[7] > y[7])
    assert inversions > 0, "the workers finished in proposal order: nothing was reordered"


@pytest.mark.timeout(300)
def test_torque_bolt_seed_0_two_workers_twice(tmp_path):
    """`hot design torque_bolt --seed 0 --workers 2` with real MuJoCo evaluations, twice (a small
    budget and the 2-head grammar keep it to seconds)."""
    args = ["torque_bolt", "--seed", "0", "--workers", "2", "--budget", "12", "--calibration", "6",
            "--grammar", "max_head_links=2"]
    runs = [_finish(_design(*args, "--out", str(tmp_path / k))) for k in "ab"]
    seqs = [[r[:7] for r in _sequence(tmp_path / k)] for k in "ab"]
    assert len(seqs[0]) == runs[0]["evaluations"] >= 6 and seqs[0] == seqs[1]
    assert runs[0]["first_success_index"] == runs[1]["first_success_index"]
    assert any(r[3] > 0 for r in seqs[0]), "no evaluation reached a milestone: the comparison says little"
