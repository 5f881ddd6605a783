"""Regenerates tests/test_tasks_reference_actions.json: for each task, the first stage-1 seed
whose optimized action makes the reference tool succeed, certified at the finer step.
Run after a change to a task's physics or milestones:

    .venv/bin/python tests/make_reference_actions.py [TASK ...] [--seeds N]
"""
import argparse
import json
import sys
from pathlib import Path

OUT = Path(__file__).with_name("test_tasks_reference_actions.json")


def main(argv=None):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from hot_core.tasks import reference_design
    from hot_core.evaluate import evaluate
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tasks", nargs="*", default=["torque_bolt", "sweep_balls", "scoop_balls", "hammer_extract_nail"])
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
