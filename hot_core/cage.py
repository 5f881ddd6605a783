"""The solid tool: its head primitives as boxes, or deformed by stage 2's cages.

A tool is a ToolGeometry (the grammar's boxes) or a ToolShape (the same tool
with stage 2's corner offsets). `Design.tool()` gives the one a Design holds,
and every model of the tool (the task scene, the arm's, the exports) takes its
parts from `solids(tool)` and its markers from `markers(tool)`.

Cage deformation of a tool's head primitives (stage 2).

Every head primitive is a hexahedron with 8 corners (its cage). Corners are
indexed in lexicographic sign order, x most significant: corner k has sign
+ along x if k & 4, along y if k & 2, along z if k & 1.

The shape parameters are per-primitive corner *offsets*, metres, in the
handle frame, stored relative to the primitive's rest pose *as carried by its
parent*: a child whose parent deformed is first re-placed rigidly on the
parent's deformed face (transform T), then its own offsets apply:

    deformed corners = T(rest corners + offsets)

With an undeformed parent T is the identity, so offsets are plain handle-frame
displacements. The 4 anchor corners (the face a primitive hangs by) carry no
offset: they move only with the parent's face, and never for parts on the
rigid handle. Faces that carry a connection (the attach face, faces with
children, and the marker face of a group leaf) are kept planar by projecting
the offsets (`ToolShape.projected`).

The deformed primitive is the convex hull of its 8 corners; that is the body
the simulator collides (MuJoCo hulls every mesh geom anyway), the mass follows
and the printer receives.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from hot_core.geometry import ToolGeometry

SIGNS = np.array([[1 if k & 4 else -1, 1 if k & 2 else -1, 1 if k & 1 else -1] for k in range(8)], dtype=float)
# The 12 cage edges: corner pairs that differ along one axis.
EDGES = tuple((i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1)
SHAPE_VERSION = 1


class ShapeError(ValueError):
    """A shape document or geometry that the cage model cannot use."""


def cross(a, b):
    """np.cross for (..., 3) arrays without its axis bookkeeping, which dominates on tiny inputs."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def face_corners(axis: int, sign: int) -> np.ndarray:
    """The 4 corner indices of a face as a 2x2 grid [i][j] over the ascending tangent axes."""
    t1, t2 = [a for a in range(3) if a != axis]
    grid = np.zeros((2, 2), dtype=int)
    for k in range(8):
        if SIGNS[k, axis] == sign:
            grid[int(SIGNS[k, t1] > 0), int(SIGNS[k, t2] > 0)] = k
    return grid


def _bilinear(q: np.ndarray, u: float, v: float) -> np.ndarray:
    return (1 - u) * (1 - v) * q[0, 0] + u * (1 - v) * q[1, 0] + u * v * q[1, 1] + (1 - u) * v * q[0, 1]


def _face_points(corners: np.ndarray, axis: int, sign: int) -> np.ndarray:
    g = face_corners(axis, sign)
    return corners[g]  # (2, 2, 3)


def _quad_normal(q: np.ndarray) -> np.ndarray:
    # Cross of the diagonals: well defined for any planar quad, sign fixed by the caller.
    n = cross(q[1, 1] - q[0, 0], q[0, 1] - q[1, 0])
    return n / np.linalg.norm(n)


@dataclass(frozen=True)
class Cage:
    """Rest data of one head primitive."""
    body: int
    parent: int
    rest: np.ndarray            # (8, 3) handle frame, metres
    ref_length: float           # longest full side: the normalization length
    attach_axis: int
    attach_sign: int            # outward normal of the attach face = attach_sign * e_axis
    anchors: tuple[int, ...]    # the 4 corners of the attach face
    planar_faces: tuple[tuple[int, int], ...]  # (axis, sign) faces kept planar, attach face excluded

    @property
    def free(self) -> tuple[int, ...]:
        return tuple(k for k in range(8) if k not in self.anchors)

    @property
    def rest_volume(self) -> float:
        side = self.rest.max(axis=0) - self.rest.min(axis=0)
        return float(np.prod(side))


