"""Printable meshes and a stand-alone MJCF of a (deformed) tool.

STL and OBJ files are in MILLIMETRES, because slicers read them that way; the
model itself stays in metres. The solid is one boolean union (manifold3d) of
the handle (a cylinder) and the convex hull of every deformed primitive.

Parts in the grammar touch face to face. manifold3d fuses exactly coincident
faces, but a deformed child's face is only coplanar with its parent's to
rounding, which can leave a zero-thickness seam or two solids, so every attach
face is pushed `fuse_overlap_m` (1 um) into its parent before the union.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import trimesh
from manifold3d import Manifold, OpType

from hot_core.geometry import ToolGeometry
from hot_core.cage import ShapeError, ToolShape, face_corners
from hot_core.shape.config import ExportSettings, load_shape_settings


@dataclass(frozen=True)
class MeshReport:
    path: str | None
    unit: str
    volume: float                 # in the file's unit cubed
    reference_volume: float       # parts' volumes summed (they never overlap), same unit
    pad_volume: float             # material added under side-mounted parts, same unit
    watertight: bool
    winding_consistent: bool
    bodies: int
    triangles: int

    @property
    def volume_error(self) -> float:
        return abs(self.volume - self.reference_volume) / self.reference_volume

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        d["volume_error"] = self.volume_error
        return d


def as_shape(obj) -> ToolShape:
    """A ToolShape from a ToolShape, a ToolGeometry, or a Design (geometry() + shape field)."""
    if isinstance(obj, ToolShape):
        return obj
    if isinstance(obj, ToolGeometry):
        return ToolShape(obj)
    if hasattr(obj, "geometry") and callable(obj.geometry):
        return ToolShape.from_dict(obj.geometry(), getattr(obj, "shape", None))
    raise ShapeError(f"cannot export a {type(obj).__name__}: need a Design, ToolGeometry or ToolShape")


def _handle_solid(shape: ToolShape, segments: int) -> Manifold:
    h = shape.geometry.bodies[0]
    r = float(shape.geometry.handle_radius)
    half_len = float(h.half_extents[1])
    cyl = Manifold.cylinder(2 * half_len, r, r, segments, True)
    # manifold's cylinder runs along Z; the handle runs along Y
    return cyl.rotate([90.0, 0.0, 0.0]).translate(list(map(float, h.center)))


def _fused_corners(shape: ToolShape, body: int, overlap: float) -> np.ndarray:
    c = shape.cage(body)
    pts = shape.corners(body)
    anchors = list(c.anchors)
    normal = np.zeros(3)
    normal[c.attach_axis] = c.attach_sign
    if c.parent != 0:
        normal = shape.carry(body, shape.corners(c.parent)).rotation @ normal
    pts[anchors] += overlap * normal
    return pts


def _side_pad(shape: ToolShape, body: int) -> Manifold | None:
    """Fill between the cylinder and the flat face of a part hung on the handle's side."""
    c = shape.cage(body)
    if c.parent != 0 or c.attach_axis == 1:
        return None
    h = shape.geometry.bodies[0]
    hlo, hhi = h.lo, h.hi
    flo, fhi = c.rest.min(axis=0), c.rest.max(axis=0)
    lo, hi = np.maximum(flo, hlo), np.minimum(fhi, hhi)
    face = c.rest[face_corners(c.attach_axis, c.attach_sign).ravel()][0, c.attach_axis]
    a = c.attach_axis
    lo[a], hi[a] = sorted((float(h.center[a]), float(face)))
    if np.any(hi - lo <= 0):
        return None
    return Manifold.cube(list(map(float, hi - lo)), False).translate(list(map(float, lo)))


def tool_solid(obj, settings: ExportSettings | None = None) -> tuple[Manifold, float]:
    """The whole tool as one manifold solid in metres, and the pad volume it includes (m^3)."""
    shape = as_shape(obj)
    s = settings or load_shape_settings().export
    parts = [_handle_solid(shape, s.handle_segments)]
    pads = []
    for c in shape.cages:
        parts.append(Manifold.hull_points(_fused_corners(shape, c.body, s.fuse_overlap_m)))
        if s.handle_side_pad:
            pad = _side_pad(shape, c.body)
            if pad is not None:
                pads.append(pad)
    base = Manifold.batch_boolean(parts, OpType.Add)
    solid = Manifold.batch_boolean([base] + pads, OpType.Add) if pads else base
    if solid.is_empty():
        raise ShapeError(f"the union of the tool's parts is empty ({solid.status()})")
    pieces = len(solid.decompose())
    if pieces != 1:
        raise ShapeError(f"the tool's parts form {pieces} separate solids, not one; a part is disconnected")
    return solid, solid.volume() - base.volume()


def reference_volume(obj) -> float:
    """Exact volume of the union of the tool's parts (m^3): they touch but never overlap."""
    shape = as_shape(obj)
    h = shape.geometry.bodies[0]
    handle = np.pi * float(shape.geometry.handle_radius) ** 2 * 2 * float(h.half_extents[1])
    return handle + sum(shape.volumes().values())


