"""The constructive grammar: construction states, actions, legality, canonical keys.

A tool is built depth-first with a stack. The first action picks the root
rotation mode; then, at the body on top of the stack (the cursor), either
AddLink attaches a new head primitive (which becomes the cursor) or End pops
the cursor; End at the handle completes the design.

All geometry is exact integer arithmetic in length quanta (library.py): every
placed body is an axis-aligned box in the handle frame, every rotation a signed
permutation. Canonical keys merge construction states that describe the same
physical situation (same occupied boxes, same groups, same open ports on the
stack), ignoring asset ids, tree topology and dock ids.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from hot_core.errors import ConfigError
from hot_core.library import Asset, Library, Port, face_frame, load_library

ROTATION_MODES = ("roll", "pitch", "yaw")
# Bump with any change to legality, placement or canonical keys: cached sweeps of the
# design space (hot_core.space) are keyed by it.
RULES_VERSION = 3

# ----------------------------------------------------------------------------
# Rotations: the 24 proper signed permutation matrices, indexed.


def _all_rotations() -> list[np.ndarray]:
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), dtype=np.int64)
            for row, (col, s) in enumerate(zip(perm, signs)):
                m[row, col] = s
            if round(np.linalg.det(m)) == 1:
                out.append(m)
    return out


ROTATIONS = _all_rotations()
IDENTITY = next(i for i, m in enumerate(ROTATIONS) if np.array_equal(m, np.eye(3, dtype=np.int64)))
_ROT_INDEX = {m.tobytes(): i for i, m in enumerate(ROTATIONS)}
ROT_MUL = [[_ROT_INDEX[(a @ b).tobytes()] for b in ROTATIONS] for a in ROTATIONS]


def rotation_index(m: np.ndarray) -> int:
    return _ROT_INDEX[np.asarray(m, dtype=np.int64).tobytes()]


def _rotate(r: int, v) -> tuple[int, int, int]:
    return tuple(int(x) for x in ROTATIONS[r] @ np.asarray(v, dtype=np.int64))


def _abs_half(r: int, half) -> tuple[int, int, int]:
    return tuple(int(x) for x in np.abs(ROTATIONS[r]) @ np.asarray(half, dtype=np.int64))


# ----------------------------------------------------------------------------
# Task grammar limits (config/tasks/<task>.yaml, section `grammar`).


@dataclass(frozen=True)
class TaskGrammar:
    task: str
    path: str
    assets: tuple[str, ...]
    max_head_links: int
    functions: tuple[str, ...]
    leaf_depth_delta: int
    rotation_modes: tuple[str, ...]
    rollout: dict
    library: Library
    one_piece: bool = True
    source: object = field(default=None, compare=False, repr=False)   # the hot_core.tasks.Task it came from

    @property
    def n_groups(self) -> int:
        return len(self.functions)


def task_grammar(task, library: Library | None = None, **overrides) -> TaskGrammar:
    """The grammar section of a loaded task (hot_core.tasks.Task; the schema checked its
    types); `overrides` replace its keys (tests, ablations, smaller spaces)."""
    path = task.path
    g = {**task.cfg["grammar"], **overrides}
    library = library or load_library()
    for key in ("assets", "max_head_links", "functions", "leaf_depth_delta"):
        if key not in g:
            raise ConfigError(path, f"grammar.{key}", "missing")
    for key in ("max_head_links", "leaf_depth_delta"):
        if not (isinstance(g[key], int) and not isinstance(g[key], bool)):
            raise ConfigError(path, f"grammar.{key}", f"must be an integer, got {g[key]!r}")
    for key in ("assets", "functions"):
        if not (isinstance(g[key], (list, tuple)) and g[key]):
            raise ConfigError(path, f"grammar.{key}", f"must be a non-empty list, got {g[key]!r}")
    assets = list(g["assets"])
    for a in assets:
        if a not in library.assets or library.assets[a].role != "head":
            raise ConfigError(path, "grammar.assets", f"{a!r} is not a head primitive of {library.path}")
    max_links = g["max_head_links"]
    if max_links < 1:
        raise ConfigError(path, "grammar.max_head_links", "must be at least 1")
    delta = g["leaf_depth_delta"]
    if delta < 0:
        raise ConfigError(path, "grammar.leaf_depth_delta", "must be >= 0")
    modes = g.get("rotation_modes", list(ROTATION_MODES))
    if not modes or any(m not in ROTATION_MODES for m in modes):
        raise ConfigError(path, "grammar.rotation_modes", f"must be a non-empty subset of {ROTATION_MODES}")
    rollout = g.get("rollout", {"policy": "uniform"}) or {"policy": "uniform"}
    if not isinstance(rollout, dict) or rollout.get("policy") not in ("uniform", "depth_biased", "factorized"):
        raise ConfigError(path, "grammar.rollout.policy", "must be uniform, depth_biased or factorized")
    one_piece = g.get("one_piece", True)
    if not isinstance(one_piece, bool):
        raise ConfigError(path, "grammar.one_piece", f"must be true or false, got {one_piece!r}")
    return TaskGrammar(task=task.name, path=str(path), assets=tuple(assets),
                       max_head_links=max_links, functions=tuple(str(f) for f in g["functions"]),
                       leaf_depth_delta=delta, rotation_modes=tuple(modes), rollout=rollout, library=library,
                       one_piece=one_piece, source=task)


# ----------------------------------------------------------------------------
# Placement: where a child lands when attached to a parent port.


@dataclass(frozen=True)
class Label:
    """An AddLink action label (without the group flag); dock ids, not geometry."""
    asset: str
    parent_face: int
    parent_dock: int
    child_face: int
    child_dock: int
    facing: int


@dataclass(frozen=True)
class Candidate:
    """One deduplicated way to hang `asset` on a parent port, in the parent's frame."""
    asset: str
    in_port: int          # index into the child asset's in_docks
    rot: int              # child rotation relative to the parent
    offset: tuple         # child centre relative to the parent centre (parent frame)
    label: Label
    occupied_own: frozenset  # child out-dock indices blocked by the ingress


