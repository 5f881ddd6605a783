"""The conventions every `hot` command follows (hot_core/arguments.py, hot --help):
numbers out of range are refused before any work (exit 2, the argument named, one line);
outputs never replace an existing file without --force (exit 2, the file untouched); exit 0
done, 1 the task not achieved, 2 a user error."""
import json

import pytest

from hot_core.cli import build_parser, main
from hot_core.design import Design
from hot_core.run import DesignRun
from hot_core.tasks import load_task, reference_design
from task_path import TASKS, any_simulated_task, rollout_steps, simulated_tasks, stored_action

TASK = any_simulated_task()      # the cheapest simulated task on the task path
# the one whose reference tool one optimization step leaves unsolved: the longest rollouts
UNSOLVED = max((n for n in simulated_tasks() if "reference_tool" in load_task(n).cfg), key=lambda n: (rollout_steps(n), n))
# a task whose space is too large to sweep exactly (hot space asks for --estimate)
LARGE = max(TASKS, key=lambda n: (load_task(n).cfg["grammar"]["max_head_links"], n))

UNTOUCHED = b"an earlier result\n"


def hot(argv, capsys):
    """(exit status, stdout, stderr) of `hot ARGV` in this process."""
    try:
        code = main(argv)
    except SystemExit as exc:   # argparse refuses before the command runs
        code = exc.code
    out = capsys.readouterr()
    return code, out.out, out.err


# one command per row, with a number it must refuse; bench design and bench arm-tasks are not
# listed: their arguments are defined in their own modules, which check none of them
NUMBERS = [
    (["space", "holding", "--estimate", "-5"], "--estimate must be at least 1, got -5"),
    (["space", "holding", "--max-head-links", "0"], "--max-head-links must be at least 1"),
    (["evaluate", TASK, "--budget", "0"], "--budget must be at least 1, got 0"),
    (["evaluate", TASK, "--budget", "-3"], "--budget must be at least 1, got -3"),
    (["evaluate", TASK, "--seed", "-1"], "--seed must be 0 or more"),
    (["design", "holding", "--budget", "0"], "--budget must be at least 1"),
    (["design", "holding", "--workers", "-2"], "--workers must be 0 or more"),
    (["design", "holding", "--lag", "0"], "--lag must be at least 1"),
    (["design", "holding", "--timeout", "0"], "--timeout must be a number above 0"),
    (["plot", "runs/x", "--window", "0"], "--window must be at least 1"),
    (["refine", TASK, "--budget", "-1"], "--budget must be at least 1, got -1"),
    (["render", TASK, "--fps", "0"], "--fps must be at least 1"),
    (["render", TASK, "--frames", "-4"], "--frames must be at least 1"),
    (["render", TASK, "--size", "0x64"], "--size must be WIDTHxHEIGHT"),
    (["echo", "--count", "-1"], "--count must be 0 or more"),
    (["echo", "--timeout", "-0.5"], "--timeout must be a number of 0 or more"),
    (["bench", "search", "toy", "--seeds", "0"], "--seeds must be at least 1"),
    (["bench", "search", "toy", "--batch", "0"], "--batch must be at least 1"),
    (["bench", "evaluate", "holding", "--random", "-1"], "--random must be 0 or more"),
    (["bench", "evaluate", "holding", "--budget", "0"], "--budget must be at least 1"),
    (["bench", "arm", "--repeat", "0"], "--repeat must be at least 1"),
    (["evaluate", TASK, "--budget", "many"], "--budget must be an integer, got 'many'"),
]


