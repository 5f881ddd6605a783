"""Geometric outcome oracles: milestones and success read off a terminal's actual boxes.

A terminal key names what the simulator would build: the rotation mode, every
head body as an axis-aligned box in the handle frame, and the leaf boxes of
each function group (the function markers sit on them). The oracles here read
only that geometry (`TerminalGeometry.of`), never the DAG path or the order in
which the boxes were added, so two construction orders of one tool always get
the same outcome, and evidence about "a box here" is the only thing a searcher
can learn from.

Each task needs a feature the task itself needs (config/oracles.yaml, metres,
handle frame: the handle runs along y, its head end at y = -half length):
  torque_bolt: a jaw slot straddling the bolt head on the roll axis, clear of
    the head and of the wall; stages align (a box near the head), engage (one
    jaw flush beside it), turn (both jaws, a function leaf on a jaw, roll mode).
  sweep_balls: a flat pushing face at ball height, centred, across both balls;
    stages sweep (a face at ball height one ball wide), contain (wide and
    centred), hold (a lip standing proud at each end of the face, a function
    leaf on a lip, pitch mode).
  scoop_balls: a cavity that holds two balls. The tool hangs head down (-y is world down),
    sweeps toward -x and lifts: stages approach (a floor thin enough to slide between a
    floating ball and the pool's floor, the tool's lowest box, a ball wide), sweep (the floor
    with a back wall on its +x side, the two enclosing both balls' width along z and a ball's
    depth along x), lift (side walls on both z edges, the cavity's mouth free of boxes and of
    the handle, a function leaf on a cavity box, pitch mode).
  hammer_extract_nail: a striking face plus a claw slot. Stages hammer_contact (the hammer
    group's single leaf, mounted on a side of the handle, shows its opposite face, one a roll
    within the task's bound turns down, clear in front, half the cap wide), nail_down (the face
    covers the cap), transfer (the extract group's two leaves leave a gap that takes the
    4 mm shank with its play), engage (a claw: the gap across the roll axis, the prongs thin
    enough for the hook zone under the cap, their cap-side ends flush and turnable up, the slot
    open toward the transfer's motion with room for the cap), extract (roll mode).
Every coordinate is derived from the task YAML's mount and scene (config/oracles.yaml says
how, task by task).
Milestones are partial versions of the feature, progress within the first
unpassed stage is a continuous closeness to the next one, and the rotation
mode gates only the last stage (a wrong axis still reaches and engages).

Noise (per terminal, fixed by a hash of the oracle seed and the terminal's
stable id, so one terminal always returns one outcome): invalid evaluations,
infeasible ones, milestone drops and rises, and Gaussian progress noise. A
success is never hidden by noise, so the success count is exact (`census`: over
every terminal of a swept space; on the 4-head spaces, which cannot be swept, by a
depth-first enumeration of the canonical DAG pruned to the states that can still become a
success, `dfs_census`). A space that cannot be swept has an estimated terminal count
(`terminal_count`, config/oracles.yaml terminal_estimates): the density and random search's
median carry its uncertainty, the success count does not.
"""
from __future__ import annotations

import hashlib
import json
import time

import numpy as np

from hot_core.search.categories import Outcome
from hot_core.search.config import oracle_config

Y = 1


class TerminalGeometry:
    """Head boxes (lo, hi: (k, 3) arrays, metres, handle frame), the leaf mask of each
    function group and the rotation mode of one terminal."""
    __slots__ = ("mode", "lo", "hi", "leaves")

    def __init__(self, mode, lo, hi, leaves):
        self.mode, self.lo, self.hi, self.leaves = mode, lo, hi, leaves

    @classmethod
    def of(cls, space, terminal) -> "TerminalGeometry":
        """From the terminal's key: ("T", mode, head box ids, leaf box ids per group)."""
        g = space.grammar
        _, mode, heads, groups = terminal.key
        q = g.lib.quantum_m
        b = np.array([g.boxes[i] for i in heads], float).reshape(-1, 6) * q
        leaves = np.array([[h in set(grp) for h in heads] for grp in groups], bool).reshape(len(groups), len(heads))
        return cls(mode, b[:, :3], b[:, 3:], leaves)


# -- box helpers ----------------------------------------------------------------

def _overlap_len(lo, hi, a, b):
    """Overlap length of each box's [lo, hi] with [a, b] (negative: gap)."""
    return np.minimum(hi, b) - np.maximum(lo, a)


def _box_distance(lo, hi, clo, chi):
    """Euclidean distance from each box to the box [clo, chi] (0 when they touch or overlap)."""
    d = np.maximum(0.0, np.maximum(clo - hi, lo - chi))
    return np.sqrt((d * d).sum(axis=1))


