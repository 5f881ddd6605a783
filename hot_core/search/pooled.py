"""Pooled search (`pooled`): milestone evidence that travels between states that share geometry.

BASS keeps one posterior per canonical DAG node, so an outcome informs only the
nodes on the path its rollout took. Two tools that hold the same box at the same
place share nothing unless one state is an ancestor of the other, most of the
space never gets any evidence, and the completion below a selected node is a
blind rollout. Three changes, each measured in the README:

1. Feature posteriors. Every outcome also updates milestone-hazard counts of
   features read off the evaluated terminal's geometry, never its path
   (Space.terminal_features): each head box (place, size, orientation; the
   same box in any rotation mode), the number of head boxes, and the rotation
   mode. Completions below the node that BASS's A_2 selects follow, edge by
   edge, the largest Thompson draw from the Beta matched to the success
   probability of the feature the edge fixes (the box an AddLink places, the
   size an End settles, the mode a rotation picks), pending runs counted as
   failures. Evidence about "a box here" thus reaches every state that can
   still add that box.
2. Progress bins on every stage, learned from the calibration (never a task's
   fixed bins): progress inside a late stage is what tells a tool one part
   short of success from one that is far off.
3. Mode twins: the rotation mode changes no geometry and no legality, so when
   a guided outcome reaches the top failing category (every stage but the
   last, at the best progress bin), the same tool under each other rotation
   mode is proposed next, before any other guided proposal.
Selection, calibration, pending bookkeeping and the store are BASS's
(BassSearcher with lookahead 2).
"""
from __future__ import annotations

from collections import deque

import numpy as np

from hot_core.search.posterior import concentration, derive
from hot_core.search.config import search_config
from hot_core.search.searchers import BassSearcher


class FeatureTable:
    """Milestone-hazard counts per geometric feature: [stops at level l | survivals past l]."""

    def __init__(self, levels: int, capacity: int = 4096):
        self.L = levels
        self.ids: dict = {}
        self.counts = np.zeros((capacity, 2 * levels))
        self.pending = np.zeros(capacity)

    def id(self, key) -> int:
        i = self.ids.get(key)
        if i is None:
            i = self.ids[key] = len(self.ids)
            if i == len(self.counts):
                self.counts = np.vstack([self.counts, np.zeros_like(self.counts)])
                self.pending = np.concatenate([self.pending, np.zeros_like(self.pending)])
        return i

    def observe(self, ids, category: int):
        L = self.L
        for i in ids:
            row = self.counts[i]
            row[L: L + category] += 1.0
            if category < L:
                row[category] += 1.0

    def add_pending(self, ids, delta: int):
        for i in ids:
            self.pending[i] += delta


