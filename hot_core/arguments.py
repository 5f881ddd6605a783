"""What every `hot` command shares about its arguments: the parser, the checks on numbers,
where outputs go, and how a Design is named on the command line.

Numbers: each is parsed by one of the type helpers below (positive_int, non_negative_int,
positive_float, non_negative_float, size). A value outside its range is refused by argparse
before the command runs, as one line: "hot evaluate: error: --budget must be at least 1,
got 0", exit 2.

Outputs: a command writes to the path given, or to a default beside its input (or under
runs/ for a task's reference tool): default_output(). It never writes over an existing
file unless --force is given: writable() refuses with OutputExists (exit 2), naming the
file, before any work is done.

Designs: a positional DESIGN is a Design JSON file or a task name (its reference tool):
design_argument().
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

# prefix of every message the number helpers give; Parser.error joins it to the option's
# name ("--budget must be at least 1, got 0") instead of argparse's "argument --budget: ..."
_MUST = "must be "


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit 2): the usage is one `--help` away."""

    def error(self, message):
        if message.startswith("argument ") and (": " + _MUST) in message:
            name, _, rest = message[len("argument "):].partition(": ")
            message = f"{name.split('/')[-1]} {rest}"
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _number(kind, low: float, inclusive: bool, what: str):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_MUST}{'an integer' if kind is int else 'a number'}, "
                                             f"got {text!r}") from None
        if value != value or (value < low if inclusive else value <= low):   # value != value: NaN
            raise argparse.ArgumentTypeError(f"{_MUST}{what}, got {text}")
        return value
    parse.__name__ = what
    return parse


positive_int = _number(int, 1, True, "at least 1")
non_negative_int = _number(int, 0, True, "0 or more")
positive_float = _number(float, 0.0, False, "a number above 0")
non_negative_float = _number(float, 0.0, True, "a number of 0 or more")


def comma_separated(item):
    """A type for a comma-separated list whose every entry `item` (one of the helpers above) parses."""
    def parse(text: str) -> list:
        return [item(x.strip()) for x in text.split(",") if x.strip()]
    parse.__name__ = f"comma-separated {item.__name__}"
    return parse


def size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT in pixels, both at least 1."""
    w, x, h = text.lower().partition("x")
    try:
        wh = (int(w), int(h)) if x else None
    except ValueError:
        wh = None
    if wh is None or min(wh) < 1:
        raise argparse.ArgumentTypeError(f"{_MUST}WIDTHxHEIGHT with both at least 1 pixel, got {text!r}")
    return wh


# ---------------------------------------------------------------- outputs

class OutputExists(FileExistsError):
    """An output that would replace an existing file (exit 2, like every bad input)."""


def add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true", help="write over existing output files")


def writable(path, force: bool = False, flag: str = "--out") -> Path:
    """`path` as a Path, once it is sure that writing it replaces nothing (or force is given);
    its folder is created. Called once the inputs have been read and before any work, so a
    refusal costs nothing and a bad input leaves no folder behind."""
    path = Path(path)
    if path.is_dir():
        raise OutputExists(f"{flag} {path} is a folder, not a file")
    if path.exists() and not force:
        raise OutputExists(f"{path} exists; give another {flag} or --force to write over it")
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def default_output(spec: str, what: str, suffix: str = ".design.json") -> Path:
    """Where a command writes what it made from DESIGN `spec` when no --out is given: beside
    a Design file (NAME.WHAT.design.json for NAME.design.json or NAME.json), or under runs/ for a
    task's reference tool (runs/TASK_reference.WHAT.design.json). Never the input itself."""
    p = Path(spec)
    if is_design_file(spec):
        stem = p.name[:-len(".design.json")] if p.name.endswith(".design.json") else p.stem
        return p.with_name(f"{stem}.{what}{suffix}")
    return Path("runs") / f"{spec}_reference.{what}{suffix}"


# ---------------------------------------------------------------- designs

DESIGN_HELP = "a Design JSON file, or a task name for its reference tool"


def is_design_file(spec: str) -> bool:
    """A DESIGN argument that names a file (an existing path, or one ending in .json) rather
    than a task: the rule of hot_core.shape.io.load_design, which design_argument reads with."""
    p = Path(spec)
    return p.suffix == ".json" or p.exists()


def design_argument(spec: str):
    """The hot_core.design.Design that DESIGN names (see DESIGN_HELP); a missing or malformed
    file, or an unknown task, raises FileNotFoundError or ValueError naming `spec` (exit 2)."""
    from hot_core.shape.io import load_design
    return load_design(spec)


def note(text: str) -> None:
    """A line of progress or commentary: on stderr, so stdout stays the result."""
    print(text, file=sys.stderr, flush=True)


def key_values(pairs, flag="--evaluator-option") -> dict:
    """KEY=VALUE arguments as a dict; VALUE parsed as JSON where it can be (a number, a list)."""
    out = {}
    for item in pairs:
        if "=" not in item:
            raise ValueError(f"{flag} needs KEY=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        try:
            out[k.strip()] = json.loads(v)
        except json.JSONDecodeError:
            out[k.strip()] = v
    return out
