"""`hot bench search TASK`: first-success index (FSI) of BASS and the baselines
on one design space with an outcome oracle; the calibration x lookahead
ablation (paper Table 2a); and the CPU cost of guided proposals in real runs.

Random search's FSI is drawn exactly rather than simulated when the oracle
knows its success count (on a space too large to sweep: the pruned census's exact S
and the estimated T of config/oracles.yaml, whose stderr the ratios carry as a range): the FSI of uniform sampling without replacement is
the rank of the earliest of the S successes in a uniform random order, so we
draw S distinct ranks out of T (Floyd's method) and take the smallest.
"""
from __future__ import annotations

import json
import statistics
import sys
import time

import numpy as np

from hot_core.arguments import comma_separated, non_negative_int, positive_int
from hot_core.search import METHODS, make_searcher
from hot_core.search.config import search_config, stages_for
from hot_core.search.geometric import GeometricOracle
from hot_core.search.geometric import terminal_count as geometric_terminal_count
from hot_core.search.oracles import ReplayOracle, random_fsi, random_fsi_median
from hot_core.search.runner import run_to_success


def register(sub):
    cfg = search_config()["bench"]
    p = sub.add_parser("search", help="BASS vs baselines: first-success index on a design space")
    p.add_argument("task", help="task name (config/tasks/<task>.yaml), or 'toy' for the built-in toy DAG")
    p.add_argument("--oracle", choices=("geometric", "replay"), default="geometric",
                   help="geometric: outcomes from the terminal's boxes (config/oracles.yaml); "
                        "replay: recorded evaluations (--record)")
    p.add_argument("--record", help="--oracle replay: a design run's directory, its run.sqlite, or a CSV")
    p.add_argument("--methods", default=None,
                   help=f"comma-separated, from {', '.join(METHODS)}")
    p.add_argument("--seeds", type=positive_int, default=int(cfg["seeds"]), help="seeds 0..K-1")
    p.add_argument("--seed-offset", type=non_negative_int, default=0)
    p.add_argument("--budget", type=positive_int, default=int(cfg["budget"]), help="evaluations before a run gives up")
    p.add_argument("--calibration-budget", type=non_negative_int, default=int(cfg["calibration_budget"]))
    p.add_argument("--batch", type=positive_int, default=1, help="proposals per round (parallel workers)")
    p.add_argument("--searcher-option", action="append", default=[], metavar="KEY=VALUE",
                   help="passed to the searcher (e.g. mode_twins=false for pooled); repeatable")
    p.add_argument("--ablation", action="store_true", help="calibration budget x lookahead table (BASS only)")
    p.add_argument("--calibration-budgets", type=comma_separated(non_negative_int), help="ablation columns, comma-separated (default from config/search.yaml)")
    p.add_argument("--lookahead", type=comma_separated(positive_int), help="ablation rows, comma-separated lookahead depths (default from config)")
    p.add_argument("--proposal-cost", action="store_true",
                   help="CPU per guided proposal in real runs, expansion included, 0 and N pending")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=main)


_SPACES: dict = {}  # spaces handed in by a caller that has one built already


def _space(task):
    """A space for one run. Every run gets a fresh one: the lazy space keeps the path by
    which it first reached each node, and the calibration replays along those paths, so
    sharing one space would let earlier runs shape later ones."""
    if task in _SPACES:
        return _SPACES[task]
    return _build_space(task)


def _build_space(task):
    if task == "toy":
        from hot_core.search.toy import ToySpace
        return ToySpace(n_items=14, max_links=4)
    from hot_core.space import Space
    return Space.for_task(task)


def _oracle(args, space, seed, stages):
    if args.oracle == "replay":
        if not args.record:
            raise ValueError("--oracle replay needs --record PATH")
        return ReplayOracle(space, args.record, stages)
    return GeometricOracle(space, seed, stages, task=args.task)