def _overlaps(lo, hi, clo, chi):
    return np.all((np.minimum(hi, chi) - np.maximum(lo, clo)) > 1e-12, axis=1)


def _clip01(x):
    return float(min(max(x, 0.0), 1.0))


# -- task features ----------------------------------------------------------------

def torque_bolt(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage)."""
    centre, h = np.asarray(c["bolt_centre"], float), float(c["bolt_half"])
    hlo, hhi = centre - h, centre + h
    lo, hi = g.lo, g.hi
    scale = float(c["progress_scale"])
    if _overlaps(lo, hi, hlo, hhi).any() or (lo[:, Y] < float(c["wall_y"])).any():
        return 0, 0.0                              # the tool hits the bolt head or the wall
    dist = float(_box_distance(lo, hi, hlo, hhi).min())
    if dist > float(c["align_distance"]):
        return 0, _clip01(1.0 - (dist - float(c["align_distance"])) / scale)
    depth = _overlap_len(lo[:, Y], hi[:, Y], hlo[Y], hhi[Y])
    clr = float(c["jaw_clearance"])
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    best_face, best_other, both = np.inf, None, False
    for a, b in ((0, 2), (2, 0)):
        cover = (lo[:, b] <= hlo[b]) & (hi[:, b] >= hhi[b]) & (depth >= float(c["jaw_depth"]))
        gap_m = np.where(cover & (hi[:, a] <= hlo[a]), hlo[a] - hi[:, a], np.inf)   # jaw on the - side
        gap_p = np.where(cover & (lo[:, a] >= hhi[a]), lo[:, a] - hhi[a], np.inf)   # jaw on the + side
        jm, jp = gap_m <= clr, gap_p <= clr
        best_face = min(best_face, float(gap_m.min()), float(gap_p.min()))
        if jm.any() and jp.any() and (leaf[jm].any() or leaf[jp].any()):
            both = True
        elif jm.any() or jp.any():
            other = float((gap_p if jm.any() else gap_m).min())
            best_other = other if best_other is None else min(best_other, other)
    if both:
        return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
    if best_other is not None:                     # engaged on one side
        return 2, (_clip01(1.0 - (best_other - clr) / scale) if np.isfinite(best_other) else 0.0)
    return 1, (_clip01(1.0 - (best_face - clr) / scale) if np.isfinite(best_face) else 0.0)


def sweep_balls(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage)."""
    lo, hi = g.lo, g.hi
    scale, yb = float(c["progress_scale"]), float(c["ball_height_y"])
    if (lo[:, Y] < float(c["ground_y"])).any():
        return 0, 0.0                              # the tool digs into the table
    at_height = (lo[:, Y] <= yb) & (hi[:, Y] >= yb)
    if not at_height.any():
        gap = float(np.min(lo[:, Y] - yb))
        return 0, _clip01(1.0 - gap / scale)
    a, b = 0, 2                                    # push along x, the balls side by side along z
    width = np.where(at_height, hi[:, b] - lo[:, b], 0.0)
    if width.max() < float(c["face_width_min"]):
        return 0, _clip01(width.max() / float(c["face_width_min"]))
    half = 0.5 * float(c["face_width"])
    covers = at_height & (lo[:, b] <= -half) & (hi[:, b] >= half)
    if not covers.any():
        reach = np.where(at_height, np.minimum(hi[:, b], half) - np.maximum(lo[:, b], -half), 0.0)
        return 1, _clip01(float(reach.max()) / (2 * half))
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    lip, tol = float(c["lip_depth"]), float(c["lip_tolerance"])
    best = 0.0
    for f in np.flatnonzero(covers):
        for sign in (-1.0, 1.0):                   # the face pushing toward -x or +x
            face = lo[f, a] if sign < 0 else hi[f, a]
            proud = (face - lo[:, a]) if sign < 0 else (hi[:, a] - face)
            ok = at_height & (proud >= lip)
            lip_p = ok & (lo[:, b] >= half - tol) & (lo[:, b] <= hi[f, b])
            lip_m = ok & (hi[:, b] <= -half + tol) & (hi[:, b] >= lo[f, b])
            if lip_p.any() and lip_m.any() and (leaf[lip_p].any() or leaf[lip_m].any()):
                return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
            best = max(best, 0.5 * float(lip_p.any()) + 0.5 * float(lip_m.any()),
                       _clip01(float(proud[at_height].max()) / lip) * 0.5)
    return 2, min(best, 0.999)



# the handle itself (a 9 mm cylinder's box, 80 mm along y, centred at the origin): a cavity,
# a slot or the room a cap needs must be free of it too
def _handle_box(c):
    h = np.asarray(c["handle_half"], float)
    return -h, h