@pytest.mark.parametrize("argv,message", NUMBERS, ids=[" ".join(a[:3]) for a, _ in NUMBERS])
def test_a_number_out_of_range_is_one_line_and_exit_2(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = hot(argv, capsys)
    assert code == 2
    assert message in err and err.count("\n") == 1, err
    assert not list(tmp_path.iterdir())   # refused before anything was written


def test_the_demo_refuses_a_number_out_of_range_in_its_settings(tmp_path, capsys):
    cfg = tmp_path / "demo.yaml"
    cfg.write_text(f"task: {TASK}\nworkers: 1\nbudget: 0\ncalibration: 2\nseed: 0\n")
    code, _, err = hot(["demo", "--config", str(cfg), "--out", str(tmp_path / "out")], capsys)
    assert code == 2 and "budget" in err and "must be at least 1, got 0" in err
    assert not (tmp_path / "out").exists()


def test_every_command_documents_the_exit_status():
    text = build_parser().format_help()
    for line in ("0    done", "1    the task was not achieved", "2    a user error", "3    an internal error"):
        assert line in text
    assert "--force" in text


# ---------------------------------------------------------------- outputs

def _existing(path):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(UNTOUCHED)
    return path


def _stored_design(tmp_path, name="tb.design.json"):
    d = reference_design(TASK)
    path = tmp_path / name
    d.to_json(path)
    return path


@pytest.mark.parametrize("command", ["evaluate", "refine", "render"])
def test_the_default_output_is_beside_the_input_and_never_over_a_file(command, tmp_path, capsys):
    source = _stored_design(tmp_path)
    what = {"evaluate": "evaluated.design.json", "refine": "refined.design.json", "render": "replay.mp4"}[command]
    target = _existing(tmp_path / f"tb.{what}")
    code, _, err = hot([command, str(source)], capsys)
    assert code == 2 and str(target) in err and "--force" in err
    assert target.read_bytes() == UNTOUCHED


@pytest.mark.parametrize("argv,flag", [
    (["evaluate", TASK, "--out", "{f}"], "--out"),
    (["refine", TASK, "--out", "{f}"], "--out"),
    (["render", TASK, "--arm", "--out", "{f}"], "--out"),
    (["export", TASK, "--stl", "{f}"], "--stl"),
    (["export", TASK, "--stl", "{d}/new.stl", "--obj", "{f}"], "--obj"),
])
def test_an_output_given_is_never_written_over(argv, flag, tmp_path, capsys):
    target = _existing(tmp_path / ("old.mp4" if "render" in argv else "old.json"))
    code, _, err = hot([a.format(f=target, d=tmp_path) for a in argv], capsys)
    assert code == 2 and f"{target} exists; give another {flag} or --force" in err
    assert target.read_bytes() == UNTOUCHED
    assert not (tmp_path / "new.stl").exists()   # nothing is written when one output is refused


def test_the_reference_tools_default_output_is_under_runs(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    target = _existing(tmp_path / "runs" / f"{TASK}_reference.evaluated.design.json")
    code, _, err = hot(["evaluate", TASK], capsys)
    assert code == 2 and f"runs/{TASK}_reference.evaluated.design.json exists" in err
    assert target.read_bytes() == UNTOUCHED


def test_export_writes_over_a_file_with_force(tmp_path, capsys):
    target = _existing(tmp_path / "t.stl")
    code, _, _ = hot(["export", TASK, "--stl", str(target), "--force"], capsys)
    assert code == 0 and target.read_bytes() != UNTOUCHED and target.stat().st_size > 1000


def test_plot_refuses_an_existing_plot_unless_forced(tmp_path, capsys):
    run_dir = tmp_path / "run"
    DesignRun.create("holding", run_dir, budget=3, calibration=2, backend="serial",
                     evaluator="hot_core.run.evaluators:synthetic", progress=False).run()
    target = _existing(run_dir / "milestones.png")
    code, _, err = hot(["plot", str(run_dir)], capsys)
    assert code == 2 and f"{target} exists" in err and target.read_bytes() == UNTOUCHED
    code, out, _ = hot(["plot", str(run_dir), "--force"], capsys)
    assert code == 0 and target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_fresh_demo_does_not_write_over_another_demos_outputs(tmp_path, capsys):
    out = tmp_path / "demo_out"
    best = _existing(out / "best_design.json")
    code, _, err = hot(["demo", "--out", str(out)], capsys)
    assert code == 2 and f"{best} exists" in err
    assert best.read_bytes() == UNTOUCHED and not (out / "run").exists()


def test_design_refuses_a_folder_that_holds_a_run(tmp_path, capsys):
    run_dir = tmp_path / "run"
    common = ["--budget", "3", "--calibration", "2", "--backend", "serial", "--no-progress",
              "--evaluator", "hot_core.run.evaluators:synthetic", "--out", str(run_dir)]
    hot(["design", "holding", *common], capsys)
    code, _, err = hot(["design", "holding", *common], capsys)
    assert code == 2 and "already holds a design run" in err


# ---------------------------------------------------------------- exit status

def test_evaluate_exits_0_for_a_tool_that_succeeds_and_1_for_one_that_does_not(tmp_path, capsys):
    code, out, _ = hot(["evaluate", TASK, "--json", "--out", str(tmp_path / "ok.json")], capsys)
    assert code == 0 and json.loads(out)["success"] is True
    # one simulation step of optimization: the tool is not solved
    code, out, _ = hot(["evaluate", UNSOLVED, "--budget", "1", "--json", "--out", str(tmp_path / "no.json")],
                       capsys)
    assert code == 1 and json.loads(out)["success"] is False
    assert Design.from_json(tmp_path / "no.json").evaluation["success"] is False   # still written


def test_evaluate_takes_a_design_file_as_its_positional(tmp_path, capsys):
    source = tmp_path / "tb.design.json"
    reference_design(UNSOLVED).to_json(source)
    code, out, _ = hot(["evaluate", str(source), "--budget", "1", "--json"], capsys)
    assert code == 1
    written = tmp_path / "tb.evaluated.design.json"
    assert json.loads(out)["design"] == str(written) and Design.from_json(written).task == UNSOLVED
    code, _, err = hot(["evaluate", str(source), "--design", "reference"], capsys)
    assert code == 2 and "not both" in err


def test_a_design_run_without_a_success_exits_1(tmp_path, capsys):
    code, out, _ = hot(["design", "holding", "--budget", "3", "--calibration", "2", "--backend", "serial",
                        "--no-progress", "--json", "--evaluator", "hot_core.run.evaluators:synthetic",
                        "--evaluator-option", "success_rate=0", "--out", str(tmp_path / "run")], capsys)
    assert code == 1 and json.loads(out)["successes"] == 0


def test_user_errors_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.design.json"
    bad.write_text("{not json")
    for argv, message in (
            (["evaluate", "no_such_task"], "unknown task 'no_such_task'"),
            (["refine", str(bad)], "not valid JSON"),
            (["render", str(tmp_path / "missing.json")], "no such Design file"),
            (["export", TASK, "--stl", str(tmp_path / "t.txt"), "--obj", str(tmp_path / "t.txt")],
             "different files"),
            (["render", TASK, "--out", str(tmp_path / "t.avi")], "unsupported format"),
            (["space", LARGE], "--estimate")):
        code, _, err = hot(argv, capsys)
        assert code == 2 and message in err, (argv, err)


def test_execute_takes_a_task_name_and_names_the_file_in_json_errors(tmp_path, capsys):
    code, out, _ = hot(["execute", TASK, "--json"], capsys)
    got = json.loads(out)
    assert code == 0 and got["design"] == TASK and got["task"] == TASK and got["scene"] == "task"
    assert got["milestones"] == got["milestones_total"] == len(load_task(TASK).milestones)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    for spec, message in ((str(bad), "not valid JSON"), (str(tmp_path / "missing.json"), "no such Design file"),
                          ("no_such_task", "unknown task")):
        code, out, _ = hot(["execute", spec, "--json"], capsys)
        got = json.loads(out)
        assert code == 2 and got["refused"] is True and got["design"] == spec
        assert got["message"].startswith(spec) and message in got["message"]


def test_refine_writes_beside_its_input_and_reports_the_loss_it_keeps(tmp_path, capsys):
    d = reference_design(TASK)
    d.action = {"values": stored_action(TASK)}
    source = tmp_path / "tb.design.json"
    d.to_json(source)
    code, out, err = hot(["refine", str(source), "--budget", "2000"], capsys)
    assert code == 0
    written = tmp_path / "tb.refined.design.json"
    assert f"wrote {written}" in out
    stage2 = Design.from_json(written).evaluation["stage2"]
    lines = [ln for ln in err.splitlines() if "rollout" in ln and "lowest accepted" in ln]
    assert len(lines) >= 5
    kept = lines[-1].rsplit("lowest accepted ", 1)[1]
    if stage2["improved"]:   # the last line's lowest accepted loss is the loss refinement kept
        assert float(kept) == pytest.approx(stage2["loss_after"], rel=1e-5)
    else:
        assert kept == "none yet" or float(kept) >= stage2["loss_before"]
    assert source.read_bytes() != written.read_bytes()
    code, _, err = hot(["refine", str(source), "--budget", "2000"], capsys)
    assert code == 2 and f"{written} exists" in err


def test_a_bad_input_leaves_no_output_folder_behind(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    for argv in (["refine", "no_such_task"], ["render", "no_such_task"], ["evaluate", "no_such_task"],
                 ["export", "no_such_task", "--stl", "out/t.stl"]):
        code, _, err = hot(argv, capsys)
        assert code == 2 and "unknown task 'no_such_task'" in err, err
    assert not list(tmp_path.iterdir())
