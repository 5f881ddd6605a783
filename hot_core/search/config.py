"""Loads config/search.yaml, config/oracles.yaml and the rollout section of a task's grammar."""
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
    """config/oracles.yaml: the geometric oracles' task features and noise."""
    return _load(Path(path) if path else config_dir() / "oracles.yaml", "oracle", ("noise", "tasks"))


def task_config(task: str) -> dict:
    p = config_dir() / "tasks" / f"{task}.yaml"
    if not p.is_file():
        raise FileNotFoundError(f"unknown task {task!r}: no {p.name} in config/tasks")
    with open(p) as f:
        return yaml.safe_load(f) or {}


def rollout_config(task: str | None) -> dict:
    """The task's grammar.rollout mapping ({} when the task names none)."""
    if not task:
        return {}
    ro = (task_config(task).get("grammar") or {}).get("rollout") or {}
    if not isinstance(ro, dict):
        raise ConfigError(f"config/tasks/{task}.yaml", "grammar.rollout", "must be a mapping")
    return ro


def stages_for(task: str | None, cfg: dict) -> int:
    return int((cfg.get("stages") or {}).get(task, cfg.get("default_stages", 3)))


def bins_for(task: str | None, cfg: dict):
    return (cfg.get("bins_per_stage") or {}).get(task)

