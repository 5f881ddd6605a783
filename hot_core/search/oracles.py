"""Outcome oracles for benchmarking the search without a simulator.

SyntheticOracle plants a few prototype tools (uniform random terminals, fixed
by the seed); they are the only successes, so the success count is exact.
Milestones need the prototype's sub-assemblies in the right places, the way
real milestones need the right parts where the task touches the tool:
  stage j < m-1: passed when the tool (same rotation mode as the prototype)
                 holds at least j+1 of the prototype's head boxes exactly
                 (same place, size and orientation);
  stage m-1:     passed only by the prototype itself.
Progress inside the first unpassed stage is graded geometry: how close the
tool's nearest head box comes to a prototype box it still lacks,
g(d) = max(0, 1 - d / similarity_radius_m), with box distance = |centre
difference| + |half-extent difference|; a wrong rotation mode gives 0.

ReplayOracle reads recorded evaluations from a CSV so the same benchmark
runs on simulator outcomes.
"""
from __future__ import annotations

import csv
import hashlib
import math
from pathlib import Path

import numpy as np

from hot_core.search.categories import Outcome
from hot_core.search.config import search_config
from hot_core.search.store import key_digest


def terminal_id(space, node) -> str:
    """A process-independent id for a terminal (the space's stable id when it has one)."""
    f = getattr(space, "stable_id", None)
    return f(node) if f else key_digest(node.key)


def _unit(seed: int, text: str) -> float:
    h = hashlib.sha256(f"{seed}:{text}".encode()).digest()
    return int.from_bytes(h[:8], "little") / 2.0 ** 64


class _Features:
    """Head boxes as rows (centre xyz, half-extents xyz) in metres, the function
    point, and an exact-box set for identity."""
    __slots__ = ("mode", "boxes", "box_list", "rows", "marker")

    def __init__(self, mode, rows, marker, quantum):
        self.mode = mode
        self.rows = np.asarray(rows, float).reshape(-1, 6)
        self.box_list = [tuple(np.rint(r / quantum).astype(np.int64).tolist()) for r in self.rows]
        self.boxes = frozenset(self.box_list)
        self.marker = np.asarray(marker, float)

    @classmethod
    def from_geometry(cls, geom, quantum):
        rows = [np.concatenate([b.center, b.half_extents]) for b in geom.heads]
        marker = geom.groups[0].marker if geom.groups else np.zeros(3)
        return cls(geom.rotation_mode, rows, marker, quantum)

    @classmethod
    def from_key(cls, key, boxes, unit_m, quantum):
        """From a terminal key ("T", mode, head box ids, leaf box ids per group); the
        function point is the mean centre of the first group's leaves."""
        _, mode, heads, leaves = key

        def row(b):
            lo, hi = np.asarray(boxes[b][:3], float), np.asarray(boxes[b][3:], float)
            return np.concatenate([(lo + hi) * 0.5, (hi - lo) * 0.5]) * unit_m

        rows = [row(b) for b in heads]
        first = leaves[0] if leaves else heads
        marker = np.mean([row(b)[:3] for b in first], axis=0) if first else np.zeros(3)
        return cls(mode, rows, marker, quantum)


