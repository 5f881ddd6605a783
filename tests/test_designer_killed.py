"""A design run whose designer node is killed with kill -9, three times, then resumed to its
end: each killed session is closed as "killed" at its last recorded activity, so the
summary's wall time over all sessions is the time the sessions were alive (within 5 %), not
the time since the first one started."""
import json
import sqlite3
import subprocess
import sys
import time

import pytest
from processes import ROOT, domain_id, ros_env, stop, stored_evaluations

pytest.importorskip("rclpy")

DOMAIN = domain_id(51)


def _designer(out_dir, *params):
    args = [sys.executable, "-m", "hot_ros.designer", "--ros-args", "-p", "task:=holding", "-p", "calibration:=4",
            "-p", "backend:=serial", "-p", f"output_dir:={out_dir}",
            "-p", "evaluator:=hot_core.run.evaluators:synthetic",
            "-p", "evaluator_options:='{\"sleep_s\": 0.2, \"success_rate\": 0.0}'"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, cwd=ROOT, env=ros_env(DOMAIN), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


def _sessions(db):
    """The run's sessions (none before its store has its tables)."""
    if not db.exists():
        return []
    con = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=5)
    try:
        return con.execute("SELECT id, started_at, ended_at, status FROM run_sessions ORDER BY id").fetchall()
    except sqlite3.OperationalError:
        return []
    finally:
        con.close()


@pytest.mark.timeout(180)
def test_killed_sessions_count_only_their_live_time(tmp_path):
    run_dir = tmp_path / "run"
    db = run_dir / "run.sqlite"
    kills = []
    for i in range(3):
        proc = _designer(run_dir, "budget:=100000", *(["resume:=true"] if i else []))
        try:
            end = time.monotonic() + 90
            before = stored_evaluations(db)
            # this session has begun and finished evaluations for a few seconds
            while not (len(_sessions(db)) == i + 1 and stored_evaluations(db) >= before + 10):
                assert proc.poll() is None, proc.stdout.read()
                assert time.monotonic() < end, "the design run made no progress"
                time.sleep(0.1)
            time.sleep(2.0)
            kills.append(time.time())
            proc.kill()                        # kill -9: no session end, no summary
            proc.wait(timeout=10)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert _sessions(db)[-1][3] == "running" and _sessions(db)[-1][2] is None
    time.sleep(3.0)                           # down time, which no session may count
    total = stored_evaluations(db)
    assert total + 20 < 120, total           # holding has 120 tools: the resumed run ends on its budget
    assert not (run_dir / "summary.json").exists()   # no killed session wrote one
    proc = _designer(run_dir, f"budget:={total + 20}", "resume:=true")
    try:
        end = time.monotonic() + 90
        while not (run_dir / "summary.json").exists():   # the node stays up after its run ends
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < end, "the resumed run did not finish"
            time.sleep(0.2)
    finally:
        stop(proc)
    assert proc.returncode == 0, proc.stdout.read()[-3000:]
    sessions = _sessions(db)
    assert [s[3] for s in sessions] == ["killed"] * 3 + ["finished"], sessions
    for (sid, started, ended, _status), killed_at in zip(sessions, kills):
        assert started < ended <= killed_at, (sid, started, ended, killed_at)
    live = sum(k - s[1] for s, k in zip(sessions, kills)) + (sessions[-1][2] - sessions[-1][1])
    summary = json.loads((run_dir / "summary.json").read_text())
    wall = summary["all_sessions_wall_seconds"]
    print(f"all sessions' wall time {wall:.2f} s, live time {live:.2f} s")
    assert summary["sessions"] == 4 and summary["evaluations"] == total + 20
    assert abs(wall - live) <= 0.05 * live, (wall, live)
