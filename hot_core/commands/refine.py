"""`hot refine DESIGN [--out FILE] [--json]`: stage-2 shape-action co-refinement of one design."""
import json
import sys


def register(sub):
    p = sub.add_parser("refine", help="co-refine a successful design's shape and action (stage 2)")
    p.add_argument("design", help="a Design JSON file, or a task name for its reference tool")
    p.add_argument("--out", metavar="FILE", help="write the refined Design here")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbation directions and the optimizer")
    p.add_argument("--budget", type=int, default=None, metavar="STEPS",
                   help="simulation steps per action re-optimization (default: the task's optimizer.budget_steps)")
    p.add_argument("--json", action="store_true",
                   help="print loss_before, loss_after, success, dr_percent, dr_per_primitive, ... as JSON")
    p.set_defaults(func=run)


def run(args):
    from hot_core.shape.io import load_design
    from hot_core.shape.simulate import refine_design

    design = load_design(args.design)

    def progress(rec):
        if not args.json:
            state = "accepted" if rec["accepted"] else f"rejected ({rec['reason']})"
            print(f"  proposal {rec['proposal']:3d} step {rec['step']:.4f}: loss {rec['loss']:.4g}, "
                  f"DR {rec['dr_percent']:.2f} %, {state}", file=sys.stderr, flush=True)

    from hot_core.validate import DesignInvalid
    try:
        refined, _, report = refine_design(design, seed=args.seed, budget_steps=args.budget, progress=progress)
    except DesignInvalid as exc:
        # refused before any simulation: an invalid evaluation, with its reason
        if args.json:
            print(json.dumps({"task": design.task, "valid": False, "success": False, "reason": str(exc)}))
        else:
            print(f"{design.task}: invalid: refused before stage 2\n  reason: {exc}")
        return 2
    if args.out:
        refined.to_json(args.out)
    if args.json:
        print(json.dumps(report))
        return 0
    change = report["loss_change_percent"]
    verdict = "kept the refined design" if report["improved"] else "no strictly lower loss: kept the stage-1 design"
    print(f"loss {report['loss_before']:.6g} -> {report['loss_after']:.6g} ({change:+.2f} %), "
          f"success {report['success']}, DR {report['dr_percent']:.2f} %; {verdict}")
    for body, dr in report["dr_per_primitive"].items():
        print(f"  body {body}: DR {dr:.2f} %")
    if args.out:
        print(f"wrote {args.out}")
    return 0