def _free(lo, hi, rlo, rhi, c, skip=()):
    """No head box (but those in `skip`) and not the handle inside the region [rlo, rhi]."""
    if np.any(rhi - rlo <= 1e-12):
        return True
    inside = _overlaps(lo, hi, rlo, rhi)
    if len(skip):
        inside[list(skip)] = False
    hlo, hhi = _handle_box(c)
    return not inside.any() and not _overlaps(hlo[None], hhi[None], rlo, rhi)[0]


X, Z = 0, 2


def scoop_floors(lo, hi, c):
    """Indices of boxes that can be the scoop's floor: thin along y (it slides between a floating
    ball and the pool's floor), the lowest box of the tool, at least one ball wide both ways."""
    t = hi[:, Y] - lo[:, Y]
    d = 2.0 * float(c["ball_radius"])
    lowest = lo[:, Y] <= lo[:, Y].min() + 1e-9
    ok = (t <= float(c["floor_thickness_max"]) + 1e-9) & lowest
    return ok, ok & (hi[:, X] - lo[:, X] >= d - 1e-9) & (hi[:, Z] - lo[:, Z] >= d - 1e-9)


def scoop_balls(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage). Handle frame: the tool hangs
    head down (world z = y + mount), the sweep runs toward -x, the balls lie side by side along z.
    approach: a floor (scoop_floors); sweep: a floor with a back wall on its +x side, standing
    wall_height proud of it, the two enclosing cavity_width along z and cavity_depth along x;
    lift: side walls on both z edges as well (the cavity [x0, x1] x [y0, ...] x [z0, z1]: floor
    top y0, back wall at x1, side walls' inner faces z0, z1, its front edge x0), its mouth (the
    cavity and everything in front of it, a ball diameter high) free of boxes and of the handle,
    a function leaf on one of the four boxes, pitch mode. Walls may stand wall_gap off the
    floor's edges (a 5 mm ball cannot pass a 2 mm gap)."""
    lo, hi = g.lo, g.hi
    r, gap = float(c["ball_radius"]), float(c["wall_gap"])
    W, D, h = float(c["cavity_width"]), float(c["cavity_depth"]), float(c["wall_height"])
    thin, floors = scoop_floors(lo, hi, c)
    if not floors.any():
        if not thin.any():
            t = float(np.min((hi[:, Y] - lo[:, Y])[lo[:, Y] <= lo[:, Y].min() + 1e-9]))
            return 0, _clip01(0.5 * float(c["floor_thickness_max"]) / t)
        w = np.minimum(hi[:, X] - lo[:, X], hi[:, Z] - lo[:, Z])[thin]
        return 0, _clip01(0.5 + 0.5 * float(w.max()) / (2 * r))
    n = len(lo)
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(n, bool)
    best2, best3 = 0.0, 0.0
    for f in np.flatnonzero(floors):
        y0 = hi[f, Y]
        rises = (lo[:, Y] <= y0 + gap + 1e-9) & (hi[:, Y] >= y0 + h - 1e-9)   # wall-like near this floor
        rises[f] = False
        for b in np.flatnonzero(rises):          # back wall: its -x face closes the cavity at x1
            x1 = lo[b, X]
            if hi[f, X] < x1 - gap - 1e-9:
                continue
            width = min(hi[b, Z], hi[f, Z] + gap) - max(lo[b, Z], lo[f, Z] - gap)
            depth = x1 - lo[f, X]
            if width < W - 1e-9 or depth < D - 1e-9:
                best2 = max(best2, 0.5 * _clip01(width / W) + 0.5 * _clip01(depth / D))
                continue
            best2 = 1.0
            for sm in np.flatnonzero(rises):     # side walls: the cavity's z edges
                for sp in np.flatnonzero(rises):
                    if len({f, b, sm, sp}) < 4:
                        continue
                    z0, z1 = hi[sm, Z], lo[sp, Z]
                    x0 = max(lo[f, X], lo[sm, X], lo[sp, X])
                    ok = [z1 - z0 >= W - 1e-9, x1 - x0 >= D - 1e-9,
                          lo[f, Z] <= z0 + gap + 1e-9, hi[f, Z] >= z1 - gap - 1e-9,
                          lo[b, Z] <= z0 + gap + 1e-9, hi[b, Z] >= z1 - gap - 1e-9,
                          hi[sm, X] >= x1 - gap - 1e-9, hi[sp, X] >= x1 - gap - 1e-9]
                    if not all(ok):
                        best3 = max(best3, 0.25 + 0.25 * sum(ok) / len(ok))
                        continue
                    mouth = _free(lo, hi, np.array([-np.inf, y0, z0]), np.array([x1, y0 + 2 * r, z1]), c)
                    if mouth and leaf[[f, b, sm, sp]].any():
                        return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
                    best3 = max(best3, 0.75)
    if best2 < 1.0:
        return 1, min(best2, 0.999)
    return 2, min(best3, 0.999)


