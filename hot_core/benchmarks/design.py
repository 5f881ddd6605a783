"""`hot bench design TASK --methods pooled,bass2 --seeds K`: the searchers on real evaluations.

Each method makes K design runs (seeds S..S+K-1) of the task with real stage-1
evaluations, their certification and the arm's verification, each until its
first verified success or its budget: the first-success index (FSI, every
evaluation counted, calibration included) and the core-hours spent up to it,
arm verification included. Random search is measured rather than simulated:
`--density N` uniformly drawn structures give its success density p (a
Clopper-Pearson 90 % interval with it), and its FSI median follows exactly, as
the median rank of the first of p*T successes among T terminals drawn without
replacement (hot_core.search.oracles.random_fsi_median), at p and at both ends
of its interval.

Every run keeps its own run directory under --out (default bench/design-TASK),
so an interrupted benchmark picks up where it stopped; all of them read and
write the machine's outcome store, so an evaluation made once (a structure two
seeds or two methods propose) is paid for once, while the core-hours still
count each evaluation at what it cost when it was made.
"""
from __future__ import annotations

import json
import math
import statistics
import sys
import time
from pathlib import Path

from hot_core.arguments import non_negative_int, positive_int
from hot_core.search import METHODS
from hot_core.search.config import search_config


def register(sub):
    cfg = search_config()["bench"]["design"]
    p = sub.add_parser("design", help="searchers on real evaluations: first verified success and core-hours per seed")
    p.add_argument("task", help="task name (config/tasks/<task>.yaml)")
    p.add_argument("--methods", default=",".join(cfg["methods"]),
                   help=f"comma-separated, from {', '.join(METHODS)} (random: from the measured density)")
    p.add_argument("--seeds", type=positive_int, default=int(cfg["seeds"]), help="design runs per method (seeds 0..K-1)")
    p.add_argument("--seed-offset", type=non_negative_int, default=0)
    p.add_argument("--budget", type=positive_int, default=int(cfg["budget"]), help="evaluations per run before it gives up")
    p.add_argument("--calibration", type=non_negative_int, default=int(cfg["calibration"]),
                   help="uniform random evaluations that open every run")
    p.add_argument("--density", type=non_negative_int, default=int(cfg["density"]), metavar="N",
                   help="uniform draws that measure random search's success density (0: skip)")
    p.add_argument("--workers", type=non_negative_int, default=None, help="workers per run (default: config/run.yaml)")
    p.add_argument("--grammar", action="append", default=[], metavar="KEY=VALUE",
                   help="override a task grammar limit for a smaller space, e.g. max_head_links=2 (repeatable)")
    p.add_argument("--out", default=None, metavar="DIR", help="where the runs live (default: bench/design-TASK)")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=main)


def _log(msg):
    print(msg, file=sys.stderr, flush=True)


def clopper_pearson(successes: int, n: int, level: float = 0.90) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion."""
    from scipy.stats import beta
    a = (1.0 - level) / 2
    lo = 0.0 if successes == 0 else float(beta.ppf(a, successes, n - successes + 1))
    hi = 1.0 if successes == n else float(beta.ppf(1 - a, successes + 1, n - successes))
    return lo, hi


def random_median(p: float, terminals: int) -> int | None:
    """Random search's FSI median at success density p on T terminals (None: p = 0, never)."""
    from hot_core.search.oracles import random_fsi_median
    if p <= 0:
        return None
    s = max(1, int(round(p * terminals)))
    return random_fsi_median(terminals, min(s, terminals))