class SyntheticOracle:
    def __init__(self, space, seed: int, stages: int, success_density=None, invalid_rate=None,
                 infeasible_rate=None, similarity_radius_m=None, quantum_m=None, config=None):
        cfg = search_config(config)["oracle"]["synthetic"]
        pick = lambda v, k: float(cfg[k]) if v is None else float(v)
        self.space, self.seed, self.stages = space, int(seed), int(stages)
        self.success_density = pick(success_density, "success_density")
        self.invalid_rate = pick(invalid_rate, "invalid_rate")
        self.infeasible_rate = pick(infeasible_rate, "infeasible_rate")
        self.radius = pick(similarity_radius_m, "similarity_radius_m")
        self.quantum = pick(quantum_m, "quantum_m")

        if self.stages < 1:
            raise ValueError("the oracle needs at least one stage")
        if not 0 < self.success_density < 1:
            raise ValueError("success_density must lie in (0, 1)")
        if self.invalid_rate < 0 or self.infeasible_rate < 0 or self.invalid_rate + self.infeasible_rate >= 1:
            raise ValueError("invalid_rate and infeasible_rate must be non-negative and sum below 1")
        self.terminals = int(space.terminal_count())
        n = max(1, int(round(self.success_density * self.terminals)))
        rng = np.random.default_rng([self.seed, 7079])
        protos: dict = {}
        while len(protos) < min(n, self.terminals):
            t = space.sample_terminal(rng)
            protos.setdefault(t.key, t)
        self.prototypes = list(protos.values())
        self._proto_keys = set(protos)
        self._proto_feats = [self._features(t) for t in self.prototypes]
        self.calls = 0

    @property
    def successes(self) -> int:
        return len(self.prototypes)

    def _features(self, t):
        key = t.key
        grammar = getattr(self.space, "grammar", None)
        boxes = getattr(grammar, "boxes", None)
        if boxes is not None and isinstance(key, tuple) and len(key) == 4 and key[0] == "T":
            # the terminal key already names its head boxes and group leaves; reading them
            # directly skips building a Design, and stays the same geometry
            return _Features.from_key(key, boxes, grammar.lib.quantum_m, self.quantum)
        return _Features.from_geometry(self.space.design(t).geometry(), self.quantum)

    def progress_against(self, f: _Features, p: _Features):
        """(milestones, progress) of a non-prototype tool f against prototype p."""
        if f.mode != p.mode:
            return 0, 0.0
        shared = sum(1 for box in p.box_list if box in f.boxes)
        near = 0.0
        if len(f.rows):
            for row, box in zip(p.rows, p.box_list):
                if box in f.boxes:
                    continue
                d = (np.linalg.norm(f.rows[:, :3] - row[:3], axis=1)
                     + np.linalg.norm(f.rows[:, 3:] - row[3:], axis=1))
                near = max(near, 1.0 - float(d.min()) / self.radius)
        m = self.stages
        # all of a small prototype's boxes (plus extras) counts as every stage but the last
        passed = m - 1 if shared == len(p.box_list) else min(shared, m - 1)
        return passed, min(max(near, 0.0), 0.999)

    def __call__(self, terminal) -> Outcome:
        self.calls += 1
        key = terminal.key
        if key in self._proto_keys:
            return Outcome(self.stages, 1.0, True, True, True)
        # hashed on the process-independent id: keys hold ids interned in discovery order
        u = _unit(self.seed, terminal_id(self.space, terminal))
        if u < self.invalid_rate:
            return Outcome(0, 0.0, False, False, True)
        if u < self.invalid_rate + self.infeasible_rate:
            return Outcome(0, 0.0, False, True, False)
        f = self._features(terminal)
        ms, prog = max(self.progress_against(f, p) for p in self._proto_feats)
        return Outcome(int(ms), float(min(prog, 1.0)), False, True, True)

    def random_fsi(self, rng: np.random.Generator) -> int:
        """First-success index of uniform sampling without replacement, drawn exactly:
        the rank of the earliest of the S successes in a uniform random order."""
        S, T = self.successes, self.terminals
        # S distinct positions uniform in 0..T-1 (Floyd's method: no length-T permutation)
        chosen: set = set()
        for j in range(T - S, T):
            r = int(rng.integers(j + 1))
            chosen.add(j if r in chosen else r)
        return min(chosen) + 1

    def random_fsi_median(self) -> float:
        return random_fsi_median(self.terminals, self.successes)


def random_fsi_median(T: int, S: int) -> int:
    """Exact median of the first-success index with S successes among T terminals:
    P(FSI > k) = C(T-k, S) / C(T, S)."""
    lg = math.lgamma
    logc = lambda n, k: lg(n + 1) - lg(k + 1) - lg(n - k + 1)
    lo, hi = 1, T - S + 1
    while lo < hi:
        mid = (lo + hi) // 2
        if math.exp(logc(T - mid, S) - logc(T, S)) <= 0.5:
            hi = mid
        else:
            lo = mid + 1
    return lo


class ReplayOracle:
    """Outcomes from a CSV with columns terminal, milestones, progress, success, valid, feasible
    (terminal = the space's stable id of the terminal; booleans as 0/1 or true/false)."""

    def __init__(self, space, path, stages: int, missing=None, config=None):
        self.space, self.stages = space, int(stages)
        self.missing = missing or search_config(config)["oracle"]["replay"]["missing"]
        if self.missing not in ("invalid", "failure"):
            raise ValueError("replay oracle: missing must be 'invalid' or 'failure'")
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"replay CSV not found: {p}")
        need = {"terminal", "milestones", "progress", "success", "valid", "feasible"}
        self.records: dict[str, Outcome] = {}
        with open(p, newline="") as f:
            rd = csv.DictReader(f)
            lack = need - set(rd.fieldnames or [])
            if lack:
                raise ValueError(f"{p}: missing columns {sorted(lack)}")
            for i, row in enumerate(rd, start=2):
                try:
                    o = Outcome(int(row["milestones"]), float(row["progress"]), _bool(row["success"]),
                                _bool(row["valid"]), _bool(row["feasible"]))
                    if o.valid:
                        o.check(self.stages)
                except ValueError as exc:
                    raise ValueError(f"{p}:{i}: {exc}") from None
                self.records[row["terminal"]] = o
        self.terminals = int(space.terminal_count())

    @property
    def successes(self) -> int:
        return sum(1 for o in self.records.values() if o.valid and o.success)

    def __call__(self, terminal) -> Outcome:
        o = self.records.get(terminal_id(self.space, terminal))
        if o is not None:
            return o
        if self.missing == "invalid":
            return Outcome(0, 0.0, False, False, True)
        return Outcome(0, 0.0, False, True, True)


def _bool(s) -> bool:
    v = str(s).strip().lower()
    if v in ("1", "true", "yes"):
        return True
    if v in ("0", "false", "no", ""):
        return False
    raise ValueError(f"not a boolean: {s!r}")
