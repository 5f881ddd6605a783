"""`hot refine DESIGN [--out FILE] [--json]`: stage-2 shape-action co-refinement of one design.

The refined Design is always written: to --out, or beside the input as
NAME.refined.design.json (runs/TASK_reference.refined.design.json for a task's reference
tool), never over an existing file without --force; the check comes before the work.

Exit status: 0 the Design it keeps succeeds, 1 it does not, 2 a bad argument or a Design
refused before stage 2 (or one whose stage 1 does not succeed: nothing to refine)."""
import json
import sys

from hot_core.arguments import (DESIGN_HELP, add_force, default_output, design_argument, non_negative_int, note,
                                     positive_int, writable)


def register(sub):
    p = sub.add_parser("refine", help="co-refine a successful design's shape and action (stage 2)")
    p.add_argument("design", help=DESIGN_HELP)
    p.add_argument("--out", metavar="FILE",
                   help="write the refined Design here (default: beside the input, NAME.refined.design.json)")
    add_force(p)
    p.add_argument("--seed", type=non_negative_int, default=0,
                   help="seed of the perturbation directions and the optimizer")
    p.add_argument("--budget", type=positive_int, default=None, metavar="STEPS",
                   help="simulation steps per action re-optimization (default: the task's optimizer.budget_steps)")
    p.add_argument("--json", action="store_true",
                   help="print loss_before, loss_after, success, dr_percent, dr_per_primitive, ... as JSON")
    p.set_defaults(func=run)


class Progress:
    """One stderr line per simulated proposal: its loss, the verdict, and the lowest loss
    accepted so far, which is what refinement keeps if it ends below the stage-1 loss
    (an accepted proposal may sit a little above it: the acceptance threshold is the stage-1
    loss plus a tolerance, hot_core.shape.refine)."""

    def __init__(self, max_rollouts: int):
        self.max_rollouts, self.rollouts, self.best = max_rollouts, 0, None

    def __call__(self, rec):
        self.rollouts += 1
        if rec["accepted"] and (self.best is None or rec["loss"] < self.best):
            self.best = rec["loss"]
        state = "accepted" if rec["accepted"] else f"rejected ({rec['reason']})"
        best = "none yet" if self.best is None else f"{self.best:.6g}"
        note(f"  rollout {self.rollouts:3d}/{self.max_rollouts} (proposal {rec['proposal']}, step size {rec['step']:.4f}): "
             f"loss {rec['loss']:.6g}, DR {rec['dr_percent']:.2f} %, {state}; lowest accepted {best}")


def run(args):
    from hot_core.shape.config import load_shape_settings
    from hot_core.shape.simulate import refine_design
    from hot_core.validate import DesignInvalid

    design = design_argument(args.design)
    out = writable(args.out or default_output(args.design, "refined"), args.force)
    progress = None if args.json else Progress(load_shape_settings().refine.max_rollouts)
    if progress:
        note(f"refining {args.design} ({design.task}): up to {progress.max_rollouts} rollouts, each re-optimizing "
             "the action")
    try:
        refined, _, report = refine_design(design, seed=args.seed, budget_steps=args.budget, progress=progress)
    except DesignInvalid as exc:
        # refused before any simulation: an invalid evaluation, with its reason
        if args.json:
            print(json.dumps({"task": design.task, "valid": False, "success": False, "reason": str(exc)}))
        else:
            print(f"hot: error: {args.design}: invalid: refused before stage 2: {exc}", file=sys.stderr)
        return 2
    refined.to_json(out)
    report["design"] = str(out)
    if args.json:
        print(json.dumps(report))
    else:
        change = report["loss_change_percent"]
        verdict = ("kept the refined design" if report["improved"]
                   else "no strictly lower loss: kept the stage-1 design")
        print(f"loss {report['loss_before']:.6g} -> {report['loss_after']:.6g} ({change:+.2f} %), "
              f"success {report['success']}, DR {report['dr_percent']:.2f} %; {verdict}")
        for body, dr in report["dr_per_primitive"].items():
            print(f"  body {body}: DR {dr:.2f} %")
        print(f"wrote {out}")
    return 0 if report["success"] else 1
