"""Is this a tool the task's grammar could build? Checked before any simulation.

One entry point, `check_tool(task, tool)`, serves every path that simulates a
tool (`hot evaluate`, design runs, stage 2, the designer's design_file, the
Python `hot_core.evaluate.evaluate`). It returns the tool's geometry and an
empty reason, or a reason that starts with "design: " and names the body, the
rule and by how much. `validated_geometry` is the same check raising
`DesignInvalid`.

A Design (hot_core.design) is replayed through the task grammar (legal docks,
facings, occupancy, self-overlap, group and count rules), and its stored
`groups` must be what the grammar builds from its links. Its geometry, and any
ToolGeometry handed in directly, must then hold the grammar's physical rules:

- body 0 is the handle, at the origin, with the library's half-extents;
- every other body is one of the task's assets with the library's half-extents
  (in any axis order), hangs from an earlier body and is welded to it face to
  face, its attach face on the parent: touching with positive contact area, no
  gap (a floating head is refused), no overlap. The one exception is the
  grammar's panel-on-panel-edge butt joint, which touches along a seam line
  (the reference scoop's side walls on its base panel);
- one connected body: the parts, joined wherever two share a face with
  positive area, form one piece (the scoop's side walls are held by its floor);
- no two parts overlap by more than the library's weld tolerance;
- the function groups are exactly the task's functions, each the whole subtree
  of its root, no body in two groups, every leaf in a group, the leaf depths
  within the task's spread, each marker on its group's bodies.
"""
from __future__ import annotations

import numpy as np

from hot_core.geometry import ToolGeometry

PREFIX = "design: "
_AXES = "xyz"


class DesignInvalid(ValueError):
    """A Design or tool geometry that the task's grammar could not build; str() starts with 'design: '."""


def check_tool(task, tool) -> tuple[ToolGeometry | None, str]:
    """(tool, "") for a legal tool, the ToolGeometry or with a stage-2 shape the ToolShape
    (validated_tool); (None, "design: <why>") for an illegal one.

    `task` is the loaded hot_core.tasks.Task; `tool` a hot_core.design.Design, a ToolGeometry
    or "reference". Never raises for a bad tool; a TypeError is a caller passing something
    that is not a tool at all.
    """
    try:
        return validated_tool(task, tool), ""
    except DesignInvalid as exc:
        return None, str(exc)


def validated_geometry(task, tool) -> ToolGeometry:
    """The tool's geometry once every check holds; DesignInvalid names the first broken rule.
    `task`: the loaded hot_core.tasks.Task."""
    from hot_core.design import Design
    if isinstance(task, str):
        raise TypeError(f"validated_geometry takes a loaded task (hot_core.tasks.load_task({task!r}))")
    try:
        grammar = task.grammar()
    except ValueError as exc:
        raise DesignInvalid(f"{PREFIX}task: {exc}") from None
    if isinstance(tool, str) and tool == "reference":
        try:
            tool = task.reference_design(check=False)
        except ValueError as exc:
            raise DesignInvalid(f"{PREFIX}{exc}") from None
    if isinstance(tool, Design):
        geometry = _design_geometry(task, tool, grammar)
    elif isinstance(tool, ToolGeometry):
        geometry = tool
    elif isinstance(getattr(tool, "geometry", None), ToolGeometry):     # a ToolShape: its boxes' rules
        geometry = tool.geometry
    else:
        raise TypeError(f"a tool must be a Design, a ToolGeometry or 'reference', got {type(tool).__name__}")
    why = geometry_problem(grammar.tg, geometry)
    if why:
        raise DesignInvalid(PREFIX + why)
    return geometry


def validated_tool(task, tool):
    """What a model of the tool is built from, once every check holds: the geometry, or with
    a Design's stage-2 shape (or a ToolShape given) the ToolShape over it (hot_core.cage).
    DesignInvalid names the first broken rule, a malformed shape included."""
    from hot_core.cage import ShapeError, ToolShape
    from hot_core.design import Design
    if isinstance(tool, ToolShape):
        validated_geometry(task, tool.geometry)
        return tool
    geometry = validated_geometry(task, tool)
    shape = tool.shape if isinstance(tool, Design) else None
    if not shape:
        return geometry
    try:
        return ToolShape.from_dict(geometry, shape)
    except ShapeError as exc:
        raise DesignInvalid(f"{PREFIX}shape: {exc}") from None


