"""`hot bench <what>`: benchmarks. Each benchmark module in hot_core/benchmarks
exposes register(subparsers) and is discovered here."""
import importlib
import pkgutil


def register(sub):
    from hot_core import benchmarks
    p = sub.add_parser("bench", help="run a benchmark (search, evaluate, space, arm, ...)")
    bsub = p.add_subparsers(dest="bench", metavar="BENCHMARK")
    for info in sorted(pkgutil.iter_modules(benchmarks.__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"hot_core.benchmarks.{info.name}").register(bsub)
    p.set_defaults(func=lambda args: p.print_help() or 2)
