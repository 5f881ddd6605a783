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
The 4-head tasks (scoop_balls, hammer_extract_nail) have no oracle yet: their
spaces cannot be swept, so a feature's success density could not be measured.
Milestones are partial versions of the feature, progress within the first
unpassed stage is a continuous closeness to the next one, and the rotation
mode gates only the last stage (a wrong axis still reaches and engages).

Noise (per terminal, fixed by a hash of the oracle seed and the terminal's
stable id, so one terminal always returns one outcome): invalid evaluations,
infeasible ones, milestone drops and rises, and Gaussian progress noise. A
success is never hidden by noise, so the success count is exact
(`census`, over every terminal of a swept space).
"""
from __future__ import annotations

import hashlib
import json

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


FEATURES = {"torque_bolt": torque_bolt, "sweep_balls": sweep_balls}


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


# -- census: the exact success count of a swept space ---------------------------------

def census(space, task: str | None = None, config=None) -> dict:
    """Every terminal of a swept space through the noiseless feature: the exact success
    count and the share of terminals at each milestone count. The rotation mode only
    gates the last stage, so one mode's geometry is read once and scored for each mode.
    Cached per space and oracle settings (hot_core.space.cache_dir)."""
    from hot_core.space import cache_dir, decode_action, space_fingerprint
    task = task or space.task
    cfg = oracle_config(config)["tasks"][task]
    tag = hashlib.sha256(json.dumps([space_fingerprint(space.grammar), task, cfg], sort_keys=True).encode())
    path = cache_dir() / f"oracle-census-{tag.hexdigest()[:16]}.json"
    if path.is_file():
        return json.loads(path.read_text())
    if not space.sweepable:
        raise ValueError(f"{task}: the space is too large to sweep; its success count is not exact")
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
    out = {"task": task, "terminals": int(c.terminals), "successes": int(total[stages]),
           "density": total[stages] / c.terminals, "milestone_histogram": total,
           "per_mode_successes": {m: h[stages] for m, h in hist.items()}}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out))
    return out
