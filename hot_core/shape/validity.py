"""Filters a proposed shape must pass before anything is simulated.

`check_shape` returns the list of reasons a shape is invalid (empty = valid),
each a `Violation(kind, body, detail)` with kind one of: 'displacement',
'planarity', 'anchor', 'inverted', 'degenerate', 'self_penetration',
'scene_penetration', 'disconnected'.

Penetration uses the separating-axis theorem on convex parts (the hull of
each deformed primitive; the handle as its bounding box, as the grammar's
overlap test treats it). Two parts penetrate when they overlap by more than
the margin along every candidate axis, so parts that merely touch pass.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

from hot_core.cage import (EDGES, SIGNS, cross, ShapeError, ToolShape, convex_mesh, face_corners,
                                 mesh_volume, trilinear_jacobians)
from hot_core.shape.config import ValiditySettings, load_shape_settings


@dataclass(frozen=True)
class Violation:
    kind: str
    body: int | None
    detail: str

    def __str__(self) -> str:
        where = "" if self.body is None else f"body {self.body}: "
        return f"{self.kind}: {where}{self.detail}"


@dataclass(frozen=True)
class SceneBox:
    """An obstacle box: centre, half-extents and rotation (box -> frame) in metres."""
    center: np.ndarray
    half_extents: np.ndarray
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def corners(self) -> np.ndarray:
        return np.asarray(self.center, float) + (SIGNS * np.asarray(self.half_extents, float)) @ np.asarray(self.rotation, float).T


@dataclass(frozen=True)
class ConvexPart:
    vertices: np.ndarray
    normals: np.ndarray   # candidate face axes (unit)
    edges: np.ndarray     # edge directions (unit)

    def transformed(self, rotation: np.ndarray, translation: np.ndarray) -> "ConvexPart":
        return ConvexPart(self.vertices @ rotation.T + translation, self.normals @ rotation.T, self.edges @ rotation.T)


def _unique_dirs(d: np.ndarray) -> np.ndarray:
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    same = np.abs(d @ d.T) > 1 - 1e-9     # parallel or antiparallel: one SAT axis
    taken = np.zeros(len(d), dtype=bool)
    keep = []
    for i in range(len(d)):
        if not taken[i]:
            keep.append(i)
            taken |= same[i]
    return d[keep]


def hull_part(points: np.ndarray) -> ConvexPart:
    v, f = convex_mesh(points)
    n = cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    e = np.concatenate([v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 1]], v[f[:, 0]] - v[f[:, 2]]])
    return ConvexPart(v, _unique_dirs(n), _unique_dirs(e))


def box_part(corners: np.ndarray, rotation: np.ndarray = np.eye(3)) -> ConvexPart:
    r = np.asarray(rotation, float)
    return ConvexPart(np.asarray(corners, float), r.T.copy(), r.T.copy())


def sat_overlap(a: ConvexPart, b: ConvexPart) -> float:
    """Smallest overlap of the two projections over all candidate axes (< 0: separated)."""
    cr = cross(a.edges[:, None, :], b.edges[None, :, :]).reshape(-1, 3)
    norms = np.linalg.norm(cr, axis=1)
    axes = np.concatenate([a.normals, b.normals, cr[norms > 1e-9] / norms[norms > 1e-9, None]])
    pa, pb = a.vertices @ axes.T, b.vertices @ axes.T
    overlap = np.minimum(pa.max(axis=0) - pb.min(axis=0), pb.max(axis=0) - pa.min(axis=0))
    return float(overlap.min())


def tool_parts(shape: ToolShape) -> dict[int, ConvexPart]:
    """Convex parts of the tool by body index (the handle as its bounding box)."""
    h = shape.geometry.bodies[0]
    parts = {0: box_part(np.asarray(h.center, float) + SIGNS * np.asarray(h.half_extents, float))}
    for c in shape.cages:
        parts[c.body] = hull_part(shape.corners(c.body))
    return parts


def _polygon_clip(subject: np.ndarray, clip: np.ndarray) -> np.ndarray:
    """Sutherland-Hodgman: intersection of a polygon with a convex CCW polygon (2-D)."""
    out = subject
    for i in range(len(clip)):
        a, b = clip[i], clip[(i + 1) % len(clip)]
        edge = b - a
        if len(out) == 0:
            break
        inp, out = out, []
        for j in range(len(inp)):
            p, q = inp[j], inp[(j + 1) % len(inp)]
            sp = edge[0] * (p[1] - a[1]) - edge[1] * (p[0] - a[0])
            sq = edge[0] * (q[1] - a[1]) - edge[1] * (q[0] - a[0])
            if sp >= 0:
                out.append(p)
            if (sp >= 0) != (sq >= 0):
                t = sp / (sp - sq)
                out.append(p + t * (q - p))
        out = np.array(out)
    return np.asarray(out)


def _area(poly: np.ndarray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _ccw_quad(pts3: np.ndarray, origin, e1, e2) -> np.ndarray:
    # face_corners' 2x2 grid in cyclic order
    ring = pts3[[0, 2, 3, 1]] if pts3.shape[0] == 4 else pts3
    q = np.stack([(ring - origin) @ e1, (ring - origin) @ e2], axis=1)
    return q if _area(q) > 0 else q[::-1]


def contact_area(shape: ToolShape, body: int, rest: bool = False) -> float:
    """Area shared by a child's attach face and its parent's face (in the common plane)."""
    c = shape.cage(body)
    if c.parent == 0:
        raise ShapeError("contact with the rigid handle does not change with the shape")
    src = shape.zero() if rest else shape
    parent_pts = src.corners(c.parent)
    child_pts = src.corners(body)
    carry = src.carry(body, parent_pts)
    e1, e2, _ = (carry.rotation @ np.eye(3)[[a for a in range(3) if a != c.attach_axis] + [c.attach_axis]].T).T
    face = face_corners(c.attach_axis, -c.attach_sign).ravel()
    own = face_corners(c.attach_axis, c.attach_sign).ravel()
    pq = _ccw_quad(parent_pts[face], carry.origin, e1, e2)
    cq = _ccw_quad(child_pts[own], carry.origin, e1, e2)
    if not _convex(pq) or not _convex(cq):
        return 0.0
    return abs(_area(_polygon_clip(cq, pq)))


def _convex(q: np.ndarray) -> bool:
    d = np.roll(q, -1, axis=0) - q
    z = d[:, 0] * np.roll(d, -1, axis=0)[:, 1] - d[:, 1] * np.roll(d, -1, axis=0)[:, 0]
    return bool(np.all(z > 0))


def rest_contacts(geometry, tol: float = 1e-9) -> set:
    """Pairs of body indices whose undeformed boxes touch (share a face, an edge or a corner)."""
    bodies = geometry.bodies
    out = set()
    for i in range(1, len(bodies)):
        for j in range(i + 1, len(bodies)):
            a, b = bodies[i], bodies[j]
            if np.all(a.lo <= b.hi + tol) and np.all(b.lo <= a.hi + tol):
                out |= {(i, j), (j, i)}
    return out


def check_shape(shape: ToolShape, scene_boxes: Sequence[SceneBox] = (),
                poses: Iterable[tuple[np.ndarray, np.ndarray]] | None = None,
                settings: ValiditySettings | None = None, first_only: bool = False) -> list[Violation]:
    """Every reason the shape may not be simulated; an empty list means valid.

    scene_boxes are in the handle frame when `poses` is None; otherwise they are
    in the world and each pose (R, p) maps the handle frame to the world (for
    example the knots of the trajectory), and the tool is tested at every pose.
    """
    s = settings or load_shape_settings().validity
    bad: list[Violation] = []

    def add(kind, body, detail):
        bad.append(Violation(kind, body, detail))
        return first_only

    for c in shape.cages:
        d = float(shape.normalized_displacements(c.body).max())
        if d > s.max_normalized_displacement + 1e-12:
            if add("displacement", c.body, f"corner moves {d:.4f} of its reference length (max {s.max_normalized_displacement})"):
                return bad
    if shape.anchor_error() > 0:
        if add("anchor", None, f"an anchor corner has an own offset of {shape.anchor_error():.3g} m"):
            return bad
    if shape.planarity_error() > s.planarity_tolerance:
        if add("planarity", None, f"a connected face is {shape.planarity_error():.3g} (normalized) out of plane"):
            return bad
    geometric_ok = True
    for c in shape.cages:
        p = shape.corners(c.body)
        L = c.ref_length
        jr = trilinear_jacobians(p) / np.prod(c.rest.max(axis=0) - c.rest.min(axis=0))
        if jr.min() <= s.min_jacobian_ratio:
            geometric_ok = False
            if add("inverted", c.body, f"trilinear Jacobian ratio {jr.min():.3g} <= {s.min_jacobian_ratio}"):
                return bad
            continue
        edge = min(np.linalg.norm(p[i] - p[j]) for i, j in EDGES) / L
        area = min(0.5 * np.linalg.norm(cross(q[1, 1] - q[0, 0], q[0, 1] - q[1, 0]))
                   for q in (p[face_corners(a, sg)] for a in range(3) for sg in (-1, 1))) / L ** 2
        try:
            hv, hf = convex_mesh(p)
            vol_ratio = mesh_volume(hv, hf) / c.rest_volume
            on_hull = len(hv) == 8
        except ShapeError:
            vol_ratio, on_hull = 0.0, False
        if edge <= s.min_edge or area <= s.min_face_area or vol_ratio <= s.min_volume_ratio or not on_hull:
            geometric_ok = False
            why = (f"edge {edge:.3g}, face area {area:.3g} (normalized), volume ratio {vol_ratio:.3g}"
                   + ("" if on_hull else ", a corner fell inside the hull"))
            if add("degenerate", c.body, why):
                return bad
    if not geometric_ok:
        return bad
    for c in shape.cages:
        if c.parent == 0:
            continue
        a0 = contact_area(shape, c.body, rest=True)
        a1 = contact_area(shape, c.body)
        if a0 <= 0 or a1 < s.min_contact_ratio * a0:
            if add("disconnected", c.body, f"contact with body {c.parent} is {a1 / max(a0, 1e-300):.2%} of its rest area"):
                return bad
    parts = tool_parts(shape)
    adjacent = {(c.body, c.parent) for c in shape.cages} | {(c.parent, c.body) for c in shape.cages}
    # Parts that touch at rest (e.g. a scoop's walls, butt-joined to the floor and to each other)
    # are one welded solid in the printed union; a deformation that presses them together only
    # adds fused material, so only parts that were apart at rest are tested for penetration.
    adjacent |= rest_contacts(shape.geometry)
    ids = sorted(parts)
    for x in range(len(ids)):
        for y in range(x + 1, len(ids)):
            i, j = ids[x], ids[y]
            if (i, j) in adjacent:
                continue
            ov = sat_overlap(parts[i], parts[j])
            if ov > s.penetration_margin_m:
                if add("self_penetration", j, f"overlaps body {i} by {ov * 1e3:.3f} mm"):
                    return bad
    boxes = [box_part(b.corners(), b.rotation) for b in scene_boxes]
    if boxes:
        pose_list = list(poses) if poses is not None else [(np.eye(3), np.zeros(3))]
        for pose_i, (rot, pos) in enumerate(pose_list):
            rot, pos = np.asarray(rot, float), np.asarray(pos, float)
            for body, part in parts.items():
                moved = part.transformed(rot, pos)
                for k, box in enumerate(boxes):
                    ov = sat_overlap(moved, box)
                    if ov > s.penetration_margin_m:
                        if add("scene_penetration", body, f"overlaps scene box {k} by {ov * 1e3:.3f} mm at pose {pose_i}"):
                            return bad
    return bad


def is_valid(shape: ToolShape, scene_boxes: Sequence[SceneBox] = (), poses=None,
             settings: ValiditySettings | None = None) -> bool:
    return not check_shape(shape, scene_boxes, poses, settings, first_only=True)