def _direction(text: str):
    """'+x', '-z', ... -> (axis, sign)."""
    return "xyz".index(text[1]), (1.0 if text[0] == "+" else -1.0)


def _touches_handle(lo, hi, i, c):
    """(axis, sign) for box i mounted on the handle's side face along axis x or z, on its `sign`
    side (its face opposite the mount faces `sign`), or None."""
    hlo, hhi = _handle_box(c)
    e = 1e-9
    for a in (X, Z):
        t1, t2 = [k for k in range(3) if k != a]
        if not (lo[i, t1] < hhi[t1] - e and hi[i, t1] > hlo[t1] + e and lo[i, t2] < hhi[t2] - e and hi[i, t2] > hlo[t2] + e):
            continue
        if abs(lo[i, a] - hhi[a]) <= e:
            return a, 1.0                          # on the handle's + side: its + face is free
        if abs(hi[i, a] - hlo[a]) <= e:
            return a, -1.0
    return None


def hammer_face(g: TerminalGeometry, c: dict) -> float:
    """Width of the hammer's striking face, 0 when it has none: the hammer group has one leaf (a
    single leaf's marker sits on its face opposite its mount), mounted on a side of the handle
    (x or z: a roll turns the opposite face down; on the end cap it would face along the
    handle; strike_normals: the directions a roll within the task's bound turns down), and
    nothing of the tool within strike_clearance in front of that face."""
    lo, hi = g.lo, g.hi
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    if leaf.sum() != 1:
        return 0.0
    i = int(np.flatnonzero(leaf)[0])
    mount = _touches_handle(lo, hi, i, c)
    if mount is None:
        return 0.0
    a, sign = mount                              # the striking face: opposite the mount, facing `sign`
    if (a, sign) not in [_direction(d) for d in c["strike_normals"]]:
        return 0.0                               # no roll within the bound turns it down
    rlo, rhi = lo[i].copy(), hi[i].copy()
    clear = float(c["strike_clearance"])
    rlo[a], rhi[a] = (hi[i, a], hi[i, a] + clear) if sign > 0 else (lo[i, a] - clear, lo[i, a])
    if not _free(lo, hi, rlo, rhi, c):
        return 0.0
    t1, t2 = [k for k in range(3) if k != a]
    return float(min(hi[i, t1] - lo[i, t1], hi[i, t2] - lo[i, t2]))


