"""The Design document: the one object that flows through HOT.

A small JSON document with a schema name and version. Search writes it,
evaluation adds the action and trajectory, refinement adds the shape, export
reads it, the designer node publishes it, the executor consumes it.

    {
      "schema": "hot.design", "version": 1, "task": "NAME",
      "structure": {"rotation_mode": "roll",
                    "links": [{"asset", "parent", "parent_face", "parent_dock",
                               "child_face", "child_dock", "facing", "starts_group"}, ...],
                    "groups": [{"label", "root", "leaves"}, ...]},
      "shape": null | {...},        # stage 2: cage offsets (hot_core.shape)
      "action": null | {...},       # stage 1: optimized knots (hot_core.optimize)
      "trajectory": null | {"t": [N], "position": [N][3], "quaternion": [N][4] (w, x, y, z)},
      "evaluation": null | {...},   # milestones, loss, success, valid, core_seconds, ...
      "provenance": {...}           # seed, evaluation index, space id, timings, ...
    }

Links are listed depth-first (construction order); body 0 is the handle and
link i is body i + 1. Geometry is never stored: `geometry()` derives it.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hot_core.geometry import Body, Group, ToolGeometry

SCHEMA = "hot.design"
VERSION = 1
_LINK_KEYS = ("asset", "parent", "parent_face", "parent_dock", "child_face", "child_dock", "facing")


@dataclass
class Design:
    task: str
    structure: dict
    shape: dict | None = None
    action: dict | None = None
    trajectory: dict | None = None
    evaluation: dict | None = None
    provenance: dict = field(default_factory=dict)

    # -- JSON ------------------------------------------------------------------------

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, "version": VERSION, "task": self.task, "structure": self.structure,
                "shape": self.shape, "action": self.action, "trajectory": self.trajectory,
                "evaluation": self.evaluation, "provenance": self.provenance}

    def to_json(self, path: str | Path | None = None, indent: int | None = 1) -> str:
        text = json.dumps(self.to_dict(), indent=indent, default=_jsonable)
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(text + "\n")
        return text

    @classmethod
    def from_dict(cls, raw: dict, where: str = "design") -> "Design":
        if not isinstance(raw, dict):
            raise ValueError(f"{where}: a Design must be a JSON object")
        if raw.get("schema") != SCHEMA:
            raise ValueError(f"{where}: schema: expected {SCHEMA!r}, got {raw.get('schema')!r}")
        if raw.get("version") != VERSION:
            raise ValueError(f"{where}: version: this HOT reads version {VERSION}, got {raw.get('version')!r}")
        for key in ("task", "structure"):
            if key not in raw:
                raise ValueError(f"{where}: {key}: missing")
        check_structure(raw["structure"], where)
        return cls(task=raw["task"], structure=raw["structure"], shape=raw.get("shape"),
                   action=raw.get("action"), trajectory=raw.get("trajectory"),
                   evaluation=raw.get("evaluation"), provenance=raw.get("provenance") or {})

    @classmethod
    def from_json(cls, path_or_text: str | Path) -> "Design":
        p = Path(path_or_text) if not str(path_or_text).lstrip().startswith("{") else None
        if p is not None:
            if not p.is_file():
                raise FileNotFoundError(f"no such Design file: {p}")
            text, where = p.read_text(), str(p)
        else:
            text, where = str(path_or_text), "design"
        try:
            raw = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{where}: not valid JSON: {exc}") from None
        return cls.from_dict(raw, where)

    # -- derived ---------------------------------------------------------------------

    def tool(self):
        """The tool every model of this Design is built from: its geometry, or with a stage-2
        shape the ToolShape over it (hot_core.cage; ShapeError for a malformed shape)."""
        from hot_core.cage import ToolShape
        geometry = self.geometry()
        return ToolShape.from_dict(geometry, self.shape) if self.shape else geometry

    def geometry(self) -> ToolGeometry:
        from hot_core.library import load_library
        return structure_geometry(self.structure, load_library())


def verification(doc: dict) -> tuple[bool, str]:
    """(verified, why not) of a Design dict: a success of stage 1 (or stage 2) that held when
    re-simulated at the certification step and that the arm executed in its task scene. What
    the executor acts on by default, and what a design run keeps and refines."""
    ev = (doc.get("evaluation") if isinstance(doc, dict) else None) or {}
    if not isinstance(ev, dict) or not ev.get("success"):
        return False, "not a success" + (f" ({ev.get('reason')})" if isinstance(ev, dict) and ev.get("reason") else "")
    if ev.get("certified") is not True:
        return False, "not certified (re-simulated at the certification step)"
    arm = ev.get("arm")
    if not isinstance(arm, dict) or arm.get("success") is not True:
        return False, "not verified by the arm in its task scene"
    return True, ""


def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    raise TypeError(f"not JSON-serializable: {type(x).__name__}")


def check_structure(s, where, key="structure"):
    """ValueError '<where>: <key>.<field>: ...' for a structure that is not even well-formed."""
    if not isinstance(s, dict):
        raise ValueError(f"{where}: {key}: must be an object")
    if s.get("unrealizable"):
        raise ValueError(f"{where}: {key}.unrealizable: {s['unrealizable']}")
    if s.get("rotation_mode") not in ("roll", "pitch", "yaw"):
        raise ValueError(f"{where}: {key}.rotation_mode: must be roll, pitch or yaw, got {s.get('rotation_mode')!r}")
    links = s.get("links")
    if not isinstance(links, list):
        raise ValueError(f"{where}: {key}.links: must be a list")
    for i, link in enumerate(links):
        if not isinstance(link, dict):
            raise ValueError(f"{where}: {key}.links[{i}]: must be an object")
        for k in _LINK_KEYS:
            if k not in link:
                raise ValueError(f"{where}: {key}.links[{i}].{k}: missing")
        if not (0 <= int(link["parent"]) <= i):
            raise ValueError(f"{where}: {key}.links[{i}].parent: must name an earlier body (0 = handle)")
    groups = s.get("groups")
    if not isinstance(groups, list):
        raise ValueError(f"{where}: {key}.groups: must be a list")
    for i, grp in enumerate(groups):
        for k in ("label", "root", "leaves"):
            if not isinstance(grp, dict) or k not in grp:
                raise ValueError(f"{where}: {key}.groups[{i}].{k}: missing")


def structure_geometry(structure: dict, lib) -> ToolGeometry:
    """Place every link exactly as the grammar does and return metres in the handle frame."""
    from hot_core.grammar import IDENTITY, ROT_MUL, ROTATIONS, _abs_half, _place, _rotate
    from hot_core.library import face_frame

    handle = lib.handle
    placed = [(handle, IDENTITY, (0, 0, 0))]
    attach = [None]
    for i, link in enumerate(structure["links"]):
        parent_asset, p_rot, p_centre = placed[int(link["parent"])]
        child = lib.assets.get(link["asset"])
        if child is None:
            raise ValueError(f"structure.links[{i}].asset: unknown asset {link['asset']!r}")
        pport = next((p for p in parent_asset.out_docks if p.face == link["parent_face"] and p.id == link["parent_dock"]), None)
        cport = next((p for p in child.in_docks if p.face == link["child_face"] and p.id == link["child_dock"]), None)
        if pport is None or cport is None:
            raise ValueError(f"structure.links[{i}]: no such dock pair on {parent_asset.name} -> {child.name}")
        rel_rot, rel_off = _place(parent_asset, pport, child, cport, int(link["facing"]))
        rot = ROT_MUL[p_rot][rel_rot]
        off = _rotate(p_rot, rel_off)
        placed.append((child, rot, tuple(p + o for p, o in zip(p_centre, off))))
        attach.append(_rotate(rot, face_frame(cport.face)[2]))
    n = len(placed)
    group_of = [None] * n
    for gi, grp in enumerate(structure["groups"]):
        stack = [int(grp["root"])]
        while stack:
            b = stack.pop()
            group_of[b] = gi
            stack.extend(j + 1 for j, l in enumerate(structure["links"]) if int(l["parent"]) == b)
    has_child = [False] * n
    for l in structure["links"]:
        has_child[int(l["parent"])] = True
    q = lib.quantum_m
    bodies = []
    for i, (asset, rot, centre) in enumerate(placed):
        bodies.append(Body(asset=asset.name, center=np.array(centre, float) * q,
                           half_extents=np.array(_abs_half(rot, asset.half), float) * q,
                           rotation=ROTATIONS[rot].astype(float), parent=-1 if i == 0 else int(structure["links"][i - 1]["parent"]),
                           group=group_of[i], is_leaf=not has_child[i],
                           attach_normal=None if attach[i] is None else np.array(attach[i], float)))
    groups = []
    for gi, grp in enumerate(structure["groups"]):
        leaves = tuple(int(x) for x in grp["leaves"])
        if len(leaves) == 1:
            # One leaf: the centre of the face opposite the one it hangs by.
            b = bodies[leaves[0]]
            n_out = -b.attach_normal
            marker = b.center + n_out * b.half_extents[int(np.argmax(np.abs(n_out)))]
        else:
            marker = np.mean([bodies[j].center for j in leaves], axis=0)
        groups.append(Group(label=str(grp["label"]), root=int(grp["root"]), leaves=leaves, marker=marker))
    return ToolGeometry(rotation_mode=structure["rotation_mode"], bodies=tuple(bodies), groups=tuple(groups),
                        handle_radius=(handle.radius or handle.half[0]) * q)
