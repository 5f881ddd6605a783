"""`hot plot DIR [--out PNG]`: the paper's Fig. 3 for one design run."""
from hot_core.arguments import add_force, positive_int, writable


def register(sub):
    p = sub.add_parser("plot", help="plot a design run's milestone fractions (the paper's Fig. 3) as a PNG")
    p.add_argument("run_dir", metavar="DIR", help="a run directory written by hot design (or a folder holding one)")
    p.add_argument("--out", metavar="PNG", help="output file (default: the run directory's milestones.png)")
    add_force(p)
    p.add_argument("--window", type=positive_int, metavar="N",
                   help="rolling window in evaluations (default: config/run.yaml)")
    p.set_defaults(func=run)


def run(args):
    from hot_core.run import plot_run
    from hot_core.run.store import STORE_NAME, find_run_dir, store_path
    run_dir = find_run_dir(args.run_dir)
    if not store_path(run_dir).is_file():   # before the default output's folder is made
        raise FileNotFoundError(f"no design run in {run_dir} (missing {STORE_NAME})")
    out = writable(args.out or run_dir / "milestones.png", args.force)
    print(plot_run(run_dir, out, window=args.window))
    return 0