def tool_trimesh(obj, settings: ExportSettings | None = None) -> tuple[trimesh.Trimesh, float]:
    """The printable mesh in millimetres (trimesh), and the pad volume in mm^3."""
    s = settings or load_shape_settings().export
    solid, pad = tool_solid(obj, s)
    mesh = solid.to_mesh()
    k = s.mesh_unit_scale
    tm = trimesh.Trimesh(np.asarray(mesh.vert_properties[:, :3], dtype=float) * k,
                         np.asarray(mesh.tri_verts, dtype=np.int64), process=True)
    if tm.volume < 0:
        tm.invert()
    return tm, pad * k ** 3


def _report(obj, tm: trimesh.Trimesh, pad: float, path, s: ExportSettings) -> MeshReport:
    return MeshReport(
        path=None if path is None else str(path), unit="mm" if s.mesh_unit_scale == 1000.0 else f"x{s.mesh_unit_scale} m",
        volume=float(tm.volume), reference_volume=reference_volume(obj) * s.mesh_unit_scale ** 3,
        pad_volume=float(pad), watertight=bool(tm.is_watertight),
        winding_consistent=bool(tm.is_winding_consistent), bodies=int(tm.body_count), triangles=len(tm.faces))


def _export(obj, path, file_type, settings):
    s = settings or load_shape_settings().export
    shape = as_shape(obj)
    tm, pad = tool_trimesh(shape, s)
    rep = _report(shape, tm, pad, path, s)
    if not (rep.watertight and rep.winding_consistent and rep.bodies == 1 and rep.volume > 0):
        raise ShapeError(f"refusing to write {path}: mesh is not one closed solid ({rep.as_dict()})")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    tm.export(str(path), file_type=file_type)
    return rep


def export_stl(geometry_or_design, path, settings: ExportSettings | None = None) -> MeshReport:
    """Write the tool as one watertight binary STL in millimetres; returns what was measured."""
    return _export(geometry_or_design, path, "stl", settings)


def export_obj(geometry_or_design, path, settings: ExportSettings | None = None) -> MeshReport:
    """Write the tool as one watertight OBJ in millimetres."""
    return _export(geometry_or_design, path, "obj", settings)


def primitive_meshes(obj) -> list[dict]:
    """Per head primitive: name, body index, convex vertices/faces (metres, handle frame).

    This is what a MuJoCo scene needs for a mesh geom of each deformed part.
    """
    shape = as_shape(obj)
    out = []
    for c in shape.cages:
        v, f = shape.hull(c.body)
        out.append({"name": f"part{c.body}", "body": c.body,
                    "asset": shape.geometry.bodies[c.body].asset, "vertices": v, "faces": f,
                    "volume": shape.volume(c.body)})
    return out


def _fmt(values) -> str:
    return " ".join(f"{float(x):.9g}" for x in np.ravel(values))


def tool_mjcf(obj, name: str = "hot_tool", density: float | None = None, free_joint: bool = False) -> str:
    """A stand-alone MJCF of the tool: one body, handle cylinder plus a mesh geom per part.

    Metres, handle frame; every geom gets the printed material's density, so
    masses follow the deformed volumes. Function markers become sites.
    """
    shape = as_shape(obj)
    if density is None:
        from hot_core.library import load_library
        density = load_library().density
    h = shape.geometry.bodies[0]
    half_len = float(h.half_extents[1])
    cy = np.asarray(h.center, float)
    meshes = primitive_meshes(shape)
    assets = "\n".join(
        f'    <mesh name="{m["name"]}" vertex="{_fmt(m["vertices"])}" face="{_fmt(m["faces"].astype(int))}"/>'
        for m in meshes)
    geoms = [f'      <geom name="{name}_handle" type="cylinder" size="{shape.geometry.handle_radius:.9g}" '
             f'fromto="{_fmt(cy - [0, half_len, 0])} {_fmt(cy + [0, half_len, 0])}" density="{density:.9g}"/>']
    geoms += [f'      <geom name="{name}_{m["name"]}" type="mesh" mesh="{m["name"]}" density="{density:.9g}"/>'
              for m in meshes]
    sites = [f'      <site name={quoteattr(name + "_marker_" + g.label)} pos="{_fmt(shape.marker(g.label))}" size="0.001"/>'
             for g in shape.geometry.groups]
    joint = ["      <freejoint/>"] if free_joint else []
    return "\n".join([
        f'<mujoco model={quoteattr(name)}>',
        "  <asset>", assets, "  </asset>",
        "  <worldbody>",
        f'    <body name={quoteattr(name)}>',
        *joint, *geoms, *sites,
        "    </body>",
        "  </worldbody>",
        "</mujoco>", ""])


def export_mjcf(geometry_or_design, path, **kw) -> str:
    """Write tool_mjcf(...) to path after checking that MuJoCo compiles it."""
    import mujoco
    xml = tool_mjcf(geometry_or_design, **kw)
    try:
        mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ShapeError(f"MuJoCo rejects the tool's MJCF: {exc}") from None
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(xml)
    return xml
