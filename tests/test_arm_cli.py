"""`hot execute` and `hot bench arm` through the real command line entry point."""
import json

import pytest

from hot_core.arm import synthetic
from hot_core.cli import main
from hot_core.tasks import reference_design

KEYS = ("success", "tracking_rms_m", "limit_violations", "plan_seconds", "duration_s")

from task_path import any_simulated_task  # noqa: E402

from hot_core.tasks import load_task  # noqa: E402

TASK = any_simulated_task()   # tests/task_path.py: the cheapest simulated task on the task path


def test_execute_design_json(tmp_path, capsys):
    d = reference_design(TASK)
    d.trajectory = synthetic.twist(angle_deg=120.0, duration=2.0)
    path = tmp_path / "design.json"
    d.to_json(path)
    # a synthetic twist is not the task's motion: checked in free space (planning and tracking)
    assert main(["execute", str(path), "--free-space", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for k in KEYS:
        assert k in out
    assert out["success"] is True and out["refused"] is False and out["task"] == TASK
    assert out["tracking_rms_m"] <= 0.002 and out["limit_violations"] == 0


def test_a_design_is_executed_in_its_task_scene_by_default(tmp_path, capsys):
    """As the executor node does: the synthetic twist is not the task's motion, so the task fails."""
    d = reference_design(TASK)
    d.trajectory = synthetic.twist(angle_deg=120.0, duration=2.0)
    path = tmp_path / "design.json"
    d.to_json(path)
    assert main(["execute", str(path), "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["refused"] is False and out["execution_ok"] is True and out["task_success"] is False
    assert out["milestones_total"] == len(load_task(TASK).milestones)


def test_execute_bare_trajectory_file_and_human_output(tmp_path, capsys):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"trajectory": synthetic.line()}))
    assert main(["execute", str(path)]) == 0
    text = capsys.readouterr().out
    assert "tracking RMS" in text and "limit violations" in text


def test_execute_refusal_exit_code_and_json(tmp_path, capsys):
    tr = synthetic.line()
    tr["t"][10] = tr["t"][9]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps({"trajectory": tr}))
    assert main(["execute", str(path), "--json"]) == 2
    out = json.loads(capsys.readouterr().out)
    assert out["refused"] is True and out["success"] is False and out["reason"] == "invalid"
    assert main(["execute", str(path)]) == 2    # as every subcommand's bad input reads
    assert capsys.readouterr().err.startswith("hot: error: refused (invalid): ")
    path.write_text(json.dumps({"trajectory": None}))
    assert main(["execute", str(path), "--json"]) == 2
    assert "no 'trajectory'" in json.loads(capsys.readouterr().out)["message"]
    path.write_text(json.dumps({"trajectory": {"t": [], "position": [], "quaternion": []}}))
    assert main(["execute", str(path)]) == 2
    assert "is empty" in capsys.readouterr().err


def test_bench_arm_json(capsys):
    assert main(["bench", "arm", "--json", "--repeat", "1"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {r["trajectory"] for r in out["rows"]} == {"line", "circle", "twist", "sweep", "strike"}
    for r in out["rows"]:
        assert r["success"] and r["limit_violations"] == 0 and r["tracking_rms_m"] <= 0.002
        assert r["plan_seconds"] > 0


def test_bench_arm_tasks_json(capsys):
    """`hot bench arm-tasks` on one seed: stage 1, then the arm in the task scene (and again at
    the optimization step, --also-at sim)."""
    assert main(["bench", "arm-tasks", "--tasks", TASK, "--seeds", "1", "--workers", "1",
                 "--also-at", "sim", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (s,) = out["summary"]
    assert s["task"] == TASK and s["seeds"] == 1
    (row,) = out["rows"]
    assert row["ideal_success"] is True
    assert s["kept_under_arm"] == int(bool(row["success"]))
    assert row["limit_violations"] == 0 and row["arm_scene_overlaps"] == 0
    # the tool meets the scene through the compliant wrist: no harder than in stage 1 (the 1.5x bar)
    assert row["stage1_peak_force_n"] > 0 and row["arm_peak_force_n"] <= 1.5 * row["stage1_peak_force_n"]
    assert s["max_force_ratio"] == row["force_ratio"]
    (again,) = row["also_at"].values()
    assert again["timestep_s"] == 0.002 and row["timestep_s"] == 0.001
    assert s["also_at"]["steps"] == [0.002]
    assert s["also_at"]["kept_at_every_step"] == int(bool(row["success"] and again["success"]))
    assert s["also_at"]["flipped_seeds"] == ([] if again["success"] == bool(row["success"]) else [0])


def test_bench_arm_tasks_refuses_a_step_that_is_none(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "arm-tasks", "--tasks", TASK, "--seeds", "1", "--also-at", "fine"])
    assert "a step is sim, certify or seconds" in capsys.readouterr().err
    # coarser than the task's own step: a config error naming the key, before any stage 1
    coarser = 2 * float(load_task(TASK).cfg["sim"]["timestep"])
    assert main(["bench", "arm-tasks", "--tasks", TASK, "--seeds", "1", "--also-at", str(coarser)]) != 0
    assert "task_scene.timestep" in capsys.readouterr().err