def _design_geometry(task, design, grammar) -> ToolGeometry:
    from hot_core.design import check_structure
    if design.task != task.name:
        raise DesignInvalid(f"{PREFIX}task: the design is for {design.task!r}, not {task.name!r}")
    try:
        check_structure(design.structure, "design")
    except ValueError as exc:
        raise DesignInvalid(str(exc)) from None
    for n, link in enumerate(design.structure["links"]):
        if link["asset"] not in grammar.tg.assets:
            raise DesignInvalid(f"{PREFIX}structure.links[{n}].asset: {link['asset']!r} is not one of the "
                                f"task's assets {list(grammar.tg.assets)}")
    try:
        why = _groups_problem(design.structure, grammar.tg.functions)
    except (TypeError, ValueError) as exc:
        raise DesignInvalid(f"{PREFIX}structure.groups: {exc}") from None
    if why:
        raise DesignInvalid(PREFIX + why)
    try:
        grammar.actions_from_structure(design.structure)
    except (ValueError, KeyError, TypeError) as exc:
        raise DesignInvalid(f"{PREFIX}grammar: {exc}") from None
    try:
        return design.geometry()
    except (ValueError, KeyError, IndexError) as exc:
        raise DesignInvalid(f"{PREFIX}geometry: {exc}") from None


def grammar_groups(structure: dict, functions) -> list[dict]:
    """The groups the grammar builds from the links: the k-th link with starts_group opens
    function k's group; a link joins its parent's group; a group's leaves are its childless bodies."""
    links = structure["links"]
    parents = {int(l["parent"]) for l in links}
    group_of = {0: None}
    groups: list[dict] = []
    for body, link in enumerate(links, start=1):
        if link.get("starts_group"):
            group_of[body] = len(groups)
            label = functions[len(groups)] if len(groups) < len(functions) else None
            groups.append({"label": label, "root": body, "leaves": []})
        else:
            group_of[body] = group_of[int(link["parent"])]
    for body in range(1, len(links) + 1):
        if body not in parents and group_of[body] is not None:
            groups[group_of[body]]["leaves"].append(body)
    return groups


def _groups_problem(structure: dict, functions) -> str:
    """The stored groups must be what the grammar builds from the links (labels, roots, leaves)."""
    stored = structure["groups"]
    seen: dict[int, str] = {}
    for s in stored:
        for body in {int(s["root"]), *(int(x) for x in s["leaves"])}:
            if body in seen and seen[body] != str(s["label"]):
                return f"structure.groups: body {body} is in two function groups, {seen[body]!r} and {str(s['label'])!r}"
            seen[body] = str(s["label"])
    built = grammar_groups(structure, functions)
    if len(stored) != len(built):
        return (f"structure.groups: {len(stored)} groups stored, the links start {len(built)} "
                f"(starts_group flags) for the task's functions {list(functions)}")
    if len(built) != len(functions):
        return (f"structure.links: {len(built)} links start a function group (starts_group), the task "
                f"needs one group per function {list(functions)}")
    for i, (s, b) in enumerate(zip(stored, built)):
        try:
            label, root, leaves = str(s["label"]), int(s["root"]), sorted(int(x) for x in s["leaves"])
        except (TypeError, ValueError) as exc:
            return f"structure.groups[{i}]: {exc}"
        if label != b["label"]:
            return (f"structure.groups[{i}].label: {label!r}, but the grammar binds function {i} "
                    f"({b['label']!r}) to the {i + 1}-th group started")
        if root != b["root"]:
            return f"structure.groups[{i}].root: body {root}, but the group is started by link body {b['root']}"
        if leaves != sorted(b["leaves"]):
            return (f"structure.groups[{i}].leaves: {leaves}, but the leaves of group {label!r} "
                    f"(the childless bodies under its root {root}) are {sorted(b['leaves'])}")
    return ""


def _mm(v) -> str:
    v = np.atleast_1d(np.asarray(v, float)) * 1000.0
    return f"{v[0]:.3f}" if v.size == 1 else "(" + ", ".join(f"{x:.3f}" for x in v) + ")"


def _name(bodies, i) -> str:
    return f"body {i} ({bodies[i].asset})"


