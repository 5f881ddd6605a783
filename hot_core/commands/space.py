"""`hot space TASK`: count the task's design space exactly.

The exact sweep is cached per grammar (hot_core.space: HOT_CACHE_DIR, default ~/.cache/hot):
a space swept once, by this command, a design run or a benchmark, is read from the cache
("source": "cache", with the seconds and memory the sweep took when it ran)."""
import json
import sys

from hot_core.arguments import non_negative_int, positive_int


def register(sub):
    p = sub.add_parser("space", help="count a task's design space (terminals, partial states, nodes, edges)")
    p.add_argument("task", help="task name (config/tasks/<task>.yaml) or a task YAML path")
    p.add_argument("--max-head-links", type=positive_int, default=None, help="override the grammar's head-link limit")
    p.add_argument("--estimate", type=positive_int, default=None, metavar="SAMPLES",
                   help="estimate the counts from SAMPLES random construction paths instead of sweeping")
    p.add_argument("--estimator", choices=["superset", "knuth"], default="knuth",
                   help="with --estimate: 'superset' counts terminals from the exact uniform sampler's "
                        "acceptance rate (hot_core.space.uniform; binomial error, terminals only), 'knuth' "
                        "estimates terminals, nodes and edges from random walks (heavy-tailed)")
    p.add_argument("--sweep", action="store_true",
                   help="sweep exactly even where config/space.yaml says the space is too large")
    p.add_argument("--seed", type=non_negative_int, default=0)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args):
    from hot_core.space import Space
    from hot_core.tasks import load_task

    overrides = {} if args.max_head_links is None else {"max_head_links": args.max_head_links}
    space = Space(load_task(args.task).grammar(**overrides))
    g = space.grammar
    if args.estimate and args.estimator == "superset":
        from hot_core.space.uniform import estimate_terminals

        def tick(done, total):
            if not args.json:
                print(f"  {done:,} / {total:,} samples", file=sys.stderr, flush=True)
        out = estimate_terminals(space, samples=args.estimate, seed=args.seed, progress=tick)
    elif args.estimate:
        from hot_core.space.estimate import estimate_space
        out = estimate_space(g, samples=args.estimate, seed=args.seed)
    else:
        if not space.counted and not args.sweep and not space.sweepable:
            raise ValueError(f"{args.task}: {g.tg.max_head_links} head links is beyond config/space.yaml's "
                             "sweep_max_head_links (an exact sweep would need hours and far more memory than "
                             "this machine has); use --estimate N, or --sweep to try anyway")
        layers = []   # a sweep reports each layer; a count read from the cache none

        def progress(layer, n, nxt, terms):
            layers.append(layer)
            if not args.json:
                print(f"  layer {layer:2d}: {n:>10,} states -> {nxt:>10,} next, {terms:>9,} terminals (one mode)",
                      file=sys.stderr, flush=True)
        out = space.count(progress).summary()
        out.update(source="sweep" if layers else "cache", cache=str(space.cache_path))
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:>20}: {v:,}" if isinstance(v, int) else f"{k:>20}: {v}")
    return 0