def _summary(fsis, budget):
    vals = [f if f is not None else float("inf") for f in fsis]
    med = statistics.median(vals)
    fmt = lambda v: None if v == float("inf") else (int(v) if float(v).is_integer() else float(v))
    q25, q75 = np.percentile(vals, [25, 75]) if all(np.isfinite(vals)) else (None, None)
    return {"fsi_median": fmt(med), "fsi_min": fmt(min(vals)), "fsi_max": fmt(max(vals)),
            "fsi_q25": None if q25 is None else float(q25), "fsi_q75": None if q75 is None else float(q75),
            "fsi": fsis, "failed": sum(f is None for f in fsis), "budget": budget}


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def main(args) -> int:
    args.methods_given = args.methods is not None
    if args.methods is None:
        args.methods = ",".join(search_config()["bench"]["methods"])
    if args.proposal_cost:
        return proposal_cost(args)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method(s) {bad}; choose from {', '.join(METHODS)}")
    t0 = time.time()
    space = _space(args.task)
    from hot_core.tasks import load_task
    task = None if args.task == "toy" else load_task(args.task)
    stages = stages_for(task, search_config())
    swept = getattr(space, "sweepable", True)
    T = space.terminal_count() if swept else None
    t_info = {"terminals": T, "stderr": 0, "exact": True, "source": "exact sweep"}
    if T is None:
        if args.oracle != "geometric":
            raise ValueError(f"{args.task}: the space is too large to sweep; only the geometric oracle "
                             "knows its success count (pruned census) and terminal count (estimate)")
        # a space too large to sweep: the terminal count is an estimate read from one place
        # (config/oracles.yaml terminal_estimates); the success count stays exact
        t_info = geometric_terminal_count(space, args.task)
        T = t_info["terminals"]
    _log(f"space {args.task}: {T} terminals ({'exact' if t_info['exact'] else 'estimate +- ' + str(t_info['stderr'])}, "
         f"{time.time() - t0:.1f}s)")
    seeds = list(range(args.seed_offset, args.seed_offset + args.seeds))
    oracles = {s: _oracle(args, space, s, stages) for s in seeds}
    succ = sorted({o.successes for o in oracles.values()})
    _log(f"oracle {args.oracle}: {succ} successes ({time.time() - t0:.1f}s)")
    opts = {"task": task} if task else {}
    for kv in args.searcher_option:
        k, sep, v = kv.partition("=")
        if not sep:
            raise ValueError(f"--searcher-option needs KEY=VALUE, got {kv!r}")
        opts[k.strip()] = v.strip()

    def world(seed):
        """(space, oracle) for one run; the oracle must read keys of the run's own space."""
        sp = _space(args.task)
        return sp, (oracles[seed] if sp is space else _oracle(args, sp, seed, stages))

    if args.ablation:
        return ablation(args, world, seeds, opts, T, succ)
    out = {"task": args.task, "oracle": args.oracle, "terminals": T,
           "successes": succ[0] if len(succ) == 1 else succ,
           "calibration_budget": args.calibration_budget, "budget": args.budget, "batch": args.batch,
           "seeds": seeds, "searcher_options": args.searcher_option, "methods": {}}
    out.update(terminals_exact=t_info["exact"], terminals_stderr=t_info["stderr"], terminals_source=t_info["source"])
    exact = random_fsi_median(T, succ[0]) if len(succ) == 1 and succ[0] > 0 else None
    out["random_fsi_median_exact"] = exact
    # exact in S; with an estimated T it carries T's uncertainty: the median at T -+ 1 stderr
    spread = None
    if exact is not None and t_info["stderr"]:
        spread = [random_fsi_median(max(T - t_info["stderr"], succ[0]), succ[0]),
                  random_fsi_median(T + t_info["stderr"], succ[0])]
    out["random_fsi_median_range"] = spread
    for m in methods:
        fsis, t1 = [], time.time()
        for s in seeds:
            if m == "random" and exact is not None:
                # uniform draws without replacement: the first success's rank is drawn exactly,
                # no evaluations simulated (the calibration draws are uniform draws too)
                fsis.append(random_fsi(T, succ[0], np.random.default_rng([s, 1])))
            else:
                sp, o = world(s)
                f, _ = run_to_success(m, sp, o, args.calibration_budget, s, args.budget, args.batch, **opts)
                fsis.append(f)
            _log(f"{m} seed {s}: FSI {fsis[-1]}  ({time.time() - t1:.0f}s)")
        out["methods"][m] = dict(_summary(fsis, args.budget), seconds=round(time.time() - t1, 1))
        if m == "random" and exact is not None:
            out["methods"][m]["shortcut"] = "exact draw of the first success's rank in a uniform order"
    for m, r in out["methods"].items():
        # against the exact median of random search, never a median of a few draws
        r["ratio_to_random"] = round(exact / r["fsi_median"], 2) if exact and r["fsi_median"] else None
        r["ratio_to_random_range"] = ([round(x / r["fsi_median"], 2) for x in spread]
                                      if spread and r["fsi_median"] else None)
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"{args.task}: {T} terminals, successes {out['successes']}, oracle {args.oracle}, "
          f"calibration {args.calibration_budget}, budget {args.budget}, seeds {len(seeds)}, batch {args.batch}")
    print(f"{'method':<10}{'median FSI':>12}{'min':>10}{'max':>10}{'random/method':>15}")
    for m, r in out["methods"].items():
        show = lambda v: f">{args.budget}" if v is None else str(v)
        ratio = "" if r["ratio_to_random"] is None else f"{r['ratio_to_random']:.1f}x"
        print(f"{m:<10}{show(r['fsi_median']):>12}{show(r['fsi_min']):>10}{show(r['fsi_max']):>10}{ratio:>15}")
    if "random_fsi_median_exact" in out:
        print(f"random, exact median over all orders: {out['random_fsi_median_exact']}")
    return 0


