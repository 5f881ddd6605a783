"""Loads config/run.yaml (every number a design run uses)."""
from __future__ import annotations

from pathlib import Path

import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError

_REQUIRED = ("defaults", "timeouts", "local", "ray", "progress", "plot", "seeds")


def run_config(path: str | Path | None = None) -> dict:
    p = Path(path) if path else config_dir() / "run.yaml"
    if not p.is_file():
        raise FileNotFoundError(f"run config not found: {p}")
    with open(p) as f:
        data = yaml.safe_load(f) or {}
    for k in _REQUIRED:
        if not isinstance(data.get(k), dict):
            raise ConfigError(p, k, "missing or not a mapping")
    for k in ("budget", "calibration", "workers", "seed"):
        v = data["defaults"].get(k)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            raise ConfigError(p, f"defaults.{k}", f"must be a non-negative integer, got {v!r}")
    t = data["timeouts"].get("evaluation_s")
    if not isinstance(t, (int, float)) or t <= 0:
        raise ConfigError(p, "timeouts.evaluation_s", f"must be a positive number of seconds, got {t!r}")
    return data
