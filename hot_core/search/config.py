"""Loads config/search.yaml and config/oracles.yaml, and reads what a task says about its search."""
from __future__ import annotations

from pathlib import Path

import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError

_CACHE: dict[str, dict] = {}


def _load(path: Path, what: str, sections) -> dict:
    """A YAML mapping, read once per path, whose `sections` must be mappings."""
    key = str(path)
    if key not in _CACHE:
        if not path.is_file():
            raise FileNotFoundError(f"{what} config not found: {path}")
        with open(path) as f:
            data = yaml.safe_load(f) or {}
        for k in sections:
            if not isinstance(data.get(k), dict):
                raise ConfigError(path, k, "missing or not a mapping")
        _CACHE[key] = data
    return _CACHE[key]


def search_config(path: str | Path | None = None) -> dict:
    """config/search.yaml (or `path`)."""
    return _load(Path(path) if path else config_dir() / "search.yaml", "search",
                 ("prior", "pending", "pooled", "uct", "bench", "oracle"))


def oracle_config(path: str | Path | None = None) -> dict:
    """config/oracles.yaml: the geometric oracles' noise."""
    return _load(Path(path) if path else config_dir() / "oracles.yaml", "oracle", ("noise",))


def rollout_config(task) -> dict:
    """The task's grammar.rollout mapping ({} without a task or where it names none).
    task: a loaded hot_core.tasks.Task or None."""
    if task is None:
        return {}
    return dict(task.cfg["grammar"].get("rollout") or {})


def stages_for(task, cfg: dict | None = None) -> int:
    """BASS stages of a task: the number of its milestones (a success reaches all). Without
    a task (toy and synthetic spaces): search.yaml's default_stages."""
    if task is None:
        return int((cfg if cfg is not None else search_config()).get("default_stages", 3))
    return len(task.milestones)


def bins_for(task):
    """The task's fixed progress bins per stage (its YAML's search.bins_per_stage), or None."""
    return None if task is None else (task.cfg.get("search") or {}).get("bins_per_stage")