def attach_face(geometry: ToolGeometry, body: int, tol: float = 1e-9) -> tuple[int, int]:
    """(axis, sign) of the face by which a head primitive hangs on its parent.

    Found from where the two boxes touch (the parent as its bounding box) rather
    than from attach_normal, which callers have filled with either orientation.
    """
    b = geometry.bodies[body]
    p = geometry.bodies[b.parent]
    blo, bhi, plo, phi = b.lo, b.hi, p.lo, p.hi
    best, best_area = None, 0.0
    for a in range(3):
        t = [x for x in range(3) if x != a]
        area = float(np.prod(np.clip(np.minimum(bhi[t], phi[t]) - np.maximum(blo[t], plo[t]), 0, None)))
        if area <= 0:
            continue
        for sign, gap in ((-1, blo[a] - phi[a]), (1, plo[a] - bhi[a])):
            if abs(gap) <= tol and area > best_area:
                best, best_area = (a, sign), area
    if best is None:
        raise ShapeError(f"body {body} ({b.asset}) does not touch its parent body {b.parent} face to face")
    return best


def build_cages(geometry: ToolGeometry) -> tuple[Cage, ...]:
    """One Cage per head primitive, in the order of geometry.heads."""
    bodies = geometry.bodies
    if not bodies or bodies[0].parent != -1:
        raise ShapeError("bodies[0] must be the handle (parent -1)")
    children: dict[int, list[int]] = {}
    for i, b in enumerate(bodies[1:], start=1):
        if not 0 <= b.parent < len(bodies) or b.parent == i:
            raise ShapeError(f"body {i}: parent index {b.parent} is not another body")
        children.setdefault(b.parent, []).append(i)
    _topological(geometry)  # rejects cycles early
    leaves_in_groups = {leaf for g in geometry.groups for leaf in g.leaves}
    faces = {}
    for i, b in enumerate(bodies[1:], start=1):
        half = np.asarray(b.half_extents, dtype=float)
        if half.shape != (3,) or np.any(half <= 0):
            raise ShapeError(f"body {i}: half_extents must be three positive numbers")
        faces[i] = attach_face(geometry, i)
    cages = []
    for i, b in enumerate(bodies[1:], start=1):
        half = np.asarray(b.half_extents, dtype=float)
        axis, sign = faces[i]
        rest = np.asarray(b.center, dtype=float) + SIGNS * half
        planar = {(faces[c][0], -faces[c][1]) for c in children.get(i, [])}
        if i in leaves_in_groups:
            planar.add((axis, -sign))  # the marker sits on the face opposite the attach face
        planar.discard((axis, sign))
        cages.append(Cage(
            body=i, parent=b.parent, rest=rest, ref_length=float(2 * half.max()),
            attach_axis=axis, attach_sign=sign,
            anchors=tuple(int(k) for k in face_corners(axis, sign).ravel()),
            planar_faces=tuple(sorted(planar)),
        ))
    return tuple(cages)


def _topological(geometry: ToolGeometry) -> list[int]:
    order, state = [], {}

    def visit(i, path):
        if state.get(i) == 2:
            return
        if state.get(i) == 1:
            raise ShapeError(f"parent cycle through body {i}")
        state[i] = 1
        p = geometry.bodies[i].parent
        if p >= 0:
            visit(p, path)
        state[i] = 2
        order.append(i)

    for i in range(len(geometry.bodies)):
        visit(i, ())
    return order


