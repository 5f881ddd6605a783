"""`hot design TASK`: design a tool from scratch (calibration, then guided BASS search)
with real stage-1 evaluations on all cores, a Ray cluster, or serially.

Exit status: 0 a successful tool was found, 1 the budget ran out without one,
2 bad arguments or config, 130 interrupted (resume with --resume DIR)."""
import json
import signal
import time

from hot_core.arguments import key_values, non_negative_int, positive_float, positive_int


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def register(sub):
    p = sub.add_parser("design", help="design a tool for a task from scratch (BASS over stage-1 evaluations)")
    p.add_argument("task", nargs="?", help="task name (config/tasks/TASK.yaml); not needed with --resume")
    p.add_argument("--budget", type=positive_int, metavar="N", help="evaluations in all, calibration included (config/run.yaml)")
    p.add_argument("--workers", type=non_negative_int, metavar="W", help="parallel evaluations (0 = one per core)")
    p.add_argument("--backend", choices=("serial", "local", "ray"), help="where evaluations run (default: local)")
    p.add_argument("--seed", type=non_negative_int, metavar="S", help="seed of the search (every evaluation's stage-1 seed is "
                                                          "config/run.yaml seeds.evaluation)")
    p.add_argument("--calibration", type=non_negative_int, metavar="N", help="uniform random evaluations before guided search")
    from hot_core.search import METHODS
    p.add_argument("--method", choices=METHODS, help="searcher (default: config/run.yaml's, bass2)")
    p.add_argument("--out", metavar="DIR", help="run directory (default: runs/TASK-sSEED)")
    p.add_argument("--resume", metavar="DIR", help="continue the run in DIR (after a crash or kill -9)")
    p.add_argument("--lag", type=positive_int, metavar="N",
                   help="proposals outstanding (config/run.yaml schedule.lag); a run setting: the same seed "
                        "and lag give the same run with any number of workers")
    p.add_argument("--outcome-store", metavar="PATH|off",
                   help="the outcome store read and written (default: the machine's, in the cache directory); "
                        "off: evaluate everything afresh")
    p.add_argument("--timeout", type=positive_float, metavar="SECONDS",
                   help="crash guard: wall time after which a hung worker is killed (evaluations stop on counts)")
    p.add_argument("--keep-going", action="store_true", help="spend the whole budget instead of stopping at the first success")
    p.add_argument("--no-refine", action="store_true",
                   help="stop after the search: no stage 2 (config/run.yaml stage2: the best verified successes "
                        "refined in shape and action, certified and executed by the arm again)")
    p.add_argument("--evaluator", metavar="MODULE:FUNCTION",
                   help="test hook: evaluate with this callable instead of hot_core.evaluate:evaluate "
                        "(e.g. hot_core.run.evaluators:synthetic or :faulty)")
    p.add_argument("--evaluator-option", action="append", default=[], metavar="KEY=VALUE",
                   help="keyword argument for the evaluator; VALUE is parsed as JSON when it can be (repeatable)")
    p.add_argument("--grammar", action="append", default=[], metavar="KEY=VALUE",
                   help="override a task grammar limit for a smaller space, e.g. max_head_links=2 (repeatable)")
    p.add_argument("--no-progress", action="store_true", help="no live progress bar on stderr")
    p.add_argument("--json", action="store_true", help="print one JSON summary object on stdout")
    p.set_defaults(func=run)


def run(args):
    from hot_core.run import DesignRun

    store = None if args.outcome_store is None else (False if args.outcome_store == "off" else args.outcome_store)
    common = dict(budget=args.budget, workers=args.workers, backend=args.backend, timeout_s=args.timeout,
                  progress=not args.no_progress, outcome_store=store)
    if args.resume:
        if args.task or args.seed is not None or args.calibration is not None or args.evaluator or args.method \
                or args.grammar or args.evaluator_option or args.lag is not None or args.no_refine:
            raise ValueError("--resume DIR continues a stored run: give no TASK, --seed, --calibration, --method, "
                             "--evaluator or --no-refine (they are read from the run)")
        dr = DesignRun.resume(args.resume, **common)
    else:
        if not args.task:
            raise ValueError("give a TASK (e.g. torque_bolt) or --resume DIR")
        out = args.out or f"runs/{args.task}-s{args.seed if args.seed is not None else 0}"
        dr = DesignRun.create(args.task, out, method=args.method, calibration=args.calibration, seed=args.seed,
                              evaluator=args.evaluator, evaluator_options=key_values(args.evaluator_option),
                              stop_on_success=False if args.keep_going else None,
                              grammar=key_values(args.grammar, "--grammar"), lag=args.lag,
                              refine=False if args.no_refine else None, **common)
    t0 = time.monotonic()
    # SIGTERM (kill, a scheduler's stop) ends the run like Ctrl-C: workers stopped, summary written.
    signal.signal(signal.SIGTERM, _interrupt)
    summary = dr.run()
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary, time.monotonic() - t0)
    if summary["status"] == "interrupted":
        return 130
    return 0 if summary["successes"] else 1


def _print_summary(s, wall):
    first = s["first_success_index"]
    print(f"{s['task']}: {s['evaluations']} evaluations ({s['calibration']} calibration), "
          f"{s['successes']} successful, {s['invalid']} invalid, {wall:.1f} s, status {s['status']}")
    print(f"  first success: {'none' if first is None else f'evaluation {first}'}")
    toward = ("" if s["best_milestones"] >= (s["stages"] or 0)
              else f" and {s['best_progress']:.0%} of the way to milestone {s['best_milestones'] + 1}")
    print(f"  best: {s['best_milestones']}/{s['stages']} milestones{toward} -> {s['best_design']}")
    if s["invalid_reasons"]:
        print("  invalid: " + ", ".join(f"{k} x{v}" for k, v in sorted(s["invalid_reasons"].items())))
    u = s["worker_utilization"]
    print(f"  {s['workers']} {s['backend']} worker(s), utilization {'n/a' if u is None else f'{u * 100:.1f} %'}, "
          f"{s['evaluations_per_s'] or 0:.2f} evaluations/s")
    st2 = s.get("stage2")
    if st2:
        tool = st2.get("tool")
        if tool:
            print(f"  stage 2: refined tool {tool['design']} (STL {tool['stl']}): loss {tool['loss_before']:.4g} -> "
                  f"{tool['loss_after']:.4g} ({tool['loss_change_percent']:+.2f} %), DR {tool['dr_percent']:.2f} %, "
                  f"certified and kept by the arm")
        else:
            why = "; ".join(f"evaluation {x['eval_index']}: {x['why_not']}" for x in st2.get("refined") or []) \
                or st2.get("status")
            print(f"  stage 2: no refined tool kept ({why}); the stage-1 design stands")
    print(f"  run directory: {s['run_dir']} (hot plot {s['run_dir']}; hot design --resume {s['run_dir']})")