def claw(g: TerminalGeometry, c: dict):
    """The extract group's leaves as a claw: (0 none, 1 a slot (transfer), 2 a claw (engage)),
    progress. transfer: exactly two leaves (the marker, the mean of their centres, is the slot's
    centre) facing each other across a gap gap_min..gap_max along a shank width at least, on an
    axis s. engage, for some shank direction n across the handle (x or z: a roll stands it up)
    and slot direction e (the third axis), s being claw_across (the roll axis: world x, across
    the cap's left and right parts): the prongs' cap-side ends flush within flush_tolerance,
    that side one of cap_sides (a roll within the bound turns it up) and the slot open toward
    the direction cap_sides names for it (world -y there, the transfer's motion), each at most 2 hook_depth thick
    along n (the marker within hook_depth under the cap: the task's hook zone); the shank's axis
    p, just inside the slot's open end (shank_width / 2) and at most hook_reach beyond the
    marker along e (the hook zone), with cap_half of free slot behind it; nothing between the
    prongs nor beyond the open end, and the cap's room over the prongs' ends free."""
    lo, hi = g.lo, g.hi
    leaf = g.leaves[1] if len(g.leaves) > 1 else np.zeros(len(lo), bool)
    idx = np.flatnonzero(leaf)
    if len(idx) != 2:
        return 0, (0.5 if len(idx) > 2 else 0.0)
    a, b = int(idx[0]), int(idx[1])
    shank, gmin, gmax = float(c["shank_width"]), float(c["gap_min"]), float(c["gap_max"])
    flush, cap_half, cap_t = float(c["flush_tolerance"]), float(c["cap_half"]), float(c["cap_thickness"])
    hd, reach = float(c["hook_depth"]), float(c["hook_reach"])
    e_ = 1e-9
    best, stage = 0.0, 0
    across = "xyz".index(c["claw_across"])
    sides = {_direction(k): _direction(v) for k, v in c["cap_sides"].items()}
    for s in range(3):
        A, B = (a, b) if lo[b, s] >= hi[a, s] else (b, a)
        gap = lo[B, s] - hi[A, s]
        if gap < -e_:
            continue
        if gap < gmin - e_ or gap > gmax + e_:
            best = max(best, _clip01(1.0 - min(abs(gap - gmin), abs(gap - gmax)) / gmax))
            continue
        for n in range(3):
            if n == s:
                continue
            e = 3 - s - n
            e0, e1 = max(lo[A, e], lo[B, e]), min(hi[A, e], hi[B, e])
            n0, n1 = max(lo[A, n], lo[B, n]), min(hi[A, n], hi[B, n])
            if e1 - e0 < shank - e_ or n1 - n0 <= e_:
                continue
            stage = 1                                 # a slot: transfer
            if s != across or n == Y:
                best = max(best, 0.25)                # across the wrong axis: no roll brings it round
                continue
            sl, sh = np.zeros(3), np.zeros(3)
            sl[s], sh[s], sl[n], sh[n], sl[e], sh[e] = hi[A, s], lo[B, s], n0, n1, e0, e1
            checks = [max(hi[A, n] - lo[A, n], hi[B, n] - lo[B, n]) <= 2 * hd + e_,
                      _free(lo, hi, sl, sh, c)]
            emid = 0.25 * (lo[A, e] + hi[A, e] + lo[B, e] + hi[B, e])
            mid = 0.5 * (hi[A, s] + lo[B, s])
            fits = False
            for cap_side in (1.0, -1.0):
                ends = (hi[A, n], hi[B, n]) if cap_side > 0 else (lo[A, n], lo[B, n])
                if abs(ends[0] - ends[1]) > flush + e_ or (n, cap_side) not in sides:
                    continue
                t = max(ends) if cap_side > 0 else min(ends)
                e_axis, out = sides[(n, cap_side)]    # the open end, toward the transfer's motion
                if e_axis == e:
                    tip = e1 if out > 0 else e0
                    p = out * min(out * (tip - out * shank / 2), out * emid + reach)
                    if out * (p - (e0 if out > 0 else e1)) < cap_half - e_:
                        continue                      # material between the prongs under the cap
                    ol, oh = sl.copy(), sh.copy()
                    ol[e], oh[e] = (tip, p + cap_half) if out > 0 else (p - cap_half, tip)
                    cl, ch = np.zeros(3), np.zeros(3)
                    cl[s], ch[s] = mid - cap_half, mid + cap_half
                    cl[e], ch[e] = p - cap_half, p + cap_half
                    cl[n], ch[n] = (t, t + cap_t) if cap_side > 0 else (t - cap_t, t)
                    if _free(lo, hi, ol, oh, c) and _free(lo, hi, cl, ch, c):
                        fits = True
            checks.append(fits)
            if all(checks):
                return 2, 1.0
            best = max(best, 0.25 + 0.75 * sum(checks) / (len(checks) + 1))
    return stage, min(best, 0.999)


def hammer_extract_nail(g: TerminalGeometry, c: dict):
    """(stages passed of 5, progress). hammer_contact: a striking face (hammer_face) at least
    strike_width_min wide; nail_down: it covers the down-nail's cap (cap_width); transfer and
    engage: the extract group's claw (claw); extract: roll mode."""
    w = hammer_face(g, c)
    if w < float(c["strike_width_min"]) - 1e-9:
        return 0, _clip01(w / float(c["strike_width_min"]))
    if w < float(c["cap_width"]) - 1e-9:
        return 1, _clip01(w / float(c["cap_width"]))
    st, prog = claw(g, c)
    if st < 2:
        return 2 + st, min(prog, 0.999)
    return (5, 1.0) if g.mode == c["mode"] else (4, 0.999)

FEATURES = {"torque_bolt": torque_bolt, "sweep_balls": sweep_balls,
            "scoop_balls": scoop_balls, "hammer_extract_nail": hammer_extract_nail}


# -- noise and the oracle ----------------------------------------------------------

def _units(seed: int, text: str, n: int = 4) -> list[float]:
    h = hashlib.sha256(f"{seed}:{text}".encode()).digest()
    return [int.from_bytes(h[8 * i: 8 * i + 8], "little") / 2.0 ** 64 for i in range(n)]