class PooledSearcher(BassSearcher):
    """See the module docstring."""
    method = "pooled"
    def __init__(self, *a, bins_per_stage=None, mode_twins=None, task_bins=None,
                 calibration_last_stage_hits=None, **kw):
        # everything the replay of a store (inside the base constructor) needs is set first
        cfg = search_config(kw.get("config"))["pooled"]
        self.mode_twins = bool(cfg["mode_twins"] if mode_twins is None else _flag(mode_twins))
        use_task_bins = bool(cfg["task_bins"] if task_bins is None else _flag(task_bins))
        if bins_per_stage is None and not use_task_bins:
            # progress bins learned from the calibration on every stage (not a task's fixed
            # bins): progress inside a late stage is the only signal that tells a tool one
            # part short of success from one that is far off
            bins_per_stage = "auto"
        self.calibration_min = int(cfg["calibration_min"])
        self.calibration_last_stage_hits = int(cfg["calibration_last_stage_hits"] if calibration_last_stage_hits
                                               is None else calibration_last_stage_hits)
        self._last_stage_hits = 0
        self._cal_stop = None      # calibration draws, once the evidence is in
        super().__init__(*a, lookahead=2, bins_per_stage=bins_per_stage, **kw)

    def settings(self) -> dict:
        return dict(super().settings(), mode_twins=self.mode_twins, calibration_min=self.calibration_min,
                    calibration_last_stage_hits=self.calibration_last_stage_hits)

    # adaptive calibration: uniform draws stop once enough of them reached the last stage
    def _calibration_target(self) -> int:
        return self.calibration_budget if self._cal_stop is None else self._cal_stop

    def _calibration_observed(self, outcome):
        if outcome.valid and outcome.milestones >= self.stages - 1:
            self._last_stage_hits += 1
        if (self._cal_stop is None and self.calibration_last_stage_hits > 0
                and self._last_stage_hits >= self.calibration_last_stage_hits
                and len(self._cal_outcomes) >= self.calibration_min):
            self._cal_stop = self._cal_proposed    # draws already out are still awaited

    def _start_guided(self):
        super()._start_guided()
        self.features = FeatureTable(self.calibration.levels)
        self._edge_cache: dict = {}   # node key -> (child edges, feature ids)
        self._twins = deque()         # (path ids, mode, terminal): mode twins still to try

    def _feature_ids(self, terminal):
        return [self.features.id(k) for k in self.space.terminal_features(terminal)]

    def _replay_calibration(self, path, cat):
        super()._replay_calibration(path, cat)
        if cat is not None:
            self.features.observe(self._feature_ids(path[-1]), cat)

    def _edge_features(self, u):
        got = self._edge_cache.get(u.key)
        if got is None:
            edges = self.dag.children(u)
            fid = [self.features.id(self.space.edge_feature(u, e)) for e in edges]
            got = self._edge_cache[u.key] = (edges, np.asarray(fid, np.int64))
        return got

    def _score(self, fids, live):
        """Thompson draws of each edge's feature posterior (-1 where the edge is exhausted)."""
        t, f = self.table, self.features
        cnt = f.counts[fids]
        L = t.L
        mu, m2, _, _ = derive(t.alpha0 + cnt[:, :L], t.beta0 + cnt[:, L:])
        conc = concentration(mu, m2, t.floor, t.degenerate)
        a = np.maximum(mu * conc, t.floor)
        b = np.maximum((1.0 - mu) * conc + f.pending[fids], t.floor)
        draw = self.rng.beta(a, b)
        draw[~live] = -1.0
        return draw

    def _complete(self, start):
        """Walk from `start` to an unevaluated terminal along the best feature draws;
        None if `start` is exhausted. The terminal is reserved."""
        dag = self.dag
        if start.key in dag.disabled:
            return None
        path = [start]
        while True:
            u = path[-1]
            if u.terminal:
                dag.reserve(u, path[:-1])
                return path
            edges, fids = self._edge_features(u)
            dis = dag.disabled
            live = np.fromiter((e.child.key not in dis for e in edges), bool, len(edges))
            if not live.any():
                dag.disable(u)
                path.pop()
                if not path:
                    return None
                continue
            path.append(edges[int(np.argmax(self._score(fids, live)))].child)

    def _queue_twins(self, rec):
        t = rec.proposal.terminal
        for e in self.space.children(self.space.root):
            m = self.space.edge_feature(self.space.root, e)[1]
            if m != t.key[1]:
                self._twins.append((rec.update_ids, m, t))

    def _propose_twin(self):
        while self._twins:
            ids, mode, t = self._twins.popleft()
            twin_t = self.space.mode_twin(t, mode)
            if twin_t.key in self.dag.disabled:
                continue
            path = [self.space.root] + [self.space.mode_twin(self.dag.nodes[i], mode) for i in ids[1:]]
            self.dag.reserve(twin_t, path)
            ids = [self.dag.materialize(u) for u in path]
            self.table.add_pending(ids, +1)
            self.features.add_pending(self._feature_ids(twin_t), +1)
            return twin_t, ids
        return None

    def _propose_guided(self):
        got = self._propose_twin()
        if got is not None:
            return got
        while True:
            v = self._select()
            if v < 0:
                return None
            path = self._complete(self.dag.nodes[v])
            if path is None:
                continue  # the chosen node was exhausted; it is now off the frontier
            ids = [self.dag.materialize(u) for u in path[:-1]]
            self.table.add_pending(ids, +1)
            self.features.add_pending(self._feature_ids(path[-1]), +1)
            return path[-1], ids

    def _record_outcome(self, rec, cat):
        super()._record_outcome(rec, cat)
        fids = self._feature_ids(rec.proposal.terminal)
        self.features.add_pending(fids, -1)
        if cat is not None:
            self.features.observe(fids, cat)
            if self.mode_twins and cat == self.calibration.levels - 1 and rec.proposal.phase == "guided":
                self._queue_twins(rec)


def _flag(v) -> bool:
    if isinstance(v, str):
        if v.lower() in ("1", "true", "yes", "on"):
            return True
        if v.lower() in ("0", "false", "no", "off"):
            return False
        raise ValueError(f"not a boolean: {v!r}")
    return bool(v)