def geometry_problem(tg, g: ToolGeometry) -> str:
    """The first rule of the task grammar `tg` (hot_core.grammar.TaskGrammar) that `g` breaks, or ""."""
    lib = tg.library
    tol = lib.weld_tolerance_m
    q = lib.quantum_m
    if g.rotation_mode not in tg.rotation_modes:
        return f"rotation_mode {g.rotation_mode!r} is not one of the task's {list(tg.rotation_modes)}"
    bodies = g.bodies
    if not bodies:
        return "the tool has no bodies (body 0 must be the handle)"
    for i, b in enumerate(bodies):
        for key in ("center", "half_extents"):
            v = np.asarray(getattr(b, key), float)
            if v.shape != (3,) or not np.all(np.isfinite(v)):
                return f"{_name(bodies, i)}: {key} must be 3 finite numbers, got {getattr(b, key)!r}"
    handle = lib.handle
    h = bodies[0]
    if h.asset != handle.name or h.parent != -1:
        return f"body 0 must be the {handle.name!r} with parent -1, got {h.asset!r} with parent {h.parent}"
    want = np.asarray(handle.half, float) * q
    if np.abs(np.asarray(h.center, float)).max() > tol or np.abs(np.asarray(h.half_extents) - want).max() > tol:
        return (f"body 0 (handle): must sit at the origin with half-extents {_mm(want)} mm (axis along y), "
                f"got centre {_mm(h.center)} mm, half-extents {_mm(h.half_extents)} mm")
    n_heads = len(bodies) - 1
    if n_heads == 0:
        return f"the bare handle: no head primitive to carry the task's function groups {list(tg.functions)}"
    if n_heads > tg.max_head_links:
        return f"{n_heads} head primitives, the task allows at most {tg.max_head_links}"
    for i in range(1, len(bodies)):
        why = _head_problem(tg, bodies, i, q, tol)
        if why:
            return why
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            if bodies[j].parent == i:
                continue          # a weld, checked above
            depth = np.minimum(bodies[i].hi, bodies[j].hi) - np.maximum(bodies[i].lo, bodies[j].lo)
            if np.all(depth > tol):
                return (f"{_name(bodies, i)} and {_name(bodies, j)} overlap by {_mm(depth.min())} mm "
                        f"(parts may touch, never overlap)")
    return _connected_problem(bodies, tol) or _function_groups_problem(tg, g, tol)


def _head_problem(tg, bodies, i, q, tol) -> str:
    b = bodies[i]
    if b.asset not in tg.assets:
        return f"{_name(bodies, i)}: asset {b.asset!r} is not one of the task's assets {list(tg.assets)}"
    want = np.sort(np.asarray(tg.library.assets[b.asset].half, float) * q)
    if np.abs(np.sort(np.asarray(b.half_extents, float)) - want).max() > tol:
        return (f"{_name(bodies, i)}: half-extents {_mm(b.half_extents)} mm are not the library's "
                f"{_mm(want)} mm in any axis order")
    if not (isinstance(b.parent, (int, np.integer)) and 0 <= b.parent < i):
        return f"{_name(bodies, i)}: parent {b.parent!r} must be an earlier body (0 = handle)"
    p = bodies[b.parent]
    depth = np.minimum(b.hi, p.hi) - np.maximum(b.lo, p.lo)   # > 0 overlap, < 0 gap, per axis
    parent = _name(bodies, b.parent)
    if np.any(depth < -tol):
        a = int(np.argmin(depth))
        return (f"{_name(bodies, i)}: not welded to its parent {parent}: {_mm(-depth[a])} mm apart "
                f"along {_AXES[a]} (a floating part)")
    if np.all(depth > tol):
        return (f"{_name(bodies, i)}: overlaps its parent {parent} by {_mm(depth.min())} mm "
                f"(a weld touches, it does not overlap)")
    seam = int((np.abs(depth) <= tol).sum()) == 2 and _butt_joint(tg.library, b.asset, p.asset)
    if _contact_area(b, p, tol) == 0.0 and not seam:
        return (f"{_name(bodies, i)}: touches its parent {parent} only along an edge or at a corner "
                f"(no contact area; only an edge port butt-joined on an edge port meets its parent along a seam)")
    if b.attach_normal is not None:
        # the face it hangs by lies on its parent: its outward normal points across a touching axis
        n = np.asarray(b.attach_normal, float)
        a = int(np.argmax(np.abs(n)))
        toward = 1.0 if abs(b.hi[a] - p.lo[a]) <= tol else -1.0 if abs(b.lo[a] - p.hi[a]) <= tol else 0.0
        if toward == 0.0 or np.abs(n - toward * np.eye(3)[a]).max() > 1e-6:
            return (f"{_name(bodies, i)}: its attach face (normal {n.tolist()}) does not lie on its parent {parent}")
    return ""