def _run(task, run_dir: Path, method: str, seed: int, budget: int, calibration: int, workers, progress: bool,
         grammar: dict, stop_on_success: bool = True) -> dict:
    """One design run, resumed if run_dir holds an unfinished one, read back if it finished."""
    from hot_core.run import SUMMARY_NAME, DesignRun
    from hot_core.run.store import store_path
    summary_path = run_dir / SUMMARY_NAME
    if summary_path.is_file():
        s = json.loads(summary_path.read_text())
        done = s.get("first_success_index") is not None if stop_on_success else False
        if done or s.get("status") == "exhausted" or s.get("evaluations", 0) >= budget:
            return s
    if store_path(run_dir).exists():
        dr = DesignRun.resume(run_dir, budget=budget, workers=workers, progress=progress)
    else:
        dr = DesignRun.create(task, run_dir, method=method, seed=seed, budget=budget, calibration=calibration,
                              workers=workers, progress=progress, stop_on_success=stop_on_success, grammar=grammar,
                              refine=False)        # the benchmark measures the search: no stage 2
    return dr.run()


def _spent(run_dir: Path, upto: int | None) -> tuple[float, int]:
    """(core-hours, evaluations) of a run's evaluations up to eval_index `upto` (all if None):
    stage 1 with its certification, and the arm's verification of each success."""
    from hot_core.run.store import RunStore
    store = RunStore(run_dir, create=False)
    try:
        rows = store.rows(with_design=True)
    finally:
        store.close()
    core, n = 0.0, 0
    for r in rows:
        if upto is not None and r["eval_index"] > upto:
            break
        arm = ((r["design"].get("evaluation") or {}).get("arm") or {})
        core += float(r["core_s"] or 0.0) + float(arm.get("cpu_s") or 0.0)
        n += 1
    return core / 3600.0, n


def _terminals(task: str, grammar: dict) -> dict:
    from hot_core.search.geometric import terminal_count
    from hot_core.space import Space
    space = Space.for_task(task, **grammar)
    if grammar:
        space.count()
    return terminal_count(space, task)


def main(args) -> int:
    if args.seeds < 1 or args.budget < 1 or args.calibration < 0 or args.density < 0:
        raise ValueError("--seeds and --budget must be positive, --calibration and --density non-negative")
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise ValueError(f"unknown method(s) {bad}; choose from {', '.join(METHODS)}")
    cfg = search_config()["bench"]["design"]
    out_dir = Path(args.out or f"bench/design-{args.task}")
    progress = not args.no_progress
    t0 = time.time()
    from hot_core.arguments import key_values
    grammar = key_values(args.grammar, "--grammar")
    tinfo = _terminals(args.task, grammar)
    T = int(tinfo["terminals"])
    result = {"task": args.task, "terminals": T, "terminals_exact": tinfo["exact"], "budget": args.budget,
              "calibration": args.calibration, "seeds": list(range(args.seed_offset, args.seed_offset + args.seeds)),
              "out": str(out_dir), "methods": {}}
    density = None
    if args.density:
        _log(f"bench design {args.task}: random search's success density from {args.density} uniform draws")
        d_dir = out_dir / "random-density"
        s = _run(args.task, d_dir, "random", int(cfg["density_seed"]), args.density, args.density, args.workers,
                 progress, grammar, stop_on_success=False)
        core_h, n = _spent(d_dir, None)
        succ = int(s["successes"])
        lo, hi = clopper_pearson(succ, n)
        p = succ / n if n else 0.0
        med, med_lo, med_hi = random_median(p, T), random_median(hi, T), random_median(lo, T)
        density = {"draws": n, "successes": succ, "p": p, "p_interval_90": [lo, hi],
                   "core_seconds_per_evaluation": round(3600 * core_h / max(n, 1), 4),
                   "fsi_median": med, "fsi_median_interval_90": [med_lo, med_hi], "run_dir": str(d_dir)}
        result["random_density"] = density
        _log(f"  random: {succ} of {n} draws succeed (p {p:.2e}, 90 % [{lo:.2e}, {hi:.2e}]); FSI median "
             f"{med if med else 'never'} (90 % [{med_lo}, {med_hi if med_hi else 'never'}])")
    for m in methods:
        if m == "random":
            if density is None:
                raise ValueError("method random is read from the density measurement: give --density N")
            cs = density["core_seconds_per_evaluation"]
            result["methods"]["random"] = {
                "source": "exact from the measured density", "fsi_median": density["fsi_median"],
                "fsi_median_interval_90": density["fsi_median_interval_90"],
                "core_hours_median": None if density["fsi_median"] is None else round(density["fsi_median"] * cs / 3600, 4)}
            continue
        fsis, hours, t1 = [], [], time.time()
        for seed in result["seeds"]:
            r_dir = out_dir / f"{m}-s{seed}"
            s = _run(args.task, r_dir, m, seed, args.budget, args.calibration, args.workers, progress, grammar)
            fsi = s["first_success_index"]
            h, _ = _spent(r_dir, fsi)
            fsis.append(fsi)
            hours.append(round(h, 4))
            _log(f"  {m} seed {seed}: first verified success {fsi if fsi else 'none'} "
                 f"({s['evaluations']} evaluations, {h:.3f} core-h, {s.get('from_outcome_store', 0)} from the "
                 f"outcome store; {time.time() - t1:.0f} s)")
        result["methods"][m] = _summary(fsis, hours, density)
    result["seconds"] = round(time.time() - t0, 1)
    if args.json:
        print(json.dumps(result))
        return 0
    _print(result)
    return 0


