"""`hot evaluate TASK|DESIGN [--design reference|FILE]`: optimize one structure's action in
MuJoCo, certify it, and write the Design with its action, trajectory and evaluation.

Exit status: 0 the tool succeeds (certified), 1 it does not (not solved, infeasible, or its
simulation invalid), 2 a bad argument or a Design refused before any simulation (the
evaluation is still written, with the refusal as its reason)."""
from __future__ import annotations

import json
from pathlib import Path

from hot_core.arguments import add_force, default_output, is_design_file, non_negative_int, positive_int, writable
from hot_core.optimize import optimizer_names


def register(sub):
    p = sub.add_parser("evaluate", help="optimize and certify one tool structure on a task (stage 1)")
    p.add_argument("task", metavar="TASK|DESIGN",
                   help="a task name (config/tasks/<task>.yaml; its reference tool unless --design), or a Design "
                        "JSON file")
    p.add_argument("--design", default=None, metavar="reference|FILE",
                   help="with a TASK: 'reference' (the paper's tool for the task, the default) or a Design JSON file")
    p.add_argument("--optimizer", choices=optimizer_names(), default=None,
                   help="stage-1 optimizer (default: the task YAML's optimizer.default)")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--start", choices=["kinematic", "zero"], default=None,
                   help="where each stage's search starts: the task's kinematic guesses (default) or holding the pose")
    p.add_argument("--budget", type=positive_int, default=None, metavar="STEPS",
                   help="simulation steps for the stage-1 optimizer (default: the task YAML's optimizer.budget_steps)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="where to write the evaluated Design (default: beside a Design file, NAME.evaluated.design.json; "
                        "for the reference tool runs/TASK_reference.evaluated.design.json)")
    add_force(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def load_design(task: str, spec: str):
    """(Design, its name for the default output) of a task's --design: 'reference' or a file."""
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


def _design(args):
    """(task, Design, the DESIGN it came from: a file, or the task's name for its reference tool)."""
    if is_design_file(args.task):
        if args.design is not None:
            raise ValueError(f"give a Design file as TASK|DESIGN or as --design, not both ({args.task}, {args.design})")
        from hot_core.design import Design
        design = Design.from_json(args.task)
        return design.task, design, args.task
    spec = args.design or "reference"
    design, _ = load_design(args.task, spec)
    return args.task, design, (args.task if spec == "reference" else spec)


def run(args):
    from hot_core.evaluate import evaluate
    from hot_core.tasks import load_task
    from hot_core.validate import check_tool
    task, design, source = _design(args)
    out = writable(args.out or default_output(source, "evaluated"), args.force)
    refused = check_tool(load_task(task), design)[1]
    ev = evaluate(task, design, optimizer=args.optimizer, seed=args.seed, budget_steps=args.budget, start=args.start)
    attach(design, ev)
    design.provenance = {**(design.provenance or {}), "task": task, "seed": args.seed, "optimizer": ev.optimizer}
    design.to_json(out)
    summary = {"task": task, "valid": ev.valid, "feasible": ev.feasible, "success": ev.success,
               "milestones": ev.milestones, "milestones_total": ev.milestones_total,
               "progress": round(ev.progress, 4), "loss": ev.to_dict()["loss"], "core_seconds": ev.core_seconds,
               "optimizer": ev.optimizer, "reason": ev.reason, "design": str(out),
               "stage1_success": bool(ev.details.get("stage1_success")), "certified": ev.certified,
               "certification": ev.details.get("certification")}
    if args.json:
        print(json.dumps(summary))
    else:
        ok = ("SUCCESS" if ev.success else "refused before simulation" if refused else
              "invalid" if not ev.valid else "infeasible" if not ev.feasible else "not solved")
        print(f"{task}: {ok}: {ev.milestones}/{ev.milestones_total} milestones "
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
    if refused:
        return 2
    return 0 if ev.success else 1