def _fit_plane(fixed: np.ndarray, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A plane through every fixed point that is closest to the moving points."""
    if len(fixed) >= 3:
        c = fixed.mean(axis=0)
        n = np.linalg.svd(fixed - c)[2][-1]
    elif len(fixed) == 2:
        c = fixed[0]
        e = fixed[1] - fixed[0]
        e /= np.linalg.norm(e)
        # the plane must contain the fixed edge, so only its tilt about e is free
        a = cross(e, [1.0, 0, 0] if abs(e[0]) < 0.9 else [0, 1.0, 0])
        a /= np.linalg.norm(a)
        b = cross(e, a)
        w = (moving - c) @ np.stack([a, b], axis=1)
        d = np.linalg.svd(w)[2][0] if np.linalg.norm(w) > 0 else np.array([1.0, 0.0])
        n = -d[1] * a + d[0] * b
    elif len(fixed) == 1:
        c = fixed[0]
        n = np.linalg.svd(moving - c)[2][-1]
    else:
        c = moving.mean(axis=0)
        n = np.linalg.svd(moving - c)[2][-1]
    return c, n / np.linalg.norm(n)


def planarity_residual(points: np.ndarray) -> float:
    """Largest distance of one of 4 points from the plane of the other three (metres)."""
    worst = 0.0
    for k in range(4):
        others = np.delete(points, k, axis=0)
        n = cross(others[1] - others[0], others[2] - others[0])
        nn = np.linalg.norm(n)
        if nn < 1e-300:
            return float("inf")
        worst = max(worst, abs(float((points[k] - others[0]) @ n)) / nn)
    return worst


class ToolShape:
    """A ToolGeometry plus cage offsets: the deformed tool.

    Immutable by convention: `with_offsets`, `projected` and `scaled` return new
    shapes. `offsets` maps a head body index to an (8, 3) array in metres.
    """

    def __init__(self, geometry: ToolGeometry, offsets: dict[int, np.ndarray] | None = None,
                 cages: tuple[Cage, ...] | None = None):
        self.geometry = geometry
        self.cages = cages if cages is not None else build_cages(geometry)
        self._by_body = {c.body: c for c in self.cages}
        offs = {}
        for body, value in (offsets or {}).items():
            body = int(body)
            if body not in self._by_body:
                raise ShapeError(f"offsets for body {body}, which is not a head primitive")
            arr = np.array(value, dtype=float)
            if arr.shape != (8, 3) or not np.all(np.isfinite(arr)):
                raise ShapeError(f"offsets of body {body} must be 8 finite [dx, dy, dz] rows, got shape {arr.shape}")
            offs[body] = arr
        for c in self.cages:
            offs.setdefault(c.body, np.zeros((8, 3)))
        self.offsets = offs

    # ---- construction -------------------------------------------------
    def with_offsets(self, offsets: dict[int, np.ndarray]) -> "ToolShape":
        return ToolShape(self.geometry, offsets, self.cages)

    def zero(self) -> "ToolShape":
        return ToolShape(self.geometry, None, self.cages)

    def is_zero(self) -> bool:
        return all(not np.any(o) for o in self.offsets.values())

    def vector(self) -> np.ndarray:
        """Free-corner offsets, normalized by each primitive's reference length, flattened."""
        return np.concatenate([(self.offsets[c.body][list(c.free)] / c.ref_length).ravel() for c in self.cages])

    def from_vector(self, x: np.ndarray) -> "ToolShape":
        x = np.asarray(x, dtype=float)
        if x.shape != (self.dof,):
            raise ShapeError(f"shape vector needs {self.dof} entries, got {x.shape}")
        offs, at = {}, 0
        for c in self.cages:
            o = np.zeros((8, 3))
            o[list(c.free)] = x[at:at + 12].reshape(4, 3) * c.ref_length
            offs[c.body] = o
            at += 12
        return self.with_offsets(offs)

    @property
    def dof(self) -> int:
        return 12 * len(self.cages)

    def projected(self, sweeps: int = 60, tol: float = 1e-8) -> "ToolShape":
        """Anchors zeroed and every connected face made planar (alternating projections).

        The projection works in each primitive's carried frame, where anchors are
        fixed; planarity is invariant under the rigid re-placement, so it does not
        depend on the parents. Non-convergence is reported by `planarity_error`.
        """
        offs = {}
        for c in self.cages:
            p = c.rest + self.offsets[c.body]
            p[list(c.anchors)] = c.rest[list(c.anchors)]
            for _ in range(sweeps):
                for axis, sign in c.planar_faces:
                    idx = face_corners(axis, sign).ravel()
                    fixed = [k for k in idx if k in c.anchors]
                    moving = [k for k in idx if k not in c.anchors]
                    if not moving:
                        continue
                    ctr, n = _fit_plane(p[fixed], p[moving])
                    p[moving] -= np.outer((p[moving] - ctr) @ n, n)
                if self._planarity_of(c, p) <= tol * c.ref_length:
                    break
            offs[c.body] = p - c.rest
        return self.with_offsets(offs)

    # ---- deformation ---------------------------------------------------
    @cached_property
    def _deformed(self) -> dict[int, np.ndarray]:
        out: dict[int, np.ndarray] = {}
        for i in _topological(self.geometry):
            if i == 0:
                continue
            c = self._by_body[i]
            local = c.rest + self.offsets[i]
            if c.parent == 0:
                out[i] = local
            else:
                out[i] = self.carry(i, out[c.parent]).apply(local)
        return out

    def cage(self, body: int) -> Cage:
        """Rest data (anchors, reference length, connected faces) of a head body."""
        if body not in self._by_body:
            raise ShapeError(f"body {body} is not a head primitive")
        return self._by_body[body]

    def corners(self, body: int) -> np.ndarray:
        """Deformed cage corners of a head body, (8, 3) metres, handle frame."""
        if body not in self._by_body:
            raise ShapeError(f"body {body} is not a head primitive")
        return self._deformed[body].copy()

    def carry(self, body: int, parent_corners: np.ndarray) -> "RigidCarry":
        """The rigid re-placement of `body` onto its parent's deformed attach face."""
        c = self._by_body[body]
        pc = self._by_body[c.parent]
        axis, pside = c.attach_axis, -c.attach_sign
        t1, t2 = [a for a in range(3) if a != axis]
        q_rest = _face_points(pc.rest, axis, pside)
        q_def = _face_points(parent_corners, axis, pside)
        lo, hi = pc.rest.min(axis=0), pc.rest.max(axis=0)
        ctr = c.rest[list(c.anchors)].mean(axis=0)
        u = (ctr[t1] - lo[t1]) / (hi[t1] - lo[t1])
        v = (ctr[t2] - lo[t2]) / (hi[t2] - lo[t2])
        out_rest = np.zeros(3)
        out_rest[axis] = pside
        flip = np.sign(_quad_normal(q_rest) @ out_rest)
        n_def = flip * _quad_normal(q_def)
        du = (1 - v) * (q_def[1, 0] - q_def[0, 0]) + v * (q_def[1, 1] - q_def[0, 1])
        du -= (du @ n_def) * n_def
        du /= np.linalg.norm(du)
        e1 = np.zeros(3)
        e1[t1] = 1.0
        frame_rest = np.stack([e1, cross(out_rest, e1), out_rest], axis=1)
        frame_def = np.stack([du, cross(n_def, du), n_def], axis=1)
        return RigidCarry(rotation=frame_def @ frame_rest.T, origin_rest=ctr,
                          origin=_bilinear(q_def, u, v))

    # ---- measures --------------------------------------------------------
    def _planarity_of(self, c: Cage, points: np.ndarray) -> float:
        return max([planarity_residual(points[face_corners(a, s).ravel()]) for a, s in c.planar_faces] or [0.0])

    def planarity_error(self) -> float:
        """Worst normalized planarity residual over connected faces (attach faces included)."""
        worst = 0.0
        for c in self.cages:
            p = c.rest + self.offsets[c.body]
            faces = list(c.planar_faces) + [(c.attach_axis, c.attach_sign)]
            for a, s in faces:
                worst = max(worst, planarity_residual(p[face_corners(a, s).ravel()]) / c.ref_length)
        return worst

    def anchor_error(self) -> float:
        """Largest own offset of an anchor corner (metres); zero for a projected shape."""
        return max([float(np.abs(self.offsets[c.body][list(c.anchors)]).max()) for c in self.cages] or [0.0])

    def normalized_displacements(self, body: int) -> np.ndarray:
        c = self._by_body[body]
        return np.linalg.norm(self.offsets[body], axis=1) / c.ref_length

    def max_normalized_displacement(self) -> float:
        return max([float(self.normalized_displacements(c.body).max()) for c in self.cages] or [0.0])

    def dr_percent(self) -> float:
        """Deformation ratio of the whole tool: 100 x RMS of the normalized free-corner offsets."""
        d = np.concatenate([self.normalized_displacements(c.body)[list(c.free)] for c in self.cages])
        return float(100.0 * np.sqrt(np.mean(d ** 2))) if d.size else 0.0

    def dr_per_primitive(self) -> dict[int, float]:
        return {c.body: float(100.0 * np.sqrt(np.mean(self.normalized_displacements(c.body)[list(c.free)] ** 2)))
                for c in self.cages}

    def hull(self, body: int) -> tuple[np.ndarray, np.ndarray]:
        """Convex mesh of a deformed primitive: (vertices (n, 3) metres, triangles (m, 3)), outward wound."""
        return convex_mesh(self.corners(body))

    def volume(self, body: int) -> float:
        v, f = self.hull(body)
        return mesh_volume(v, f)

    def volumes(self) -> dict[int, float]:
        return {c.body: self.volume(c.body) for c in self.cages}

    def mass_scale(self) -> dict[int, float]:
        """Deformed over rest volume per primitive: the factor mass follows."""
        return {c.body: self.volume(c.body) / c.rest_volume for c in self.cages}

    def masses(self, density: float) -> dict[int, float]:
        """Mass of each head primitive, kg, from its deformed volume and a density (kg/m^3)."""
        return {b: density * v for b, v in self.volumes().items()}

    def marker(self, label: str) -> np.ndarray:
        """A functional group's marker, moved with the deformation.

        The rule (single leaf: centre of the face opposite its attach face; several
        leaves: mean of leaf centres) is applied to rest and deformed corners, and
        the geometry's marker is shifted by the difference, so the marker stays
        where the grammar put it on an undeformed tool whatever its convention.
        """
        g = next((g for g in self.geometry.groups if g.label == label), None)
        if g is None:
            raise KeyError(f"tool has no functional group {label!r}")
        return np.asarray(g.marker, dtype=float) + self._marker_rule(g.leaves, True) - self._marker_rule(g.leaves, False)

    def _marker_rule(self, leaves, deformed: bool) -> np.ndarray:
        pts = []
        for leaf in leaves:
            c = self._by_body[leaf]
            p = self._deformed[leaf] if deformed else c.rest
            if len(leaves) == 1:
                pts.append(p[face_corners(c.attach_axis, -c.attach_sign).ravel()].mean(axis=0))
            else:
                pts.append(p.mean(axis=0))
        return np.mean(pts, axis=0)

    # ---- documents -------------------------------------------------------
    def to_dict(self) -> dict:
        """The Design's `shape` field."""
        return {
            "version": SHAPE_VERSION,
            "unit": "m",
            "frame": "handle",
            "corner_order": "lexicographic signs, x most significant",
            "offsets": {str(b): np.round(o, 12).tolist() for b, o in sorted(self.offsets.items()) if np.any(o)},
        }

    @classmethod
    def from_dict(cls, geometry: ToolGeometry, doc: dict | None) -> "ToolShape":
        if not doc:
            return cls(geometry)
        if not isinstance(doc, dict):
            raise ShapeError("shape must be a mapping")
        if doc.get("version") != SHAPE_VERSION:
            raise ShapeError(f"shape.version: expected {SHAPE_VERSION}, got {doc.get('version')!r}")
        if doc.get("unit", "m") != "m" or doc.get("frame", "handle") != "handle":
            raise ShapeError("shape offsets must be in metres in the handle frame")
        raw = doc.get("offsets", {})
        if not isinstance(raw, dict):
            raise ShapeError("shape.offsets must map body index -> 8 offsets")
        try:
            offs = {int(k): v for k, v in raw.items()}
        except ValueError as exc:
            raise ShapeError(f"shape.offsets: keys must be body indices ({exc})") from None
        return cls(geometry, offs)


@dataclass(frozen=True)
class RigidCarry:
    rotation: np.ndarray
    origin_rest: np.ndarray
    origin: np.ndarray

    def apply(self, points: np.ndarray) -> np.ndarray:
        return self.origin + (points - self.origin_rest) @ self.rotation.T


def convex_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hull of a point set as (vertices, outward-wound triangles), only hull vertices kept."""
    pts = np.asarray(points, dtype=float)
    try:
        hull = ConvexHull(pts)
    except QhullError as exc:
        raise ShapeError(f"points span no volume: {str(exc).splitlines()[0]}") from None
    used = np.unique(hull.simplices)
    remap = -np.ones(len(pts), dtype=int)
    remap[used] = np.arange(len(used))
    verts = pts[used]
    tris = remap[hull.simplices]
    centre = verts.mean(axis=0)
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    inward = np.einsum("ij,ij->i", cross(b - a, c - a), a - centre) < 0
    tris[inward] = tris[inward][:, [0, 2, 1]]
    return verts, tris


def mesh_volume(verts: np.ndarray, tris: np.ndarray) -> float:
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    return float(np.einsum("ij,ij->i", a, cross(b, c)).sum() / 6.0)


def trilinear_jacobians(corners: np.ndarray) -> np.ndarray:
    """det of the trilinear map's Jacobian at the 8 corners and the centre of the unit cube."""
    p = corners.reshape(2, 2, 2, 3)  # [x][y][z]
    samples = [(x, y, z) for x in (0, 1) for y in (0, 1) for z in (0, 1)] + [(0.5, 0.5, 0.5)]
    dets = []
    for x, y, z in samples:
        wx, wy, wz = np.array([1 - x, x]), np.array([1 - y, y]), np.array([1 - z, z])
        dx = np.einsum("j,k,jkd->d", wy, wz, p[1] - p[0])
        dy = np.einsum("i,k,ikd->d", wx, wz, p[:, 1] - p[:, 0])
        dz = np.einsum("i,j,ijd->d", wx, wy, p[:, :, 1] - p[:, :, 0])
        dets.append(np.linalg.det(np.stack([dx, dy, dz], axis=1)))
    return np.array(dets)


# ---- the tool as solids: what every model of it is built from -------------------------

@dataclass(frozen=True)
class Solid:
    """A head primitive as a model builds it: a box (center, half extents) while it is still
    axis-aligned, else the convex hull of its deformed corners (vertices, triangles), all in
    the handle frame."""
    body: int
    center: np.ndarray | None = None
    half: np.ndarray | None = None
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None

    @property
    def is_box(self) -> bool:
        return self.vertices is None


def geometry_of(tool) -> ToolGeometry:
    """The ToolGeometry under a tool (itself, or a ToolShape's)."""
    return tool.geometry if isinstance(tool, ToolShape) else tool


def solids(tool) -> list[Solid]:
    """Every head primitive of a tool, in body order (body index 1, 2, ...). An undeformed
    primitive, or one only carried by a translation, stays a box: MuJoCo's box collider, as
    stage 1 used, so a shape of zero offsets builds exactly stage 1's model."""
    g = geometry_of(tool)
    out = []
    for i, b in enumerate(g.heads, start=1):
        if isinstance(tool, ToolShape) and i in tool._by_body:
            p = tool.corners(i)
            lo, hi = p.min(axis=0), p.max(axis=0)
            if np.abs(p - ((lo + hi) / 2 + SIGNS * (hi - lo) / 2)).max() > 1e-12:
                v, f = tool.hull(i)
                out.append(Solid(i, vertices=v, faces=f))
                continue
            out.append(Solid(i, center=(lo + hi) / 2, half=(hi - lo) / 2))
            continue
        out.append(Solid(i, center=np.asarray(b.center, float), half=np.asarray(b.half_extents, float)))
    return out


def markers(tool) -> dict[str, np.ndarray]:
    """Each function group's marker in the handle frame, moved with a deformation."""
    g = geometry_of(tool)
    if isinstance(tool, ToolShape):
        return {grp.label: tool.marker(grp.label) for grp in g.groups}
    return {grp.label: np.asarray(grp.marker, float) for grp in g.groups}


def add_solid(spec, body, solid: Solid, name: str):
    """Add a head primitive to a MuJoCo MjSpec body as a box or a convex mesh geom named
    `name` (its mesh `name`_hull); returns the geom for the caller's contact and mass settings."""
    import mujoco
    g = body.add_geom()
    g.name = name
    if solid.is_box:
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = np.asarray(solid.half, float)
        g.pos = np.asarray(solid.center, float)
        return g
    mesh = spec.add_mesh()
    mesh.name = f"{name}_hull".replace("/", "_")
    mesh.uservert = np.asarray(solid.vertices, float).ravel().tolist()
    mesh.userface = np.asarray(solid.faces).ravel().astype(int).tolist()
    g.type = mujoco.mjtGeom.mjGEOM_MESH
    g.meshname = mesh.name
    g.pos = [0.0, 0.0, 0.0]          # the vertices are in the handle frame already
    return g