def _port_frame_edge(port: Port):
    return (np.array(port.seam), face_frame(port.face)[2], np.array(port.normal))


def _place(parent: Asset, pport: Port, child: Asset, cport: Port, facing: int):
    """Child rotation and centre in the parent's frame (parent at origin, identity)."""
    anchor_p = np.array(pport.anchor)
    if pport.edge_profile and cport.edge_profile == pport.edge_profile:
        # Edge-corner butt joint: outer-flush right-angle seam, 4 orientations.
        seam_p, out_p, nrm_p = _port_frame_edge(pport)
        seam_c, out_c, nrm_c = _port_frame_edge(cport)
        fold = 1 if facing & 1 == 0 else -1
        seam_sign = 1 if facing & 2 == 0 else -1
        t1, t2 = seam_sign * seam_p, -fold * nrm_p
        t3 = np.cross(t1, t2)
        rot = np.column_stack([t1, t2, t3]) @ np.column_stack([seam_c, out_c, nrm_c]).T
        s = int(np.dot(t3, out_p))
        anchor_c = anchor_p + fold * parent.half_thickness * nrm_p - s * child.half_thickness * out_p
    else:
        # Standard face connection: faces opposed, child basis onto the parent's turned by facing x 90 deg.
        u_p, _, n_p = face_frame(pport.face)
        n_t = -n_p
        u_t = u_p
        for _ in range(facing):
            u_t = np.cross(n_t, u_t)
        v_t = np.cross(n_t, u_t)
        u_q, v_q, n_q = face_frame(cport.face)
        rot = np.column_stack([u_t, v_t, n_t]) @ np.column_stack([u_q, v_q, n_q]).T
        anchor_c = anchor_p
    centre = anchor_c - rot @ np.array(cport.anchor)
    return rotation_index(rot), tuple(int(x) for x in centre)


def _face_contact(a: tuple, b: tuple) -> bool:
    """Two boxes (x0, y0, z0, x1, y1, z1 in integer quanta) share a face with positive area:
    they touch along exactly one axis and overlap along the other two."""
    touch = 0
    for k in range(3):
        lo, hi = max(a[k], b[k]), min(a[k + 3], b[k + 3])
        if hi < lo:
            return False
        if hi == lo:
            touch += 1
    return touch == 1


def _joint_family(pport: Port, cport: Port) -> bool:
    return bool(pport.edge_profile and cport.edge_profile == pport.edge_profile)


