"""A design run with real MuJoCo stage-1 evaluations (a task from the task path, tests/task_path.py,
with a one-head grammar to keep the space small), then `hot plot` of it; and the plot's rolling fractions."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from hot_core.design import Design
from hot_core.run import RunStore
from hot_core.run.plot import rolling_fractions
from processes import repo_env
from task_path import any_simulated_task

from hot_core.tasks import load_task

ROOT = Path(__file__).resolve().parents[1]

TASK = any_simulated_task()


def test_real_run_and_plot(tmp_path):
    run_dir = tmp_path / "tb"
    out = subprocess.run(
        [sys.executable, "-m", "hot_core.cli", "design", TASK, "--budget", "4", "--calibration", "2",
         "--workers", "2", "--grammar", "max_head_links=1", "--evaluator-option", "budget_steps=150000",
         "--keep-going", "--out", str(run_dir), "--json"],
        cwd=tmp_path, env=repo_env(), capture_output=True, text=True, timeout=300)  # MuJoCo's warning log lands here
    assert out.returncode in (0, 1), out.stderr
    s = json.loads(out.stdout)
    for key in ("task", "evaluations", "first_success_index", "successes", "invalid", "wall_seconds",
                "best_design", "worker_utilization"):
        assert key in s
    assert s["task"] == TASK and s["evaluations"] == 4 and s["workers"] == 2
    assert 0.0 < s["worker_utilization"] <= 1.0
    assert "eval/s" in out.stderr  # the live bar went to stderr
    store = RunStore(run_dir, create=False)
    rows = store.rows(with_design=True)
    store.close()
    assert len(rows) == 4
    for r in rows:
        assert r["core_s"] > 0 and r["wall_s"] > 0 and ":" in r["worker"]
        total = len(load_task(TASK).milestones)
        assert 0 <= r["milestones"] <= total and r["milestones_total"] == total
        ev = r["design"]["evaluation"]
        assert ev["optimizer"] == "cma" and ev["milestones"] == r["milestones"]
        # both verdicts are in the stored Design: certified only where stage 1 succeeded
        assert "certified" in ev and (ev["certified"] is None) == (not (ev.get("details") or {}).get("stage1_success"))
        if r["valid"] and r["feasible"]:
            traj = r["design"]["trajectory"]
            assert len(traj["t"]) == len(traj["position"]) == len(traj["quaternion"]) > 10
    best = Design.from_json(s["best_design"])
    assert best.task == TASK and best.provenance["eval_index"] in {r["eval_index"] for r in rows}
    assert best.geometry().bodies  # a worker can rebuild the tool from the JSON alone

    png = tmp_path / "fig3.png"
    p = subprocess.run([sys.executable, "-m", "hot_core.cli", "plot", str(run_dir), "--out", str(png)],
                       cwd=ROOT, env=repo_env(), capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000


def test_rolling_fractions_window():
    m = np.array([0, 1, 2, 2, 0, 3])
    f = rolling_fractions(m, 3, window=2)
    assert f.shape == (3, 6)
    np.testing.assert_allclose(f[0], [0, 0.5, 1, 1, 0.5, 0.5])      # >= 1
    np.testing.assert_allclose(f[1], [0, 0, 0.5, 1, 0.5, 0.5])      # >= 2
    np.testing.assert_allclose(f[2], [0, 0, 0, 0, 0, 0.5])          # >= 3


def test_plot_refuses_empty_or_missing_runs(tmp_path):
    p = subprocess.run([sys.executable, "-m", "hot_core.cli", "plot", str(tmp_path / "none")],
                       cwd=ROOT, env=repo_env(), capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and "no design run" in p.stderr