class GeometricOracle:
    """Outcome of a terminal from its geometry (see the module docstring)."""

    def __init__(self, space, seed: int, stages: int, task: str | None = None, config=None):
        self.space, self.seed, self.stages = space, int(seed), int(stages)
        self.task = task or space.task
        cfg = oracle_config(config)
        if self.task not in cfg["tasks"] or self.task not in FEATURES:
            raise ValueError(f"no geometric oracle for task {self.task!r}")
        self.feature_cfg = cfg["tasks"][self.task]
        self.noise = cfg["noise"]
        self.feature = FEATURES[self.task]
        if int(self.feature_cfg["stages"]) != self.stages:
            raise ValueError(f"{self.task}: the oracle has {self.feature_cfg['stages']} stages, the search {stages}")
        self.calls = 0
        self._census = None

    def census(self) -> dict:
        if self._census is None:
            self._census = census(self.space, self.task)
        return self._census

    @property
    def successes(self) -> int:
        return int(self.census()["successes"])

    @property
    def terminals(self) -> int:
        return int(self.census()["terminals"])

    def geometry_outcome(self, geom: TerminalGeometry):
        """(milestones, progress) without noise; milestones == stages is a success."""
        return self.feature(geom, self.feature_cfg)

    def __call__(self, terminal) -> Outcome:
        self.calls += 1
        ms, prog = self.geometry_outcome(TerminalGeometry.of(self.space, terminal))
        if ms >= self.stages:
            return Outcome(self.stages, 1.0, True, True, True)
        nz = self.noise
        u_fail, u_ms, u_p1, u_p2 = _units(self.seed, self.space.stable_id(terminal))
        if u_fail < float(nz["invalid_rate"]):
            return Outcome(0, 0.0, False, False, True)
        if u_fail < float(nz["invalid_rate"]) + float(nz["infeasible_rate"]):
            return Outcome(0, 0.0, False, True, False)
        if u_ms < float(nz["milestone_drop_rate"]) and ms > 0:
            ms, prog = ms - 1, 0.999
        elif u_ms > 1.0 - float(nz["milestone_rise_rate"]) and ms < self.stages - 1:
            ms, prog = ms + 1, 0.0
        # Box-Muller from two hashed uniforms
        z = np.sqrt(-2.0 * np.log(max(u_p1, 1e-300))) * np.cos(2 * np.pi * u_p2)
        prog = _clip01(prog + float(nz["progress_sigma"]) * z)
        return Outcome(int(ms), min(prog, 0.999), False, True, True)


# -- census: the exact success count -------------------------------------------------------

def terminal_count(space, task: str | None = None, config=None) -> dict:
    """The space's terminal count (all rotation modes), from one place: exact for a swept space,
    else config/oracles.yaml `terminal_estimates` (only for the task's own grammar).
    {terminals, stderr, exact, source}."""
    from hot_core.grammar import grammar_for
    from hot_core.space import space_fingerprint
    task = task or space.task
    if space.sweepable:
        return {"terminals": int(space.terminal_count()), "stderr": 0, "exact": True,
                "source": "exact sweep (hot space)"}
    est = (oracle_config(config).get("terminal_estimates") or {}).get(task)
    if est is None:
        raise ValueError(f"{task}: the space is too large to sweep and config/oracles.yaml has no "
                         "terminal_estimates entry for it")
    if space_fingerprint(space.grammar) != space_fingerprint(grammar_for(task)):
        raise ValueError(f"{task}: terminal_estimates holds the task grammar's count, not this space's")
    return {"terminals": int(est["terminals"]), "stderr": int(est.get("stderr", 0)), "exact": False,
            "source": str(est.get("source", "config/oracles.yaml terminal_estimates"))}


def census(space, task: str | None = None, config=None) -> dict:
    """The exact success count of the noiseless feature over the space's terminals, cached per
    space and oracle settings (hot_core.space.cache_dir). A swept space: every terminal through
    the feature (with the share of terminals at each milestone count); a larger one: the pruned
    depth-first enumeration (dfs_census), which finds every success without visiting every
    terminal (no histogram). `terminals` comes from terminal_count (an estimate for a space
    that cannot be swept; the success count stays exact)."""
    from hot_core.space import cache_dir, space_fingerprint
    task = task or space.task
    cfg = oracle_config(config)["tasks"][task]
    tag = hashlib.sha256(json.dumps([space_fingerprint(space.grammar), task, cfg], sort_keys=True).encode())
    path = cache_dir() / f"oracle-census-{tag.hexdigest()[:16]}.json"
    if path.is_file():
        out = json.loads(path.read_text())
    elif space.sweepable:
        out = _sweep_census(space, task, cfg)
    else:
        out = dfs_census(space, task, prune=True, config=config)
        out["per_mode_successes"] = {m: (out["successes"] if m == out["mode"] else 0) for m in space.grammar.tg.rotation_modes}
    if not path.is_file():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(out))
    if "milestone_histogram" not in out or not space.sweepable:
        tc = terminal_count(space, task, config)
        out = dict(out, terminals=tc["terminals"], terminals_stderr=tc["stderr"], terminals_exact=tc["exact"],
                   terminals_source=tc["source"], density=out["successes"] / tc["terminals"])
    return out


