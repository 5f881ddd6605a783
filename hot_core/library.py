"""The asset library (config/assets.yaml): the handle and the head primitives.

Geometry is kept in integer multiples of `length_quantum_m` (1 micrometre) so
that placements, overlap tests and canonical keys are exact integer arithmetic:
every size in the reference library is a multiple of 1e-4 reference units
(1 micrometre) and every rotation that arises is a signed permutation.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from hot_core import config_dir
from hot_core.errors import ConfigError

# Face ids of the reference convention: 0 +Z, 1 +X, 2 +Y, 3 -X, 4 -Z, 5 -Y.
FACE_AXIS = (2, 0, 1, 0, 2, 1)
FACE_SIGN = (1, 1, 1, -1, -1, -1)


@lru_cache(maxsize=None)
def face_normal(face: int) -> np.ndarray:
    n = np.zeros(3, dtype=np.int64)
    n[FACE_AXIS[face]] = FACE_SIGN[face]
    n.setflags(write=False)       # cached: shared by every caller
    return n


def face_tangent_axes(face: int) -> tuple[int, int]:
    """The face's two tangent axes in ascending order (dock anchors use these)."""
    return tuple(a for a in range(3) if a != FACE_AXIS[face])


@lru_cache(maxsize=None)
def face_frame(face: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(u, v, n) with u, v the ascending tangent axes, v flipped so that u x v = n."""
    n = face_normal(face)
    a, b = face_tangent_axes(face)
    u = np.zeros(3, dtype=np.int64)
    v = np.zeros(3, dtype=np.int64)
    u[a] = 1
    v[b] = 1
    if not np.array_equal(np.cross(u, v), n):
        v = -v
    for a in (u, v, n):
        a.setflags(write=False)   # cached: shared by every caller
    return u, v, n


@dataclass(frozen=True)
class Port:
    """A dock: where a child attaches (out-dock) or how a body attaches (in-dock)."""
    face: int
    id: int
    anchor: tuple[int, int, int]      # body-local, quantum units
    facings: tuple[int, ...]          # in-docks only: allowed in-plane rotations
    edge_profile: str | None          # panel edge ports: the profile that butt-joins
    seam: tuple[int, int, int] | None  # edge ports: local seam direction
    normal: tuple[int, int, int] | None  # edge ports: local panel normal (thin axis)


@dataclass(frozen=True)
class Asset:
    name: str
    role: str                         # 'root' or 'head'
    shape: str                        # 'cylinder' or 'box'
    half: tuple[int, int, int]        # half-extents, quantum units
    out_docks: tuple[Port, ...]
    in_docks: tuple[Port, ...]
    thin_axis: int | None
    radius: int | None

    @property
    def half_thickness(self) -> int:
        return self.half[self.thin_axis]


@dataclass(frozen=True)
class Library:
    path: str
    quantum_m: float
    density: float
    weld_tolerance_m: float           # touching within this is a weld; beyond it, overlap or a gap
    assets: dict[str, Asset]

    def meters(self, value) -> np.ndarray:
        return np.asarray(value, dtype=float) * self.quantum_m

    @property
    def handle(self) -> Asset:
        return next(a for a in self.assets.values() if a.role == "root")


def _need(mapping, key, where, path):
    if not isinstance(mapping, dict) or key not in mapping:
        raise ConfigError(path, f"{where}.{key}" if where else key, "missing")
    return mapping[key]


def _parse_port(raw, where, path, asset_half, quantum, thin_axis, is_in):
    if not isinstance(raw, dict):
        raise ConfigError(path, where, "a dock must be a mapping")
    face = _need(raw, "face", where, path)
    if face not in range(6):
        raise ConfigError(path, f"{where}.face", f"must be 0..5, got {face!r}")
    anchor = _need(raw, "anchor", where, path)
    if not (isinstance(anchor, list) and len(anchor) == 2):
        raise ConfigError(path, f"{where}.anchor", "must be two numbers (tangent offsets, metres)")
    axis = FACE_AXIS[face]
    local = [0, 0, 0]
    local[axis] = FACE_SIGN[face] * asset_half[axis]
    for t_axis, value in zip(face_tangent_axes(face), anchor):
        q = _quantize(value, quantum, path, f"{where}.anchor")
        if abs(q) > asset_half[t_axis]:
            raise ConfigError(path, f"{where}.anchor", "lies outside the face")
        local[t_axis] = q
    facings = tuple(raw.get("facings", ())) if is_in else ()
    if is_in and not facings:
        raise ConfigError(path, f"{where}.facings", "an in-dock needs at least one facing")
    if any(f not in range(4) for f in facings):
        raise ConfigError(path, f"{where}.facings", "facings are 0..3 (quarter turns)")
    edge = raw.get("edge")
    profile = seam = normal = None
    if edge is not None:
        profile = _need(edge, "profile", f"{where}.edge", path)
        t_axis = _need(edge, "tangent_axis", f"{where}.edge", path)
        if thin_axis is None:
            raise ConfigError(path, f"{where}.edge", "edge ports need the asset's thin_axis")
        if t_axis not in face_tangent_axes(face) or t_axis == thin_axis:
            raise ConfigError(path, f"{where}.edge.tangent_axis", "must be a tangent axis of the face other than the thin axis")
        nrm = np.zeros(3, dtype=np.int64)
        nrm[thin_axis] = 1
        s = np.zeros(3, dtype=np.int64)
        s[t_axis] = 1
        # The seam's sign is fixed so that (panel normal x seam) points out of the face.
        if np.dot(np.cross(nrm, s), face_normal(face)) < 0:
            s = -s
        seam, normal = tuple(int(x) for x in s), tuple(int(x) for x in nrm)
    return Port(face=face, id=int(_need(raw, "id", where, path)), anchor=tuple(local), facings=facings,
                edge_profile=profile, seam=seam, normal=normal)


def _quantize(value, quantum, path, key) -> int:
    try:
        q = float(value) / quantum
    except (TypeError, ValueError):
        raise ConfigError(path, key, f"not a number: {value!r}") from None
    if abs(q - round(q)) > 1e-6:
        raise ConfigError(path, key, f"{value} is not a multiple of the length quantum {quantum}")
    return int(round(q))


def load_library(path: str | Path | None = None) -> Library:
    path = Path(path) if path else config_dir() / "assets.yaml"
    return _load_library(str(path))


@lru_cache(maxsize=8)
def _load_library(path: str) -> Library:
    try:
        raw = yaml.safe_load(Path(path).read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(path, "(file)", f"invalid YAML: {exc}") from None
    if not isinstance(raw, dict):
        raise ConfigError(path, "(file)", "must be a mapping")
    quantum = float(_need(raw, "length_quantum_m", "", path))
    density = float(_need(raw, "material_density_kg_m3", "", path))
    weld_tol = _need(raw, "weld_tolerance_m", "", path)
    if not isinstance(weld_tol, (int, float)) or isinstance(weld_tol, bool) or not 0 < weld_tol < quantum:
        raise ConfigError(path, "weld_tolerance_m", f"must be a positive number below length_quantum_m, got {weld_tol!r}")
    patterns = raw.get("dock_patterns", {}) or {}
    assets_raw = _need(raw, "assets", "", path)
    if not isinstance(assets_raw, dict) or not assets_raw:
        raise ConfigError(path, "assets", "must be a non-empty mapping")
    assets = {}
    for name, a in assets_raw.items():
        where = f"assets.{name}"
        role = _need(a, "role", where, path)
        if role not in ("root", "head"):
            raise ConfigError(path, f"{where}.role", "must be 'root' or 'head'")
        half_raw = _need(a, "half_extents", where, path)
        if not (isinstance(half_raw, list) and len(half_raw) == 3):
            raise ConfigError(path, f"{where}.half_extents", "must be three numbers (metres)")
        half = tuple(_quantize(h, quantum, path, f"{where}.half_extents") for h in half_raw)
        if min(half) <= 0:
            raise ConfigError(path, f"{where}.half_extents", "must be positive")
        thin_axis = a.get("thin_axis")
        outs = []
        for i, d in enumerate(a.get("out_docks", []) or []):
            if isinstance(d, dict) and "pattern" in d:
                pat = patterns.get(d["pattern"])
                if pat is None:
                    raise ConfigError(path, f"{where}.out_docks[{i}].pattern", f"unknown dock pattern {d['pattern']!r}")
                for j, p in enumerate(pat):
                    outs.append(_parse_port({**p, "face": d.get("face")}, f"{where}.out_docks[{i}]/{j}", path, half, quantum, thin_axis, False))
            else:
                outs.append(_parse_port(d, f"{where}.out_docks[{i}]", path, half, quantum, thin_axis, False))
        ins = [_parse_port(d, f"{where}.in_docks[{i}]", path, half, quantum, thin_axis, True)
               for i, d in enumerate(a.get("in_docks", []) or [])]
        if role == "head" and not ins:
            raise ConfigError(path, f"{where}.in_docks", "a head primitive needs at least one in-dock")
        radius = a.get("radius")
        assets[name] = Asset(name=name, role=role, shape=a.get("shape", "box"), half=half,
                             out_docks=tuple(outs), in_docks=tuple(ins), thin_axis=thin_axis,
                             radius=_quantize(radius, quantum, path, f"{where}.radius") if radius is not None else None)
    if sum(a.role == "root" for a in assets.values()) != 1:
        raise ConfigError(path, "assets", "exactly one asset must have role: root")
    return Library(path=path, quantum_m=quantum, density=density, weld_tolerance_m=float(weld_tol), assets=assets)
