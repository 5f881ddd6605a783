"""Loads config/run.yaml (every number a design run uses)."""
from __future__ import annotations

from pathlib import Path

import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError

_REQUIRED = ("defaults", "timeouts", "local", "ray", "progress", "plot", "seeds", "schedule")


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
    w = data["schedule"].get("lag")
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise ConfigError(p, "schedule.lag", f"must be a positive integer (proposals outstanding), got {w!r}")
    e = data["seeds"].get("evaluation")
    if isinstance(e, bool) or not isinstance(e, int) or e < 0:
        raise ConfigError(p, "seeds.evaluation", f"must be a non-negative integer, got {e!r}")
    if not isinstance(data["schedule"].get("in_order"), bool):
        raise ConfigError(p, "schedule.in_order", f"must be true or false, got {data['schedule'].get('in_order')!r}")
    iv = data["progress"].get("status_interval_s")
    if not isinstance(iv, (int, float)) or iv < 0:
        raise ConfigError(p, "progress.status_interval_s", f"must be a non-negative number of seconds, got {iv!r}")
    data["stage2"] = _stage2(data.get("stage2") or {}, p)
    return data


def _stage2(s: dict, p) -> dict:
    """The `stage2` section with its defaults, checked (a bad value names its key)."""
    if not isinstance(s, dict):
        raise ConfigError(p, "stage2", "must be a mapping")
    out = {"enabled": s.get("enabled", True), "keep": s.get("keep", 1), "seed": s.get("seed", 0),
           "robustness_seeds": s.get("robustness_seeds", [1, 2]), "budget_steps": s.get("budget_steps")}
    if not isinstance(out["enabled"], bool):
        raise ConfigError(p, "stage2.enabled", f"must be true or false, got {out['enabled']!r}")
    for key, low in (("keep", 1), ("seed", 0)):
        v = out[key]
        if not isinstance(v, int) or isinstance(v, bool) or v < low:
            raise ConfigError(p, f"stage2.{key}", f"must be an integer >= {low}, got {v!r}")
    seeds = out["robustness_seeds"]
    if not isinstance(seeds, list) or not all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in seeds):
        raise ConfigError(p, "stage2.robustness_seeds", f"must be a list of non-negative integers, got {seeds!r}")
    b = out["budget_steps"]
    if b is not None and (not isinstance(b, int) or isinstance(b, bool) or b < 1):
        raise ConfigError(p, "stage2.budget_steps", f"must be null or a positive integer, got {b!r}")
    return out
