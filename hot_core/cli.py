"""The `hot` command line. Each subcommand lives in hot_core/commands/<name>.py
and exposes `register(subparsers)`; this file only discovers and dispatches."""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys

from hot_core import __version__, commands
from hot_core.errors import ConfigError


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hot", description="HOT: design robot tools from scratch and use them with a robot arm.")
    parser.add_argument("--version", action="version", version=f"hot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        importlib.import_module(f"hot_core.commands.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"hot: config error: {exc}", file=sys.stderr)
        return 2
    except (FileNotFoundError, ValueError) as exc:
        print(f"hot: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception:  # a bug, not a bad input: keep the traceback, and an exit code of its own
        import traceback
        traceback.print_exc()
        print("hot: internal error (exit 3); please report it with the traceback above", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
