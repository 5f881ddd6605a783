"""The layers are an import contract (.importlinter, checked with import-linter): nothing imports
a layer above its own, the search, the arm and stage 2 know nothing of each other, hot_core never
imports ROS, and hot_core's subpackages import each other without cycles. Lazy imports inside
functions count like any other.

Two contracts are broken today and are not hidden with an ignore: each test below names the
imports that break them, and fails if one more appears or one of them is gone (then delete it
from OPEN)."""
import configparser
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import hot_core

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / ".importlinter"
LINT = Path(sys.executable).with_name("lint-imports")

# contract id -> the violations lint-imports reports, as it writes them, and why they are open
OPEN = {
    "no-ros-in-core": ({"hot_core.commands.echo -> diagnostic_msgs (l.54)",
                        "hot_core.commands.echo -> rclpy (l.53, l.55, l.56)"},
                       "`hot echo` subscribes to hot/progress with rclpy from hot_core (hot_core/commands/echo.py "
                       "lines 53-56); its subscriber belongs in hot_ros, the CLI calling it"),
    "acyclic": ({".commands -> .benchmarks (1 import)"},
                "hot_core/benchmarks/design.py line 135 imports hot_core.commands.design._options (a KEY=VALUE "
                "parser) while `hot bench` (hot_core/commands/bench.py) imports the benchmarks: the parser belongs "
                "below both"),
}


def _contracts() -> dict:
    cp = configparser.ConfigParser()
    cp.read(CONFIG)
    return {sec.split(":", 2)[2]: cp[sec] for sec in cp.sections() if sec.startswith("importlinter:contract:")}


def _lint(contract: str) -> subprocess.CompletedProcess:
    if not LINT.is_file():
        pytest.fail(f"{LINT} missing: requirements.txt installs import-linter (make venv)")
    return subprocess.run([str(LINT), "--config", str(CONFIG), "--contract", contract, "--no-cache"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def _violations(out: str) -> set:
    """The '- importer -> imported (l.N)' lines of a broken contract's report (one per import;
    an indirect chain's later links are indented under its first)."""
    return {m.group(1).strip() for m in re.finditer(r"^-\s+(\S.*->.*)$", out, re.M)}


@pytest.mark.parametrize("contract", [c for c in _contracts() if c not in OPEN])
def test_the_contract_is_kept(contract):
    r = _lint(contract)
    assert r.returncode == 0, f"import contract {contract!r} broken:\n{r.stdout[-4000:]}{r.stderr[-2000:]}"
    assert "0 broken" in r.stdout


@pytest.mark.parametrize("contract", sorted(OPEN))
def test_an_open_violation_is_exactly_the_known_one(contract):
    known, why = OPEN[contract]
    r = _lint(contract)
    got = _violations(r.stdout)
    assert r.returncode != 0 or got, f"{contract!r} is kept now: remove it from OPEN ({why})"
    assert got == known, f"{contract!r}: new {sorted(got - known)}, gone {sorted(known - got)} (open: {why})\n{r.stdout[-3000:]}"


def test_every_subpackage_of_hot_core_has_a_layer():
    """A new module of hot_core is in the layers contract: nothing sits outside it unchecked."""
    layers = _contracts()["layers"]["layers"]
    named = set(re.findall(r"hot_core\.(\w+)", layers))
    mods = {m.name for m in pkgutil.iter_modules(hot_core.__path__)}
    assert mods - named == set(), f"modules of hot_core in no layer of {CONFIG.name}: {sorted(mods - named)}"
    assert named - mods == set(), f"layers naming no module of hot_core: {sorted(named - mods)}"
    assert layers.split()[0] == "hot_ros"                       # the nodes sit above all of hot_core
