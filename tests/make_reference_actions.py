"""Regenerates tests/test_tasks_reference_actions.json: for each task, the first stage-1 seed
whose optimized action makes the reference tool succeed, certified at the finer step. The
actions are data of each task's tests (tests/tasks/test_NAME.py) and of the generic tests that
replay a task's stored action (tests/task_path.py stored_design). Run after a change to a
task's physics, action or milestones (default: every simulated task with a reference tool on
the task path, the test fixtures included):

    .venv/bin/python tests/make_reference_actions.py [TASK ...] [--seeds N]
"""
import argparse
import json
import os
import sys
from pathlib import Path

OUT = Path(__file__).with_name("test_tasks_reference_actions.json")


def main(argv=None):
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here.parent))
    fixtures = str(here / "fixtures" / "tasks")    # as tests/conftest.py puts them on the task path
    if fixtures not in os.environ.get("HOT_TASK_PATH", "").split(os.pathsep):
        os.environ["HOT_TASK_PATH"] = os.pathsep.join(p for p in (fixtures, os.environ.get("HOT_TASK_PATH")) if p)
    from hot_core.tasks import load_task, reference_design, task_names
    from hot_core.evaluate import evaluate
    every = [n for n in task_names() if load_task(n).simulated and "reference_tool" in load_task(n).cfg]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tasks", nargs="*", default=every)
    ap.add_argument("--seeds", type=int, default=8)
    ap.add_argument("--skip", type=int, nargs="*", default=[], help="seeds not to use")
    args = ap.parse_args(argv)
    stored = json.loads(OUT.read_text()) if OUT.is_file() else {}
    for task in args.tasks:
        for seed in range(args.seeds):
            if seed in args.skip:
                continue
            ev = evaluate(task, reference_design(task), seed=seed)
            print(f"{task} seed {seed}: success {ev.success} certified {ev.certified} ({ev.reason})", flush=True)
            if ev.success:
                stored[task] = {"seed": seed, "values": ev.action["values"], "knots": ev.action["knots"],
                                "horizon_s": ev.action["horizon_s"]}
                break
        else:
            raise SystemExit(f"{task}: no certified success in {args.seeds} seeds")
    OUT.write_text(json.dumps(stored, indent=1) + "\n")


if __name__ == "__main__":
    main()