class Grammar:
    """Legality and transitions for one task grammar. States are immutable tuples."""

    def __init__(self, tg: TaskGrammar):
        self.tg = tg
        self.lib = tg.library
        self.handle = self.lib.handle
        self.asset_names = (self.handle.name, *tg.assets)
        self.assets = tuple(self.lib.assets[n] for n in self.asset_names)
        self._asset_idx = {n: i for i, n in enumerate(self.asset_names)}
        self._cands = {}          # (parent asset idx, port idx) -> tuple[Candidate]
        self._world_cands = {}    # (parent asset idx, parent rot, port idx) -> tuple of world-frame tuples
        self._desc_id = {}        # descriptor tuple -> small int
        self._desc_cache = {}     # (asset idx, rot, occupied) -> descriptor id
        self._desc_rep = []       # descriptor id -> a representative (asset idx, rot, occupied)
        self._desc_keys = []      # descriptor id -> the descriptor itself
        self._entries_cache = {}  # (asset idx, rot) -> descriptor entry of every out-dock
        self._exp_cache = {}      # descriptor id -> expansion template
        self._box_id = {}         # box coordinates -> interned id
        self.boxes = []           # interned id -> box coordinates
        self._entries = {}        # interned stack entries of freshly added children
        self._half_cache = {}
        self.max_links = tg.max_head_links
        self.n_groups = tg.n_groups
        self.delta = tg.leaf_depth_delta

    # -- placement tables ----------------------------------------------------

    def candidates(self, parent_idx: int, port_idx: int) -> tuple[Candidate, ...]:
        key = (parent_idx, port_idx)
        got = self._cands.get(key)
        if got is None:
            got = self._cands[key] = self._build_candidates(parent_idx, port_idx)
        return got

    def _build_candidates(self, parent_idx, port_idx):
        parent = self.assets[parent_idx]
        pport = parent.out_docks[port_idx]
        seen, out = set(), []
        for name in self.tg.assets:
            child = self.lib.assets[name]
            c_idx = self._asset_idx[name]
            for in_idx, cport in enumerate(child.in_docks):
                facings = range(4) if _joint_family(pport, cport) else cport.facings
                for facing in facings:
                    rot, offset = _place(parent, pport, child, cport, facing)
                    occupied = frozenset(i for i, p in enumerate(child.out_docks)
                                         if p.face == cport.face and p.id == cport.id)
                    # Duplicates: the same box with the same open ports, whatever docks made it.
                    dedup = (offset, _abs_half(rot, child.half), self.port_descriptor(c_idx, rot, occupied))
                    if dedup in seen:
                        continue
                    seen.add(dedup)
                    out.append(Candidate(asset=name, in_port=in_idx, rot=rot, offset=offset,
                                         label=Label(name, pport.face, pport.id, cport.face, cport.id, facing),
                                         occupied_own=occupied))
        return tuple(out)

    def world_candidates(self, parent_idx: int, parent_rot: int, port_idx: int):
        """Candidates turned into the handle frame: (child asset idx, child rot, offset, half, cand idx, occupied)."""
        key = (parent_idx, parent_rot, port_idx)
        got = self._world_cands.get(key)
        if got is None:
            got = []
            for ci, c in enumerate(self.candidates(parent_idx, port_idx)):
                a = self._asset_idx[c.asset]
                rot = ROT_MUL[parent_rot][c.rot]
                got.append((a, rot, _rotate(parent_rot, c.offset), self.half(a, rot), ci, c.occupied_own))
            got = self._world_cands[key] = tuple(got)
        return got

    def half(self, asset_idx: int, rot: int) -> tuple[int, int, int]:
        key = (asset_idx, rot)
        h = self._half_cache.get(key)
        if h is None:
            h = self._half_cache[key] = _abs_half(rot, self.assets[asset_idx].half)
        return h

    def _port_entries(self, asset_idx: int, rot: int) -> tuple:
        """Each out-dock of the asset under rotation `rot`: its open-port descriptor entry."""
        key = (asset_idx, rot)
        got = self._entries_cache.get(key)
        if got is None:
            out = []
            for p in self.assets[asset_idx].out_docks:
                entry = (_rotate(rot, p.anchor), _rotate(rot, face_frame(p.face)[2]),
                         "edge" if p.edge_profile else "face", p.edge_profile or "")
                if p.edge_profile:
                    entry += (_rotate(rot, p.seam), _rotate(rot, p.normal))
                out.append(entry)
            got = self._entries_cache[key] = tuple(out)
        return got

    def port_descriptor(self, asset_idx: int, rot: int, occupied: frozenset) -> int:
        """Small int naming the set of open out-docks, in handle-frame orientation, relative to the body centre."""
        key = (asset_idx, rot, occupied)
        d = self._desc_cache.get(key)
        if d is None:
            asset = self.assets[asset_idx]
            entries = self._port_entries(asset_idx, rot)
            open_entries = tuple(sorted(e for i, e in enumerate(entries) if i not in occupied))
            desc = (asset.half_thickness if asset.thin_axis is not None else 0, open_entries)
            d = self._desc_id.get(desc)
            if d is None:
                d = self._desc_id[desc] = len(self._desc_rep)
                self._desc_rep.append(self._canonical_rep(asset_idx, open_entries))
                self._desc_keys.append(desc)
            self._desc_cache[key] = d
        return d

    def _canonical_rep(self, asset_idx: int, open_entries: tuple) -> tuple:
        """The (asset, rotation, occupied) that stands for a descriptor, chosen by the lowest
        rotation index that produces it. Actions name ports and candidates by the
        representative's indices, so the choice must not depend on discovery order: that
        keeps action codes (and the cached sweep's paths) valid in every process."""
        want = set(open_entries)
        for r in range(len(ROTATIONS)):
            entries = self._port_entries(asset_idx, r)
            if want <= set(entries):
                return (asset_idx, r, frozenset(i for i, e in enumerate(entries) if e not in want))
        raise AssertionError("a descriptor without a representative")  # pragma: no cover

    def labels(self) -> set:
        """Every distinct action label the grammar can emit (placements x group flag, + rotations + End)."""
        out = set()
        for a_idx, asset in enumerate(self.assets):
            for p_idx in range(len(asset.out_docks)):
                out.update(c.label for c in self.candidates(a_idx, p_idx))
        return out

    # -- states ----------------------------------------------------------------
    # A construction state *is* its canonical key, so that equal keys share one
    # future by construction and expansion never needs a second representation:
    #   (mode, n_links, bodies, stack, groups)
    #   bodies: sorted packed ints, one per head body: box << 4 | (group + 1) << 1 | is_leaf
    #   stack:  ((box, depth, group or -1, ordinal of the group it roots or -1, is_leaf, ports), ...)
    #           `ports` names the body's open out-docks (port_descriptor); the handle is stack[0]
    #   groups: ((root box, min leaf depth or None, max leaf depth or None), ...) in creation order;
    #           the ordinal is the group's task function (positional binding)
    # `box` is an interned id (box_id) of (x0, y0, z0, x1, y1, z1) in length quanta, handle
    # frame; ids are per process, so anything stored uses stable_key().
    # A terminal is ("T", mode, sorted head boxes, (sorted leaf boxes of each group, ...)):
    # the group roots and the tree do not matter, only what is where and which leaves work.

    def initial_state(self, mode: str):
        h = self.handle.half
        box = self.box_id((-h[0], -h[1], -h[2], h[0], h[1], h[2]))
        return (mode, 0, (), ((box, 0, -1, -1, True, self.port_descriptor(0, IDENTITY, frozenset())),), ())

    def box_id(self, box: tuple) -> int:
        """Boxes are interned to small ints: keys stay compact and compare fast."""
        i = self._box_id.get(box)
        if i is None:
            i = self._box_id[box] = len(self.boxes)
            self.boxes.append(box)
        return i

    @staticmethod
    def is_terminal(state) -> bool:
        return state[0] == "T"

    def _expansion(self, desc: int):
        """Per open port: (port idx, parent ports after, ((dx, dy, dz, hx, hy, hz, child ports, cand idx), ...))."""
        got = self._exp_cache.get(desc)
        if got is None:
            a_idx, rot, occupied = self._desc_rep[desc]
            got = []
            for port_idx in range(len(self.assets[a_idx].out_docks)):
                if port_idx in occupied:
                    continue
                after = self.port_descriptor(a_idx, rot, occupied | {port_idx})
                kids = tuple((*off, *half, self.port_descriptor(a, crot, occ), ci)
                             for a, crot, off, half, ci, occ in self.world_candidates(a_idx, rot, port_idx))
                got.append((port_idx, after, kids))
            got = self._exp_cache[desc] = tuple(got)
        return got

    def transitions(self, state, only=None):
        """Yield (action, child state) for every locally legal action (or just `only`).

        action = ("add", port idx, candidate idx, starts_group) or ("end",); port and
        candidate index into the placement tables of the cursor's asset (see `label`).
        Branches that provably cannot complete are cut here; a rare remaining dead
        end is removed by the space's productivity check.
        """
        if state[0] == "T":
            return
        mode, n_links, bodies, stack, groups = state
        cbox, cdepth, cgroup, croots, cleaf, cdesc = stack[-1]
        missing = self.n_groups - len(groups)
        remaining = self.max_links - n_links
        if remaining > 0:
            flags = self.add_flags(cgroup, groups[cgroup][1] if cgroup >= 0 else None, cdepth, remaining, missing)
            if flags:
                boxes = self.boxes
                box_id = self._box_id
                entries = self._entries
                cx0, cy0, cz0, cx1, cy1, cz1 = boxes[cbox]
                cx, cy, cz = (cx0 + cx1) // 2, (cy0 + cy1) // 2, (cz0 + cz1) // 2
                # The overlap test spares only the direct parent (the cursor).
                others = [boxes[b >> 4] for b in bodies if b >> 4 != cbox]
                if len(stack) > 1:
                    others.append(boxes[stack[0][0]])
                    if cleaf:
                        old = (cbox << 4) | ((cgroup + 1) << 1) | 1
                        rest = [b for b in bodies if b != old]
                        rest.append(old ^ 1)
                    else:
                        rest = list(bodies)
                else:
                    rest = list(bodies)
                base_stack = stack[:-1]
                depth = cdepth + 1
                n_new = n_links + 1
                n_groups = len(groups)
                expansion = self._expansion(cdesc)
                if only is not None:
                    if only[0] != "add":
                        expansion = ()
                    else:
                        expansion = [(p, a, tuple(k for k in kids if k[7] == only[2]))
                                     for p, a, kids in expansion if p == only[1]]
                for port_idx, after, kids in expansion:
                    parent_entry = (cbox, cdepth, cgroup, croots, False, after)
                    for dx, dy, dz, hx, hy, hz, kdesc, ci in kids:
                        x, y, z = cx + dx, cy + dy, cz + dz
                        x0, y0, z0, x1, y1, z1 = x - hx, y - hy, z - hz, x + hx, y + hy, z + hz
                        for bx0, by0, bz0, bx1, by1, bz1 in others:
                            if x0 < bx1 and bx0 < x1 and y0 < by1 and by0 < y1 and z0 < bz1 and bz0 < z1:
                                break
                        else:
                            box = (x0, y0, z0, x1, y1, z1)
                            b = box_id.get(box)
                            if b is None:
                                b = self.box_id(box)
                            for starts in flags:
                                if starts:
                                    g = n_groups
                                    new_groups = groups + ((b, None, None),)
                                    roots = g
                                else:
                                    g, new_groups, roots = cgroup, groups, -1
                                rec = (b << 4) | ((g + 1) << 1) | 1
                                new_bodies = tuple(sorted([*rest, rec]))
                                # Interned: the same fresh-child entry recurs across many states.
                                entry = (b, depth, g, roots, True, kdesc)
                                entry = entries.setdefault(entry, entry)
                                yield (("add", port_idx, ci, starts),
                                       (mode, n_new, new_bodies, base_stack + (parent_entry, entry), new_groups))
        if only is None or only[0] == "end":
            child = self.end_child(state)
            if child is not None:
                yield ("end",), child

    def add_flags(self, cgroup: int, g_min, cdepth: int, remaining: int, missing: int) -> tuple:
        """The starts_group flags an AddLink below the cursor may take (empty: none is legal).
        The rule reads no boxes, so hot_core.space.uniform counts with it too."""
        if cgroup >= 0:
            depth_ok = g_min is None or cdepth + 1 <= g_min + self.delta
            return (False,) if depth_ok and remaining - 1 >= missing else ()
        flags = []
        # A new group root: only outside groups, while groups are missing.
        if missing >= 1:
            flags.append(True)
        # A plain connector outside groups must later carry a group root below it.
        if missing >= 1 and remaining - 1 >= missing:
            flags.append(False)
        return tuple(flags)

    def end_child(self, state):
        """The state after End, or None where End is illegal (cheap: no AddLink is enumerated)."""
        if state[0] == "T":
            return None
        mode, n_links, bodies, stack, groups = state
        cbox, cdepth, cgroup, croots, cleaf, cdesc = stack[-1]
        if len(stack) == 1:
            if len(groups) == self.n_groups and n_links > 0:
                heads = tuple(b >> 4 for b in bodies)  # sorted, since records sort by box first
                if self.tg.one_piece and not self.one_piece(cbox, heads):
                    return None
                leaves = tuple(tuple(b >> 4 for b in bodies if (b >> 1) & 7 == i + 1 and b & 1)
                               for i in range(len(groups)))
                return ("T", mode, heads, leaves)
            return None
        if cleaf:
            if cgroup < 0:
                return None  # a leaf outside every group can never be completed
            root, g_min, g_max = groups[cgroup]
            lo = cdepth if g_min is None else min(g_min, cdepth)
            hi = cdepth if g_max is None else max(g_max, cdepth)
            if hi - lo > self.delta:
                return None
            groups = groups[:cgroup] + ((root, lo, hi),) + groups[cgroup + 1:]
        return (mode, n_links, bodies, stack[:-1], groups)

    def one_piece(self, handle: int, heads) -> bool:
        """Do the handle and the head boxes form one piece, joined wherever two share a face
        with positive area (the weld a printed tool needs)? A panel butt-joined on a panel's
        edge meets it along a seam line only: it is part of the piece only where another part
        holds it by a face (the reference scoop's side walls stand on its floor). The one rule
        of End that reads boxes besides the overlap test; hot_core.validate checks the same."""
        boxes = [self.boxes[handle]] + [self.boxes[b] for b in heads]
        n = len(boxes)
        piece, stack = {0}, [0]
        while stack:
            a = boxes[stack.pop()]
            for j in range(n):
                if j not in piece and _face_contact(a, boxes[j]):
                    piece.add(j)
                    stack.append(j)
        return len(piece) == n

    def structure_key(self, structure: dict) -> str:
        """The stable key of the terminal a Design structure builds: equal for physically equal tools."""
        _, _, state = self.actions_from_structure(structure)
        return self.stable_key(state)

    def stable_key(self, state) -> str:
        """A process-independent name of a state (box ids replaced by coordinates), as hex."""
        import hashlib
        boxes = self.boxes
        if state[0] == "T":
            _, mode, heads, leaves = state
            text = repr(("T", mode, sorted(boxes[b] for b in heads),
                         [sorted(boxes[b] for b in g) for g in leaves]))
        else:
            mode, n, bodies, stack, groups = state
            text = repr((mode, n, sorted((boxes[b >> 4], b & 15) for b in bodies),
                         [(boxes[e[0]], *e[1:5], self._desc_key(e[5])) for e in stack],
                         [(boxes[r], lo, hi) for r, lo, hi in groups]))
        return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()

    def _desc_key(self, desc: int):
        return self._desc_keys[desc]

    def apply(self, state, action):
        for act, child in self.transitions(state, only=action):
            if act == action:
                return child
        raise ValueError(f"action {action} is not legal here")

    # -- actions, structures -------------------------------------------------------

    def cursor_asset(self, state) -> tuple[int, int, frozenset]:
        """(asset idx, rotation, occupied out-docks) of a representative cursor body."""
        return self._desc_rep[state[3][-1][5]]

    def label(self, state, action) -> Label:
        a_idx, _, _ = self.cursor_asset(state)
        return self.candidates(a_idx, action[1])[action[2]].label

    def reuses_face(self, state, action) -> bool:
        """AddLink on a face of the cursor that already carries one of its children."""
        a_idx, _, occupied = self.cursor_asset(state)
        docks = self.assets[a_idx].out_docks
        return docks[action[1]].face in {docks[i].face for i in occupied}

    # Merged states keep one representative body per port descriptor (see _canonical_rep),
    # so action indices name the representative's ports. A Design, though, names docks of
    # the *actual* bodies, whose rotation can differ from the representative's. The two
    # translations below track each body's actual (asset, rotation) beside the key-state
    # and match ports by their handle-frame descriptor entry and children by their box.

    def _rep_child(self, a_idx, rot, port, cand_idx):
        a, crot, off, half, ci, occ = self.world_candidates(a_idx, rot, port)[cand_idx]
        return off, half, self.port_descriptor(a, crot, occ)

    def _match_child(self, a_idx, rot, port, off, half, desc):
        """Index of the candidate on (a_idx, rot, port) that lands at off/half, preferring the same ports."""
        fallback = None
        for a, crot, o, h, ci, occ in self.world_candidates(a_idx, rot, port):
            if o == off and h == half:
                if self.port_descriptor(a, crot, occ) == desc:
                    return ci
                if fallback is None:
                    fallback = ci
        return fallback

    def _map_port(self, a_idx, r_from, port, r_to):
        entry = self._port_entries(a_idx, r_from)[port]
        try:
            return self._port_entries(a_idx, r_to).index(entry)
        except ValueError:
            return None

    def structure(self, mode: str, actions) -> dict:
        """The JSON structure (links in construction order, groups) of an action sequence from a mode node."""
        state = self.initial_state(mode)
        links, stack_ids, groups, actual = [], [0], [], [(0, IDENTITY)]
        leaf_of = {}
        for n, action in enumerate(actions):
            if action[0] == "add":
                parent = stack_ids[-1]
                a_idx, r_act = actual[parent]
                _, r_rep, _ = self.cursor_asset(state)
                port = self._map_port(a_idx, r_rep, action[1], r_act)
                ci = None if port is None else self._match_child(a_idx, r_act, port, *self._rep_child(a_idx, r_rep, action[1], action[2]))
                if ci is None:
                    raise ValueError(f"action {n}: no actual placement matches the merged state's")
                cand = self.candidates(a_idx, port)[ci]
                l = cand.label
                body = len(links) + 1
                group = len(groups) if action[3] else leaf_of.get(parent, (None,))[0]
                if action[3]:
                    groups.append({"label": self.tg.functions[len(groups)], "root": body, "leaves": []})
                links.append({"asset": l.asset, "parent": parent, "parent_face": l.parent_face,
                              "parent_dock": l.parent_dock, "child_face": l.child_face,
                              "child_dock": l.child_dock, "facing": l.facing, "starts_group": bool(action[3])})
                actual.append((self._asset_idx[cand.asset], ROT_MUL[r_act][cand.rot]))
                leaf_of[body] = (group, True)
                if parent in leaf_of:
                    leaf_of[parent] = (leaf_of[parent][0], False)
                stack_ids.append(body)
            else:
                stack_ids.pop()
            state = self.apply(state, action)
        for body, (group, leaf) in sorted(leaf_of.items()):
            if leaf and group is not None:
                groups[group]["leaves"].append(body)
        return {"rotation_mode": mode, "links": links, "groups": groups}

    def realize(self, target, prefer=(), max_steps: int = 4000) -> dict:
        """A structure whose actual bodies build the terminal `target` (a terminal key-state).

        Tries the action path `prefer` first; where a merged state's representative has no
        actual counterpart (rare: merged ports that differ only in a dock's in-plane turn),
        searches the other construction orders of the same boxes, at most `max_steps`
        transitions of them (the orders of four panels run to hundreds of thousands; a
        terminal none of the first few thousand builds is taken as unrealizable).
        """
        mode = target[1]
        if prefer:
            # only a path that ends at the target stands for it: a node reached without a
            # path of its own (a searcher's mode twin) has none, and the empty path would
            # give a structure with no links at all
            try:
                state = self.initial_state(mode)
                for action in prefer:
                    state = self.apply(state, action)
                if state == target:
                    return self.structure(mode, prefer)
            except ValueError:
                pass
        boxes = set(target[2])
        found = []
        steps = [0]

        def dfs(state, actions):
            steps[0] += 1
            if steps[0] > max_steps:
                return False
            if state == target:
                try:
                    found.append(self.structure(mode, actions))
                    return True
                except ValueError:
                    return False
            if state[0] == "T":
                return False
            for action, child in self.transitions(state):
                if action[0] == "add" and child[3][-1][0] not in boxes:
                    continue
                if dfs(child, actions + [action]):
                    return True
            return False

        if not dfs(self.initial_state(mode), []):
            raise ValueError("no construction of this terminal has actual docks for every link")
        return found[0]

    def actions_from_structure(self, structure: dict) -> tuple[str, list, object]:
        """Replay a structure's links depth-first: (mode, actions, terminal state). ValueError names the bad link."""
        mode = structure.get("rotation_mode")
        if mode not in self.tg.rotation_modes:
            raise ValueError(f"rotation_mode {mode!r} is not one of {self.tg.rotation_modes}")
        links = structure.get("links") or []
        state = self.initial_state(mode)
        stack_ids, actions, actual = [0], [], [(0, IDENTITY)]
        used = [set()]

        def step(action):
            nonlocal state
            state = self.apply(state, action)
            actions.append(action)

        for n, link in enumerate(links, start=1):
            parent = int(link["parent"])
            try:
                while stack_ids[-1] != parent:
                    step(("end",))
                    stack_ids.pop()
            except (IndexError, ValueError):
                raise ValueError(f"link {n}: parent {parent} is not on the construction stack "
                                 "(links must be listed depth-first)") from None
            a_idx, r_act = actual[parent]
            asset = self.assets[a_idx]
            port = next((i for i, p in enumerate(asset.out_docks)
                         if p.face == link["parent_face"] and p.id == link["parent_dock"]), None)
            if port is None or port in used[parent]:
                raise ValueError(f"link {n}: {asset.name} has no free out-dock face {link['parent_face']} id {link['parent_dock']}")
            want = Label(link["asset"], link["parent_face"], link["parent_dock"], link["child_face"],
                         link["child_dock"], link["facing"])
            ci = next((i for i, c in enumerate(self.candidates(a_idx, port))
                       if self._same_placement(a_idx, port, c, want)), None)
            if ci is None:
                raise ValueError(f"link {n}: {want} is not a placement the grammar offers")
            cand = self.candidates(a_idx, port)[ci]
            _, r_rep, _ = self.cursor_asset(state)
            rep_port = self._map_port(a_idx, r_act, port, r_rep)
            rep_ci = None if rep_port is None else self._match_child(a_idx, r_rep, rep_port, *self._rep_child(a_idx, r_act, port, ci))
            if rep_ci is None:
                raise ValueError(f"link {n}: {want} has no counterpart in the canonical state")
            try:
                step(("add", rep_port, rep_ci, bool(link.get("starts_group", False))))
            except ValueError:
                raise ValueError(f"link {n}: illegal here (overlap, group or count rule)") from None
            used[parent].add(port)
            used.append(set())
            actual.append((self._asset_idx[cand.asset], ROT_MUL[r_act][cand.rot]))
            stack_ids.append(n)
        try:
            while len(stack_ids) > 1:
                step(("end",))
                stack_ids.pop()
            step(("end",))
        except ValueError:
            raise ValueError("the structure does not complete: a leaf outside every group, "
                             "a wrong number of groups, or leaf depths beyond the task's delta") from None
        return mode, actions, state

    def _same_placement(self, parent_idx, port_idx, cand, want: Label) -> bool:
        """True if `want` lands exactly where `cand` does (a label removed by deduplication maps to the kept one)."""
        if cand.label == want:
            return True
        if cand.asset != want.asset:
            return False
        child = self.lib.assets[want.asset]
        parent = self.assets[parent_idx]
        cport = next((p for p in child.in_docks if p.face == want.child_face and p.id == want.child_dock), None)
        if cport is None:
            return False
        pport = parent.out_docks[port_idx]
        if not _joint_family(pport, cport) and want.facing not in cport.facings:
            return False
        rot, offset = _place(parent, pport, child, cport, want.facing)
        occ = frozenset(i for i, p in enumerate(child.out_docks) if p.face == cport.face and p.id == cport.id)
        c_idx = self._asset_idx[want.asset]
        return (offset == cand.offset and _abs_half(rot, child.half) == _abs_half(cand.rot, child.half)
                and self.port_descriptor(c_idx, rot, occ) == self.port_descriptor(c_idx, cand.rot, cand.occupied_own))
