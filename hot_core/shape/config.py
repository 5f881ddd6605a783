"""Stage-2 settings from config/shape.yaml, checked once so that a typo names its key."""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError


@dataclass(frozen=True)
class ValiditySettings:
    max_normalized_displacement: float
    planarity_tolerance: float
    min_edge: float
    min_face_area: float
    min_volume_ratio: float
    min_jacobian_ratio: float
    penetration_margin_m: float
    min_contact_ratio: float
    planarity_sweeps: int


@dataclass(frozen=True)
class RefineSettings:
    epsilon: float
    initial_step: float
    grow: float
    shrink: float
    max_step: float
    min_step: float
    max_rollouts: int
    try_opposite: bool


@dataclass(frozen=True)
class ExportSettings:
    handle_segments: int
    fuse_overlap_m: float
    handle_side_pad: bool
    mesh_unit_scale: float


@dataclass(frozen=True)
class ShapeSettings:
    path: str
    validity: ValiditySettings
    refine: RefineSettings
    export: ExportSettings


def _section(raw, name, cls, path):
    sec = raw.get(name)
    if not isinstance(sec, dict):
        raise ConfigError(path, name, "missing section")
    values = {}
    for fname, ftype in cls.__annotations__.items():
        if fname not in sec:
            raise ConfigError(path, f"{name}.{fname}", "missing")
        v = sec[fname]
        want = {"float": float, "int": int, "bool": bool}[ftype]
        if want is bool:
            if not isinstance(v, bool):
                raise ConfigError(path, f"{name}.{fname}", f"must be true or false, got {v!r}")
        elif want is int:
            if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
                raise ConfigError(path, f"{name}.{fname}", f"must be a positive integer, got {v!r}")
        else:
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0:
                raise ConfigError(path, f"{name}.{fname}", f"must be a non-negative number, got {v!r}")
            v = float(v)
        values[fname] = v
    unknown = set(sec) - set(values)
    if unknown:
        raise ConfigError(path, f"{name}.{sorted(unknown)[0]}", "unknown key")
    return cls(**values)


def load_shape_settings(path: str | Path | None = None) -> ShapeSettings:
    return _load(str(path or (config_dir() / "shape.yaml")))


@lru_cache(maxsize=8)
def _load(path: str) -> ShapeSettings:
    with open(path) as fh:
        raw = yaml.safe_load(fh)
    if not isinstance(raw, dict):
        raise ConfigError(path, "(top)", "must be a mapping")
    if raw.get("version") != 1:
        raise ConfigError(path, "version", f"expected 1, got {raw.get('version')!r}")
    s = ShapeSettings(
        path=path,
        validity=_section(raw, "validity", ValiditySettings, path),
        refine=_section(raw, "refine", RefineSettings, path),
        export=_section(raw, "export", ExportSettings, path),
    )
    r = s.refine
    if not 0 < r.shrink < 1 or r.grow < 1:
        raise ConfigError(path, "refine.grow/shrink", "need grow >= 1 and 0 < shrink < 1")
    if not 0 < r.min_step <= r.initial_step <= r.max_step:
        raise ConfigError(path, "refine.initial_step", "need 0 < min_step <= initial_step <= max_step")
    if s.export.handle_segments < 8:
        raise ConfigError(path, "export.handle_segments", "need at least 8 sides")
    return s
