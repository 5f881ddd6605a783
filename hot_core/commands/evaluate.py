"""`hot evaluate TASK --design reference|FILE`: optimize one structure's action in
MuJoCo, certify it, and write the Design with its action, trajectory and evaluation."""
from __future__ import annotations

import json
from pathlib import Path

from hot_core.optimize import optimizer_names


def register(sub):
    p = sub.add_parser("evaluate", help="optimize and certify one tool structure on a task (stage 1)")
    p.add_argument("task", help="task name (config/tasks/<task>.yaml)")
    p.add_argument("--design", default="reference", help="'reference' (the paper's tool for the task) or a Design JSON file")
    p.add_argument("--optimizer", choices=optimizer_names(), default=None,
                   help="stage-1 optimizer (default: the task YAML's optimizer.default)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--start", choices=["kinematic", "zero"], default=None,
                   help="where each stage's search starts: the task's kinematic guesses (default) or holding the pose")
    p.add_argument("--budget", type=int, default=None, metavar="STEPS",
                   help="simulation steps for the stage-1 optimizer (default: the task YAML's optimizer.budget_steps)")
    p.add_argument("--out", default=None, help="where to write the evaluated Design (default: ./<task>_<design>.design.json)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def load_design(task: str, spec: str):
    from hot_core.design import Design
    from hot_core.tasks import load_task
    if spec == "reference":
        return load_task(task).reference_design(), "reference"
    d = Design.from_json(spec)
    if d.task != task:
        raise ValueError(f"{spec}: task: the design is for {d.task!r}, not {task!r}")
    return d, Path(spec).stem.replace(".design", "")


def attach(design, ev) -> None:
    """Write an Evaluation into the Design's action, trajectory and evaluation fields."""
    design.action = ev.action
    design.trajectory = ev.trajectory
    rec = ev.to_dict()
    for k in ("action", "trajectory"):
        rec.pop(k, None)
    design.evaluation = rec


def run(args):
    from hot_core.evaluate import evaluate
    design, name = load_design(args.task, args.design)
    ev = evaluate(args.task, design, optimizer=args.optimizer, seed=args.seed, budget_steps=args.budget, start=args.start)
    attach(design, ev)
    design.provenance = {**(design.provenance or {}), "task": args.task, "seed": args.seed, "optimizer": ev.optimizer}
    out = Path(args.out or f"{args.task}_{name}.design.json")
    design.to_json(out)
    summary = {"task": args.task, "valid": ev.valid, "feasible": ev.feasible, "success": ev.success,
               "milestones": ev.milestones, "milestones_total": ev.milestones_total,
               "progress": round(ev.progress, 4), "loss": ev.to_dict()["loss"], "core_seconds": ev.core_seconds,
               "optimizer": ev.optimizer, "reason": ev.reason, "design": str(out),
               "stage1_success": bool(ev.details.get("stage1_success")), "certified": ev.certified,
               "certification": ev.details.get("certification")}
    if args.json:
        print(json.dumps(summary))
    else:
        ok = "SUCCESS" if ev.success else ("invalid" if not ev.valid else "infeasible" if not ev.feasible else "not solved")
        print(f"{args.task}: {ok}: {ev.milestones}/{ev.milestones_total} milestones "
              f"(progress {ev.progress:.2f} in the next), loss {summary['loss']}, {ev.core_seconds:.2f} core-s, {ev.optimizer}")
        if ev.reason:
            print(f"  reason: {ev.reason}")
        cert = ev.details.get("certification")
        if cert:
            print(f"  certification at dt {cert['timestep_s'] * 1000:g} ms: {'held' if cert['success'] else 'FAILED'}"
                  f" ({cert['milestones']}/{ev.milestones_total} milestones)")
        for st in ev.details.get("stages", []):
            print(f"  stage {st['name']:<15} {'passed' if st['passed'] else 'failed':<7} {st['rollouts']:>5} rollouts "
                  f"{st['steps']:>8} steps {st['seconds']:.2f} core-s")
        print(f"  design written to {out}")
    return 0