def _butt_joint(lib, child: str, parent: str) -> bool:
    """The grammar joins these two edge to edge (the reference implementation's edge-corner butt
    joint: a panel on a panel's edge), so the child touches its parent along a seam line, not a face."""
    profiles = {p.edge_profile for p in lib.assets[parent].out_docks if p.edge_profile}
    return any(p.edge_profile in profiles for p in lib.assets[child].in_docks if p.edge_profile)


def _contact_area(a, b, tol) -> float:
    """Area (m^2) over which two touching boxes share a face; 0 for overlap, a gap, or edge contact."""
    depth = np.minimum(a.hi, b.hi) - np.maximum(a.lo, b.lo)
    touching = np.abs(depth) <= tol
    if touching.sum() != 1 or np.any(depth[~touching] <= tol):
        return 0.0
    return float(np.prod(depth[~touching]))


def _connected_problem(bodies, tol) -> str:
    """The parts joined wherever two share a face (positive area) must form one piece.
    (A panel butt-joined on a panel's edge touches its parent along a seam line; the box
    it closes holds it by a face.)"""
    piece, stack = {0}, [0]
    while stack:
        i = stack.pop()
        for j in range(len(bodies)):
            if j not in piece and _contact_area(bodies[i], bodies[j], tol) > 0.0:
                piece.add(j)
                stack.append(j)
    loose = [j for j in range(len(bodies)) if j not in piece]
    if loose:
        j = loose[0]
        return (f"{_name(bodies, j)}: touches the rest of the tool only along edges or at corners "
                f"(no face contact with positive area joins it to the handle)")
    return ""


def _function_groups_problem(tg, g: ToolGeometry, tol: float) -> str:
    bodies, groups = g.bodies, g.groups
    labels = [grp.label for grp in groups]
    if sorted(labels) != sorted(tg.functions):
        return f"function groups {labels}: the task needs exactly one group per function {list(tg.functions)}"
    children = {i: [j for j, b in enumerate(bodies) if b.parent == i] for i in range(len(bodies))}
    claimed: dict[int, str] = {}
    for k, grp in enumerate(groups):
        if not (isinstance(grp.root, (int, np.integer)) and 1 <= grp.root < len(bodies)):
            return f"group {grp.label!r}: root {grp.root!r} is not a head body"
        members, stack, depth = [], [(int(grp.root), 0)], {}
        while stack:
            b, d = stack.pop()
            members.append(b)
            depth[b] = d
            stack.extend((c, d + 1) for c in children[b])
        for b in members:
            if b in claimed:
                return f"{_name(bodies, b)} is in two function groups, {claimed[b]!r} and {grp.label!r}"
            claimed[b] = grp.label
            if bodies[b].group != k:
                return (f"{_name(bodies, b)}: group {bodies[b].group!r}, but it lies under root {grp.root} "
                        f"of group {k} ({grp.label!r})")
        leaves = sorted(b for b in members if not children[b])
        if sorted(int(x) for x in grp.leaves) != leaves:
            return (f"group {grp.label!r}: leaves {sorted(grp.leaves)}, but the childless bodies under "
                    f"its root {grp.root} are {leaves}")
        spread = max(depth[b] for b in leaves) - min(depth[b] for b in leaves)
        if spread > tg.leaf_depth_delta:
            return (f"group {grp.label!r}: leaf depths spread by {spread}, the task allows "
                    f"{tg.leaf_depth_delta}")
        marker = np.asarray(grp.marker, float)
        lo = np.min([bodies[b].lo for b in members], axis=0)
        hi = np.max([bodies[b].hi for b in members], axis=0)
        if marker.shape != (3,) or not np.all(np.isfinite(marker)):
            return f"group {grp.label!r}: marker must be 3 finite numbers, got {grp.marker!r}"
        outside = np.maximum(np.maximum(lo - marker, marker - hi), 0.0)
        if outside.max() > tol:
            return (f"group {grp.label!r}: marker {_mm(marker)} mm lies {_mm(np.linalg.norm(outside))} mm "
                    f"off the group's bodies")
    for i in range(1, len(bodies)):
        if i in claimed:
            continue
        if bodies[i].group is not None:
            return f"{_name(bodies, i)}: group {bodies[i].group!r}, but it lies under no group's root"
        if not children[i]:
            return f"{_name(bodies, i)} is a leaf outside every function group"
    for i in range(1, len(bodies)):
        if bool(bodies[i].is_leaf) != (not children[i]):
            return f"{_name(bodies, i)}: is_leaf {bodies[i].is_leaf}, but it has {len(children[i])} children"
    return ""
