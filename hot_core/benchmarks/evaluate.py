"""`hot bench evaluate TASK --random N --seed S`: the cost and outcome of stage-1
evaluations of uniformly sampled structures (hot_core.space), one at a time in
this process, timed in core-seconds."""
from __future__ import annotations

import json
import sys
import time

import numpy as np

from hot_core.arguments import non_negative_int, positive_int
from hot_core.optimize import optimizer_names


def register(sub):
    p = sub.add_parser("evaluate", help="evaluate random structures of a task: core-seconds, invalid share, milestones")
    p.add_argument("task")
    p.add_argument("--random", type=non_negative_int, default=50, metavar="N", help="number of structures")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--optimizer", choices=[*optimizer_names(), "all"], default=None,
                   help="stage-1 optimizer (default: the task's); 'all' runs each on the same structures")
    p.add_argument("--budget", type=positive_int, default=None, metavar="STEPS",
                   help="simulation steps per stage-1 optimization (default: the task's optimizer.budget_steps)")
    p.add_argument("--sampler", choices=["uniform", "walk"], default="uniform",
                   help="uniform over terminals (the exact sweep first on the 3-head spaces, exact rejection draws on the 4-head ones: hot_core.space.uniform) or a uniform random walk over actions")
    p.add_argument("--reference", type=non_negative_int, default=0, metavar="R", help="also evaluate the reference tool R times (seeds S..S+R-1)")
    p.add_argument("--start", choices=["kinematic", "zero", "both"], default=None,
                   help="where stage 1 starts each stage: the kinematic guesses (default), zero (hold the pose), or both side by side")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=run)


SAMPLE_FAILURES = []


def sample_designs(task: str, n: int, seed: int, sampler: str):
    """n Designs drawn from the task's space. A draw the grammar cannot turn into a valid
    Design is recorded in SAMPLE_FAILURES and drawn again."""
    from hot_core.space import Space
    sp = Space.for_task(task)
    rng = np.random.default_rng(seed)
    if sampler == "uniform":
        sp.terminal_count()
    out = []
    tries = 0
    while len(out) < n and tries < 20 * n:
        tries += 1
        try:
            if sampler == "uniform":
                node = sp.sample_terminal(rng)
            else:
                node = sp.walk(sp.root, lambda node, edges: edges[int(rng.integers(len(edges)))])
            d = sp.design(node, sampler=sampler, seed=seed, index=len(out))
            d.geometry()
        except (ValueError, KeyError, IndexError) as exc:
            SAMPLE_FAILURES.append(str(exc))
            continue
        out.append(d)
    return out


def summarize(evs):
    cs = np.array([e.core_seconds for e in evs]) if evs else np.zeros(1)
    total = max([int(e.milestones_total) for e in evs], default=0)
    hist = [0] * (total + 1)
    for e in evs:
        if e.valid and e.feasible:
            hist[e.milestones] += 1
    stage1 = sum(bool(e.details.get("stage1_success")) for e in evs)
    certified = sum(e.certified is True for e in evs)
    return {"n": len(evs), "median_core_seconds": round(float(np.median(cs)), 4),
            "p90_core_seconds": round(float(np.percentile(cs, 90)), 4),
            "mean_core_seconds": round(float(np.mean(cs)), 4),
            "invalid_fraction": round(sum(not e.valid for e in evs) / max(len(evs), 1), 4),
            "infeasible_fraction": round(sum(e.valid and not e.feasible for e in evs) / max(len(evs), 1), 4),
            "success_fraction": round(sum(e.success for e in evs) / max(len(evs), 1), 4),
            # stage-1 successes before certification, and the share of them the finer step kept
            "stage1_successes": stage1, "certified_successes": certified,
            "certified_share": None if not stage1 else round(certified / stage1, 4),
            "milestone_histogram": hist}


def run(args):
    from hot_core.tasks import load_task
    # built before sampling: a reference rebuilt late in a long process has failed validation
    # (grammar state; reported), and the reference numbers must not depend on the random set
    args.reference_designs = [load_task(args.task).reference_design() for _ in range(args.reference)]
    t0 = time.time()
    designs = sample_designs(args.task, args.random, args.seed, args.sampler)
    t_sample = time.time() - t0
    methods = optimizer_names() if args.optimizer == "all" else [args.optimizer]
    starts = ["kinematic", "zero"] if args.start == "both" else [args.start]
    results = [bench_one(args, designs, m, t_sample, st) for m in methods for st in starts]
    if args.json:
        print(json.dumps(results[0] if len(results) == 1 else {"task": args.task, "results": results}))
    else:
        for out in results:
            for k, v in out.items():
                print(f"{k:>22}: {v}")
    return 0


def bench_one(args, designs, optimizer, t_sample, start=None):
    from hot_core.evaluate import evaluate
    evs = []
    for i, d in enumerate(designs):
        ev = evaluate(args.task, d, optimizer=optimizer, seed=args.seed + i, budget_steps=args.budget, start=start)
        evs.append(ev)
        if not args.json:
            print(f"\r  {i + 1}/{len(designs)}  last: {ev.milestones}/{ev.milestones_total} {ev.core_seconds:.2f} core-s"
                  f"{'' if ev.valid else ' invalid'}{'' if ev.feasible else ' infeasible'}", end="", file=sys.stderr, flush=True)
    if not args.json:
        print(file=sys.stderr)
    out = {"task": args.task, "sampler": args.sampler, "seed": args.seed, "optimizer": evs[0].optimizer if evs else None,
           "start": start or "kinematic",
           "sampling_seconds": round(t_sample, 2), **summarize(evs)}
    from hot_core.run.design_run import reason_key
    reasons = {}
    for e in evs:
        if e.reason:
            key = reason_key(e.reason)
            reasons[key] = reasons.get(key, 0) + 1
    out["reasons"] = reasons
    out["sampling_failures"] = len(SAMPLE_FAILURES)
    if SAMPLE_FAILURES:
        out["sampling_failure_example"] = SAMPLE_FAILURES[0]
    if args.reference:
        import copy
        refs = [evaluate(args.task, copy.deepcopy(d), optimizer=optimizer, seed=args.seed + k,
                         budget_steps=args.budget, start=start) for k, d in enumerate(args.reference_designs)]
        out["reference"] = summarize(refs)
    return out