def _summary(fsis, hours, density) -> dict:
    vals = [f if f is not None else math.inf for f in fsis]
    med = statistics.median(vals)
    fmt = lambda v: None if v == math.inf else (int(v) if float(v).is_integer() else float(v))
    out = {"fsi": fsis, "fsi_median": fmt(med), "fsi_min": fmt(min(vals)), "fsi_max": fmt(max(vals)),
           "failed": sum(f is None for f in fsis), "core_hours": hours,
           "core_hours_median": round(statistics.median(hours), 4), "core_hours_min": min(hours),
           "core_hours_max": max(hours)}
    if density is not None and out["fsi_median"]:
        rm, (rlo, rhi) = density["fsi_median"], density["fsi_median_interval_90"]
        out["ratio_to_random"] = None if rm is None else round(rm / out["fsi_median"], 2)
        out["ratio_to_random_interval_90"] = [None if rlo is None else round(rlo / out["fsi_median"], 2),
                                              None if rhi is None else round(rhi / out["fsi_median"], 2)]
    return out


def _print(r):
    d = r.get("random_density")
    print(f"{r['task']}: {r['terminals']:,} terminals{'' if r['terminals_exact'] else ' (estimate)'}, "
          f"calibration {r['calibration']}, budget {r['budget']}, seeds {len(r['seeds'])}")
    if d:
        print(f"random: {d['successes']} verified successes in {d['draws']} uniform draws "
              f"(p = {d['p']:.2e}, 90 % [{d['p_interval_90'][0]:.2e}, {d['p_interval_90'][1]:.2e}]); "
              f"{d['core_seconds_per_evaluation']:.2f} core-s per evaluation")
    show = lambda v: "never" if v is None else str(v)
    print(f"{'method':<10}{'median FSI':>12}{'range':>16}{'failed':>8}{'core-h median':>15}{'random/method':>22}")
    for m, x in r["methods"].items():
        if m == "random":
            lo, hi = x["fsi_median_interval_90"]
            rng = f"[{show(lo)}, {show(hi)}]"
            print(f"{m:<10}{show(x['fsi_median']):>12}{rng:>16}{'':>8}{show(x['core_hours_median']):>15}"
                  f"{'(exact from p)':>22}")
            continue
        ratio = x.get("ratio_to_random")
        iv = x.get("ratio_to_random_interval_90") or [None, None]
        rtxt = "" if ratio is None and iv[0] is None else f"{show(ratio)}x [{show(iv[0])}, {show(iv[1])}]"
        rng = f"[{show(x['fsi_min'])}, {show(x['fsi_max'])}]"
        print(f"{m:<10}{show(x['fsi_median']):>12}{rng:>16}{x['failed']:>8}{x['core_hours_median']:>15.3f}{rtxt:>22}")