def ablation(args, world, seeds, opts, T, succ) -> int:
    cfg = dict(search_config()["bench"]["ablation"])
    if args.calibration_budgets:
        cfg["calibration_budgets"] = args.calibration_budgets
    if args.lookahead:
        cfg["lookahead"] = args.lookahead
    budget = args.budget
    rows = {}
    for look in cfg["lookahead"]:
        for cb in cfg["calibration_budgets"]:
            fsis = []
            for s in seeds:
                sp, o = world(s)
                f, _ = run_to_success(f"bass{look}", sp, o, int(cb), s, budget, args.batch, **opts)
                fsis.append(f)
                _log(f"N={look} calibration {cb} seed {s}: FSI {f}")
            rows[f"N={look},cal={cb}"] = _summary(fsis, budget)
    out = {"task": args.task, "terminals": T, "successes": succ[0] if len(succ) == 1 else succ,
           "budget": budget, "seeds": seeds, "ablation": rows}
    if args.json:
        print(json.dumps(out))
        return 0
    cbs = cfg["calibration_budgets"]
    print(f"BASS ablation on {args.task} (median FSI over {len(seeds)} seeds, limit {budget})")
    print(f"{'lookahead':<12}" + "".join(f"{'cal ' + str(c):>14}" for c in cbs))
    for look in cfg["lookahead"]:
        cells = []
        for c in cbs:
            v = rows[f"N={look},cal={c}"]["fsi_median"]
            cells.append(f">{budget}" if v is None else str(v))
        print(f"{'N=' + str(look):<12}" + "".join(f"{x:>14}" for x in cells))
    return 0


def proposal_cost(args) -> int:
    """CPU cost of guided proposals in real runs on TASK's space with the geometric oracle:
    propose() timed per call after the calibration, expansion of the lazy space included
    (every node a proposal touches for the first time is expanded inside the call), once
    with no evaluation pending (each outcome observed before the next proposal) and once
    with `pending` evaluations in flight (propose one, observe the oldest)."""
    cfg = search_config()["bench"]["proposal_cost"]
    n_props, n_pending = int(cfg["proposals"]), int(cfg["pending"])
    methods = [m.strip() for m in args.methods.split(",") if m.strip()] if args.methods_given else list(cfg["methods"])
    from hot_core.tasks import load_task
    task = args.task
    stages = stages_for(None if task == "toy" else load_task(task), search_config())
    out = {"task": task, "calibration_budget": args.calibration_budget, "proposals": n_props, "methods": {}}
    for m in methods:
        for pend in (0, n_pending):
            sp = _build_space(task)
            oracle = _oracle(args, sp, args.seed_offset, stages)
            s = make_searcher(m, sp, args.calibration_budget, args.seed_offset, task=task)
            while s.phase == "calibration":
                for p in s.propose(1):
                    s.observe(p.id, oracle(p.terminal))
            queue, cpu = [], []
            for _ in range(pend):                    # fill the pipeline
                queue += s.propose(1)
            while len(cpu) < n_props:
                c0 = time.process_time()
                got = s.propose(1)
                cpu.append(time.process_time() - c0)
                queue += got
                if not got and not queue:
                    break
                p = queue.pop(0)
                s.observe(p.id, oracle(p.terminal))
            ms = 1e3 * np.asarray(cpu)
            out["methods"].setdefault(m, {})[f"pending_{pend}"] = {
                "cpu_ms_mean": round(float(ms.mean()), 3), "cpu_ms_median": round(float(np.median(ms)), 3),
                "cpu_ms_p95": round(float(np.percentile(ms, 95)), 3), "cpu_ms_max": round(float(ms.max()), 3),
                "frontier_nodes": s.frontier_size() if hasattr(s, "frontier_size") else None,
                "materialized_nodes": len(s.dag.nodes)}
            _log(f"{m} pending {pend}: {out['methods'][m][f'pending_{pend}']}")
    if args.json:
        print(json.dumps(out))
        return 0
    for m, r in out["methods"].items():
        for k, v in r.items():
            print(f"{m:<10}{k:<12} mean {v['cpu_ms_mean']:.3f} ms CPU, median {v['cpu_ms_median']:.3f}, "
                  f"p95 {v['cpu_ms_p95']:.3f}, max {v['cpu_ms_max']:.3f} (frontier {v['frontier_nodes']})")
    return 0
