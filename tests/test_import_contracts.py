"""The layers are an import contract (.importlinter, checked with import-linter): nothing imports
a layer above its own, the search, the arm and stage 2 know nothing of each other, hot_core never
imports ROS, and hot_core's subpackages import each other without cycles. Lazy imports inside
functions count like any other. Every contract is kept; none is hidden with an ignore."""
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

def _contracts() -> dict:
    cp = configparser.ConfigParser()
    cp.read(CONFIG)
    return {sec.split(":", 2)[2]: cp[sec] for sec in cp.sections() if sec.startswith("importlinter:contract:")}


def _lint(contract: str) -> subprocess.CompletedProcess:
    if not LINT.is_file():
        pytest.fail(f"{LINT} missing: requirements.txt installs import-linter (make venv)")
    return subprocess.run([str(LINT), "--config", str(CONFIG), "--contract", contract, "--no-cache"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("contract", list(_contracts()))
def test_the_contract_is_kept(contract):
    r = _lint(contract)
    assert r.returncode == 0, f"import contract {contract!r} broken:\n{r.stdout[-4000:]}{r.stderr[-2000:]}"
    assert "0 broken" in r.stdout


def test_every_subpackage_of_hot_core_has_a_layer():
    """A new module of hot_core is in the layers contract: nothing sits outside it unchecked."""
    layers = _contracts()["layers"]["layers"]
    named = set(re.findall(r"hot_core\.(\w+)", layers))
    mods = {m.name for m in pkgutil.iter_modules(hot_core.__path__)}
    assert mods - named == set(), f"modules of hot_core in no layer of {CONFIG.name}: {sorted(mods - named)}"
    assert named - mods == set(), f"layers naming no module of hot_core: {sorted(named - mods)}"
    assert layers.split()[0] == "hot_ros"                       # the nodes sit above all of hot_core
