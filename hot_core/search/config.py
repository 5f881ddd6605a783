"""Loads config/search.yaml, config/oracles.yaml and the rollout section of a task's grammar."""
from __future__ import annotations

from pathlib import Path

import yaml

from hot_core import config_dir, task_yaml_path
from hot_core.errors import ConfigError
from hot_core.grammar import load_task_yaml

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
    return load_task_yaml(task)[1]


def rollout_config(task: str | None) -> dict:
    """The task's grammar.rollout mapping ({} when the task names none)."""
    if not task:
        return {}
    ro = (task_config(task).get("grammar") or {}).get("rollout") or {}
    if not isinstance(ro, dict):
        raise ConfigError(task_yaml_path(task), "grammar.rollout", "must be a mapping")
    return ro


def stages_for(task: str | None, cfg: dict | None = None) -> int:
    """BASS stages of a task: the number of milestones in its YAML (a success reaches all).
    Without a task (toy and synthetic spaces): search.yaml's default_stages."""
    if not task:
        return int((cfg if cfg is not None else search_config()).get("default_stages", 3))
    milestones = task_config(task).get("milestones")
    if not isinstance(milestones, list) or not milestones:
        raise ConfigError(task_yaml_path(task), "milestones",
                          "missing or empty: the search's stage count is the task's milestone count")
    return len(milestones)


def bins_for(task: str | None, cfg: dict):
    return (cfg.get("bins_per_stage") or {}).get(task)

