"""The designer node refuses a bad parameter before it creates anything: each case is a real
node process that exits with status 2, names the node's parameter (not a CLI flag) in its
ERROR line, and leaves no run store behind; an existing run is left untouched."""
import sqlite3
import subprocess
import sys

import pytest
from processes import ROOT, domain_id, ros_env

pytest.importorskip("rclpy")

DOMAIN = domain_id(45)

CASES = {   # id: (parameters, the parameter the refusal names)
    "budget_not_a_number": (["budget:=abc"], "budget"),
    "budget_not_an_integer": (["budget:=1.5"], "budget"),
    "budget_negative": (["budget:=-5"], "budget"),
    "seed_negative": (["seed:=-7"], "seed"),
    "calibration_negative": (["calibration:=-5"], "calibration"),
    "progress_history_zero": (["progress_history:=0"], "progress_history"),
    "unknown_task": (["task:=torque_blot"], "task"),
    "existing_run_without_resume": ([], "resume"),
}


def _designer(params, out_dir):
    args = [sys.executable, "-m", "hot_ros.designer", "--ros-args", "--params-file",
            str(ROOT / "config" / "designer_params.yaml"), "-p", "task:=holding", "-p", f"output_dir:={out_dir}",
            "-p", "evaluator:=hot_core.run.evaluators:synthetic", "-p", "backend:=serial"]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, cwd=ROOT, env=ros_env(DOMAIN), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)


@pytest.mark.timeout(120)
def test_each_bad_parameter_is_refused_before_any_store_exists(tmp_path):
    from hot_core.run.store import RunStore
    existing = tmp_path / "existing_run_without_resume"
    store = RunStore(existing)                 # a run already in output_dir
    store.init_settings({"task": "holding", "seed": 0})
    store.close()
    before = (existing / "run.sqlite").read_bytes()
    # all at once: each process only starts, checks its parameters and exits
    procs = {name: _designer(params, tmp_path / name) for name, (params, _) in CASES.items()}
    outs = {}
    for name, p in procs.items():
        try:
            outs[name] = p.communicate(timeout=90)[0]
        except subprocess.TimeoutExpired:
            p.kill()
            outs[name] = p.communicate()[0]
    for name, (_params, param) in CASES.items():
        out, rc = outs[name], procs[name].returncode
        assert rc == 2, f"{name}: exit {rc}: {out[-2000:]}"
        assert f"parameter {param}:" in out, f"{name}: {out[-2000:]}"
        assert "--resume" not in out and "--out" not in out, out
        assert "Traceback" not in out, out
        if name != "existing_run_without_resume":
            assert not (tmp_path / name).exists(), f"{name}: created {sorted((tmp_path / name).rglob('*'))}"
    assert "set resume:=true to continue it" in outs["existing_run_without_resume"]
    # the existing run is untouched: no session begun, the same bytes
    assert (existing / "run.sqlite").read_bytes() == before
    con = sqlite3.connect(str(existing / "run.sqlite"))
    try:
        assert con.execute("SELECT COUNT(*) FROM run_sessions").fetchone()[0] == 0
    finally:
        con.close()
