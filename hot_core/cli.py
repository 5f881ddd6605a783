"""The `hot` command line. Each subcommand lives in hot_core/commands/<name>.py
and exposes `register(subparsers)`; this file only discovers and dispatches, and maps
what went wrong to the exit status (EXIT_STATUS); the arguments' conventions are in
hot_core/commands/_args.py."""
from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys

from hot_core import __version__, commands
from hot_core.arguments import Parser
from hot_core.errors import ConfigError

EXIT_STATUS = """exit status (every command):
  0    done: the command did what was asked (a tool that succeeds, a file written, ...)
  1    the task was not achieved (a tool that does not succeed, a design run without a
       success, an execution that fails the task)
  2    a user error: bad arguments (a number out of range, an output that exists without
       --force), a bad config, an unknown task, a missing or malformed file, a Design refused
       before any simulation
  3    an internal error (a bug: the traceback is printed)
  130  interrupted (Ctrl-C, SIGTERM); `hot design --resume DIR` continues a design run

outputs go to the path given or beside the input (runs/ for a task's reference tool), and
never over an existing file unless --force is given."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hot", description="HOT: design robot tools from scratch and use them with a robot arm.",
                    epilog=EXIT_STATUS, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"hot {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        importlib.import_module(f"hot_core.commands.{info.name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    # MuJoCo picks its GL backend once, when it is first imported: offscreen (EGL) unless the
    # user chose one, so that `hot render` and the demo's video work without a display
    os.environ.setdefault("MUJOCO_GL", "egl")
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
    except (FileNotFoundError, FileExistsError, ValueError) as exc:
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
