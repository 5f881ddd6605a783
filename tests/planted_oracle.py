"""Test fixture: an oracle that plants its successes and grades tools against them.

It knows the answer (milestones are the planted terminals' box sets), so it is
no benchmark of the search; tests use it because its success set is tiny,
exact and seeded. Benchmarks use hot_core.search.geometric.

SyntheticOracle plants a few prototype tools (uniform random terminals, fixed
by the seed); they are the only successes, so the success count is exact.
  stage j < m-1: passed when the tool (same rotation mode as the prototype)
                 holds at least j+1 of the prototype's head boxes exactly;
  stage m-1:     passed only by the prototype itself.
Progress inside the first unpassed stage: how close the tool's nearest head box
comes to a prototype box it still lacks, g(d) = max(0, 1 - d / radius), with
box distance = |centre difference| + |half-extent difference|.
"""
from __future__ import annotations

import hashlib

import numpy as np

from hot_core.search.categories import Outcome
from hot_core.search.oracles import random_fsi, random_fsi_median, terminal_id

# the fixture's settings (not a benchmark: no config file of its own)
INVALID_RATE, INFEASIBLE_RATE, RADIUS_M, QUANTUM_M = 0.05, 0.02, 0.03, 1.0e-6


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
    def __init__(self, space, seed: int, stages: int, success_density: float = 7.7e-7):
        self.space, self.seed, self.stages = space, int(seed), int(stages)
        self.success_density = float(success_density)
        self.invalid_rate, self.infeasible_rate = INVALID_RATE, INFEASIBLE_RATE
        self.radius, self.quantum = RADIUS_M, QUANTUM_M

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
        return random_fsi(self.terminals, self.successes, rng)

    def random_fsi_median(self) -> int:
        return random_fsi_median(self.terminals, self.successes)
