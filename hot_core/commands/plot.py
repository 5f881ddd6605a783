"""`hot plot DIR [--out PNG]`: the paper's Fig. 3 for one design run."""


def register(sub):
    p = sub.add_parser("plot", help="plot a design run's milestone fractions (the paper's Fig. 3) as a PNG")
    p.add_argument("run_dir", metavar="DIR", help="a run directory written by hot design")
    p.add_argument("--out", metavar="PNG", help="output file (default: DIR/milestones.png)")
    p.add_argument("--window", type=int, metavar="N", help="rolling window in evaluations (default: config/run.yaml)")
    p.set_defaults(func=run)


def run(args):
    from hot_core.run import plot_run
    out = plot_run(args.run_dir, args.out, window=args.window)
    print(out)
    return 0