def _sweep_census(space, task, cfg) -> dict:
    """Every terminal of a swept space through the noiseless feature: the exact success count
    and the share of terminals at each milestone count. The rotation mode only gates the last
    stage, so one mode's geometry is read once and scored for each mode."""
    from hot_core.space import decode_action
    c, g = space.count(), space.grammar
    feature, stages = FEATURES[task], int(cfg["stages"])
    mode_node = space.children(space.root)[0].child
    q = g.lib.quantum_m
    hist = {m: [0] * (stages + 1) for m in g.tg.rotation_modes}
    for i in range(c.per_mode["terminals"]):
        s = mode_node.state
        for code in c.terminal_path(i):
            s = g.apply(s, decode_action(code))
        _, _, heads, groups = s
        b = np.array([g.boxes[h] for h in heads], float) * q
        leaves = np.array([[h in set(grp) for h in heads] for grp in groups], bool)
        for m in hist:
            ms, _ = feature(TerminalGeometry(m, b[:, :3], b[:, 3:], leaves), cfg)
            hist[m][ms] += 1
    total = [sum(h[k] for h in hist.values()) for k in range(stages + 1)]
    return {"task": task, "terminals": int(c.terminals), "successes": int(total[stages]),
            "density": total[stages] / c.terminals, "milestone_histogram": total,
            "per_mode_successes": {m: h[stages] for m, h in hist.items()}, "method": "sweep"}


# -- census of a space too large to sweep: a pruned depth-first enumeration -------------------
# A success of scoop_balls or hammer_extract_nail needs every head box the 4-head grammar allows
# in a role of the feature, so a construction state with a box that can play no role (or more
# boxes of a kind than the feature has places for) cannot become a success: bodies are never
# removed, a body's group never changes and a group's leaf count never falls. The census walks
# the canonical DAG (Grammar.transitions) depth-first from the task mode's node, enters only
# states that pass the task's test below, scores every distinct terminal it reaches and counts
# the successes. Each test is a necessary condition of the feature's success, derived from it
# (tests/test_search_geometric.py checks that the pruned and the full enumeration find the same
# successes where both run).

def _state_boxes(g, state):
    """(lo, hi, group, leaf) of a partial state's head bodies (metres, handle frame)."""
    bodies = state[2]
    q = g.lib.quantum_m
    b = np.array([g.boxes[r >> 4] for r in bodies], float).reshape(-1, 6) * q
    grp = np.array([((r >> 1) & 7) - 1 for r in bodies], int)
    leaf = np.array([r & 1 for r in bodies], bool)
    return b[:, :3], b[:, 3:], grp, leaf


def _scoop_viable(g, state, c) -> bool:
    """Can this state still become a scoop_balls success? Its four roles (floor F, back wall B,
    side walls Sm, Sp) need four distinct boxes, and the grammar allows four heads: every box
    must take a role. Each box's role needs the extents the success conditions imply, and boxes
    in roles must stand as they imply towards each other (the floor lowest, every wall rising
    from its top, the back wall at least cavity_depth behind the floor's and walls' fronts, the
    side walls cavity_width apart)."""
    lo, hi, _, _ = _state_boxes(g, state)
    n = len(lo)
    if n > 4:
        return False
    gap, W, D, h = float(c["wall_gap"]), float(c["cavity_width"]), float(c["cavity_depth"]), float(c["wall_height"])
    d, tmax, e = 2.0 * float(c["ball_radius"]), float(c["floor_thickness_max"]), 1e-9
    ext = hi - lo
    capF = (ext[:, Y] <= tmax + e) & (ext[:, X] >= max(D - gap, d) - e) & (ext[:, Z] >= max(W - 2 * gap, d) - e)
    rise = ext[:, Y] >= h - gap - e
    capB = rise & (ext[:, Z] >= W - 2 * gap - e)
    capS = rise & (ext[:, X] >= D - gap - e)
    cap = {"F": capF, "B": capB, "Sm": capS, "Sp": capS}
    import itertools
    for roles in itertools.permutations(("F", "B", "Sm", "Sp"), n):
        if not all(cap[r][i] for i, r in enumerate(roles)):
            continue
        at = {r: i for i, r in enumerate(roles)}
        ok = True
        f = at.get("F")
        if f is not None:
            for i in range(n):
                if i != f and not (lo[i, Y] >= lo[f, Y] - e and lo[i, Y] <= hi[f, Y] + gap + e
                                   and hi[i, Y] >= hi[f, Y] + h - e):
                    ok = False
        b = at.get("B")
        if ok and f is not None and b is not None:
            ok = hi[f, X] >= lo[b, X] - gap - e and lo[b, X] - lo[f, X] >= D - e
        if ok and b is not None:
            for s in ("Sm", "Sp"):
                i = at.get(s)
                if i is not None and not (lo[i, X] <= lo[b, X] - D + e and hi[i, X] >= lo[b, X] - gap - e):
                    ok = False
        if ok and "Sm" in at and "Sp" in at:
            ok = lo[at["Sp"], Z] - hi[at["Sm"], Z] >= W - e
        if ok:
            return True
    return False


