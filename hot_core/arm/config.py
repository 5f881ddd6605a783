"""config/arm.yaml -> ArmConfig, with datasheet units (deg, mm) converted to SI once."""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError

N_JOINTS = 7


@dataclass
class ArmConfig:
    path: str
    raw: dict
    mdh: np.ndarray            # (7, 3): a_{i-1} (m), alpha_{i-1} (rad), d_i (m)
    joint_names: list
    q_min: np.ndarray
    q_max: np.ndarray
    v_max: np.ndarray
    a_max: np.ndarray
    j_max: np.ndarray
    effort: np.ndarray
    armature: np.ndarray
    damping: np.ndarray
    link_mass: np.ndarray
    link_radius: np.ndarray
    kinematics: dict = field(default_factory=dict)
    links: dict = field(default_factory=dict)
    gripper: dict = field(default_factory=dict)
    tool_mount: dict = field(default_factory=dict)
    base_placement: dict = field(default_factory=dict)
    ik: dict = field(default_factory=dict)
    timing: dict = field(default_factory=dict)
    execution: dict = field(default_factory=dict)
    validation: dict = field(default_factory=dict)

    def with_overrides(self, overrides: dict | None) -> "ArmConfig":
        """A copy with sections updated key by key, e.g. {"timing": {"velocity_fraction": 0.5}}."""
        if not overrides:
            return self
        raw = copy.deepcopy(self.raw)
        for section, values in overrides.items():
            if section not in raw or not isinstance(values, dict):
                raise ConfigError(self.path, section, "unknown section or not a mapping in overrides")
            raw[section].update(values)
        return _parse(raw, self.path)


def _vec(raw: dict, section: str, key: str, path: str, scale: float = 1.0, n: int = N_JOINTS) -> np.ndarray:
    try:
        v = np.asarray(raw[section][key], dtype=float) * scale
    except KeyError as exc:
        raise ConfigError(path, f"{section}.{key}", "missing") from exc
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ConfigError(path, f"{section}.{key}", f"needs {n} finite numbers")
    return v


def _parse(raw: dict, path: str) -> ArmConfig:
    for section in ("kinematics", "joints", "links", "gripper", "tool_mount", "base_placement",
                    "ik", "timing", "execution", "validation"):
        if not isinstance(raw.get(section), dict):
            raise ConfigError(path, section, "missing section")
    mdh = np.asarray(raw["kinematics"].get("mdh_mm_deg"), dtype=float)
    if mdh.shape != (N_JOINTS, 3):
        raise ConfigError(path, "kinematics.mdh_mm_deg", "needs 7 rows of [a mm, alpha deg, d mm]")
    mdh = np.column_stack([mdh[:, 0] * 1e-3, np.radians(mdh[:, 1]), mdh[:, 2] * 1e-3])
    deg = np.pi / 180.0
    lim = _vec(raw, "joints", "position_limit_deg", path, deg)
    names = list(raw["joints"].get("names", []))
    if len(names) != N_JOINTS:
        raise ConfigError(path, "joints.names", "needs 7 names")
    cfg = ArmConfig(
        path=path, raw=raw, mdh=mdh, joint_names=names, q_min=-lim, q_max=lim,
        v_max=_vec(raw, "joints", "velocity_limit_deg_s", path, deg),
        a_max=_vec(raw, "joints", "acceleration_limit_rad_s2", path),
        j_max=_vec(raw, "joints", "jerk_limit_rad_s3", path),
        effort=_vec(raw, "joints", "effort_limit_n_m", path),
        armature=_vec(raw, "joints", "armature_kg_m2", path),
        damping=_vec(raw, "joints", "damping_n_m_s_rad", path),
        link_mass=_vec(raw, "links", "mass_kg", path),
        link_radius=_vec(raw, "links", "radius_m", path),
        kinematics=raw["kinematics"], links=raw["links"], gripper=raw["gripper"],
        tool_mount=raw["tool_mount"], base_placement=raw["base_placement"], ik=raw["ik"],
        timing=raw["timing"], execution=raw["execution"], validation=raw["validation"],
    )
    for name in ("v_max", "a_max", "j_max", "effort"):
        if np.any(getattr(cfg, name) <= 0):
            raise ConfigError(path, f"joints ({name})", "limits must be positive")
    return cfg


@lru_cache(maxsize=4)
def _load_cached(path: str) -> ArmConfig:
    with open(path) as fh:
        raw = yaml.safe_load(fh)
    if not isinstance(raw, dict):
        raise ConfigError(path, "(top)", "not a mapping")
    return _parse(raw, path)


def load_arm_config(path: str | Path | None = None) -> ArmConfig:
    """The arm configuration (config/arm.yaml unless `path` is given). Cached;
    treat the result as read-only and use with_overrides() for variations."""
    p = Path(path) if path is not None else config_dir() / "arm.yaml"
    if not p.is_file():
        raise FileNotFoundError(f"arm config not found: {p}")
    return _load_cached(str(p.resolve()))


def need(section: dict, key: str, cfg: ArmConfig, section_name: str):
    if key not in section:
        raise ConfigError(cfg.path, f"{section_name}.{key}", "missing")
    return section[key]