def _hammer_viable(g, state, c) -> bool:
    """Can this state still become a hammer_extract_nail success? A success has one leaf in the
    hammer group (its striking block) and two in the extract group (the prongs). Two leaves of a
    group hang from a group root that is no leaf, so the extract group has three bodies or more,
    the hammer group one or more, and with four heads at most: exactly one hammer body, exactly
    three extract bodies (a root and two prongs) and no body outside the groups. The hammer body
    is mounted on a side of the handle (hammer_face) and its face covers the cap: two extents
    (y and x or z) at least cap_width. A prong is at most 2 hook_depth thick along x or z."""
    lo, hi, grp, _ = _state_boxes(g, state)
    if (grp < 0).any() or (grp == 0).sum() > 1 or (grp == 1).sum() > 3:
        return False
    cw, hd, e = float(c["cap_width"]), float(c["hook_depth"]), 1e-9
    ext = hi - lo
    for i in np.flatnonzero(grp == 0):
        mount = _touches_handle(lo, hi, i, c)
        if not (ext[i, Y] >= cw - e and max(ext[i, X], ext[i, Z]) >= cw - e) or mount is None \
                or mount not in [_direction(d) for d in c["strike_normals"]]:
            return False
    if len(state[4]) > 1:
        root = g.boxes[state[4][1][0]]
        q = g.lib.quantum_m
        for i in np.flatnonzero(grp == 1):
            if np.allclose(np.r_[lo[i], hi[i]], np.asarray(root, float) * q):
                continue
            if min(ext[i, X], ext[i, Z]) > 2 * hd + e:
                return False
    return True


VIABLE = {"scoop_balls": _scoop_viable, "hammer_extract_nail": _hammer_viable}


def dfs_census(space, task: str | None = None, prune: bool = True, config=None, progress=None,
               collect: list | None = None, start=None) -> dict:
    """Successes among the terminals of the task mode's DAG, by a depth-first walk over
    distinct canonical states; with `prune`, only states the task's VIABLE test passes are
    entered (without it: every state, for spaces small enough). The rotation mode changes no
    geometry, so the walk runs in the task's mode (the only one where the last stage can
    succeed). Returns successes, the terminals scored, the states entered and pruned, and the
    milestone histogram of the terminals scored (all terminals of the mode only without prune).
    `collect`: a list that receives the TerminalGeometry of every success; `start`: a partial
    state whose sub-DAG alone is walked (tests)."""
    task = task or space.task
    cfg = oracle_config(config)["tasks"][task]
    g, feature, stages = space.grammar, FEATURES[task], int(cfg["stages"])
    viable = VIABLE.get(task) if prune else None
    if prune and viable is None:
        raise ValueError(f"{task}: no pruning test; use prune=False on a small space")
    mode = cfg["mode"] if cfg["mode"] in g.tg.rotation_modes else g.tg.rotation_modes[0]
    q = g.lib.quantum_m
    t0 = time.perf_counter()
    seen, terms = set(), set()
    stack = [g.initial_state(mode) if start is None else start]
    hist = [0] * (stages + 1)
    pruned = 0
    final_memo: dict = {}

    def _final_ok(state) -> bool:
        """A state with every head the grammar allows has its final boxes, groups and leaves
        (only End remains): it can become a success only if those already are one."""
        if state[1] < g.max_links:
            return True
        got = final_memo.get(state[2])
        if got is None:
            lo, hi, grp, leaf = _state_boxes(g, state)
            leaves = np.array([(grp == k) & leaf for k in range(len(state[4]))], bool).reshape(len(state[4]), len(lo))
            got = final_memo[state[2]] = feature(TerminalGeometry(mode, lo, hi, leaves), cfg)[0] >= stages
        return got

    while stack:
        state = stack.pop()
        for _, child in g.transitions(state):
            if child[0] == "T":
                if child in terms:
                    continue
                terms.add(child)
                _, m, heads, groups = child
                b = np.array([g.boxes[i] for i in heads], float).reshape(-1, 6) * q
                leaves = np.array([[i in set(grp) for i in heads] for grp in groups], bool).reshape(len(groups), len(heads))
                geom = TerminalGeometry(m, b[:, :3], b[:, 3:], leaves)
                ms, _ = feature(geom, cfg)
                hist[ms] += 1
                if collect is not None and ms >= stages:
                    collect.append(geom)
            elif child not in seen:
                seen.add(child)
                if viable is not None and not (viable(g, child, cfg) and _final_ok(child)):
                    pruned += 1
                    continue
                stack.append(child)
                if progress and len(seen) % 100000 == 0:
                    progress(len(seen), len(terms), hist[stages])
    return {"task": task, "mode": mode, "method": "pruned-dfs" if prune else "full-dfs",
            "successes": hist[stages], "terminals_scored": len(terms), "states_entered": len(seen) - pruned,
            "states_pruned": pruned, "milestone_histogram_scored": hist,
            "seconds": round(time.perf_counter() - t0, 1)}
