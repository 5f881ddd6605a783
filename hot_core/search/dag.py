"""Bookkeeping over the lazily expanded canonical DAG: materialized nodes,
exhausted (disabled) regions, continuation rollouts to unevaluated terminals, and
uniform draws of unevaluated terminals.

A key is *disabled* once no unevaluated, unreserved terminal lies below it:
terminals when they are proposed, partial nodes when every child is disabled.
Disabling propagates eagerly up the path just walked; other parents notice
lazily, the next time a rollout steps into them and finds no live child.
"""
from __future__ import annotations

import numpy as np


class RolloutPolicy:
    """How a continuation picks the next edge among live children."""

    def __init__(self, policy: str = "uniform", addlink_prob=None, reuse_penalty=None):
        if policy not in ("uniform", "depth_biased", "factorized"):
            raise ValueError(f"unknown rollout policy {policy!r} (uniform, depth_biased, factorized)")
        self.policy = policy
        if policy == "depth_biased":
            if not addlink_prob or not reuse_penalty:
                raise ValueError("depth_biased rollout needs addlink_prob and reuse_penalty lists")
            self.addlink_prob = [float(x) for x in addlink_prob]
            self.reuse_penalty = [float(x) for x in reuse_penalty]
            if any(not 0.0 <= x <= 1.0 for x in self.addlink_prob) or any(x <= 0 for x in self.reuse_penalty):
                raise ValueError("addlink_prob must lie in [0, 1] and reuse_penalty must be positive")

    @classmethod
    def from_config(cls, ro: dict, default: str = "uniform") -> "RolloutPolicy":
        return cls(ro.get("policy", default), ro.get("addlink_prob"), ro.get("reuse_penalty"))

    def choose(self, node, edges, rng: np.random.Generator):
        if len(edges) == 1:
            return edges[0]
        if self.policy == "uniform":
            return edges[int(rng.integers(len(edges)))]
        if self.policy == "factorized":
            classes = {}
            for e in edges:
                classes.setdefault(e.action.kind, []).append(e)
            names = sorted(classes)
            group = classes[names[int(rng.integers(len(names)))]]
            return group[int(rng.integers(len(group)))]
        adds = [e for e in edges if e.action.kind == "add"]
        others = [e for e in edges if e.action.kind != "add"]
        if adds and others:
            d = min(int(node.depth), len(self.addlink_prob) - 1)
            use_add = rng.random() < self.addlink_prob[d]
        else:
            use_add = bool(adds)
        if not use_add:
            return others[int(rng.integers(len(others)))]
        d = min(int(node.depth), len(self.reuse_penalty) - 1)
        w = np.array([self.reuse_penalty[d] if e.action.reuses_face else 1.0 for e in adds])
        return adds[int(rng.choice(len(adds), p=w / w.sum()))]


class Dag:
    """Materialized nodes (dense ids), disabled keys, and rollouts."""

    def __init__(self, space):
        self.space = space
        self.ids: dict = {}           # key -> id, non-terminal materialized nodes
        self.nodes: list = []         # id -> Node
        self.disabled: set = set()    # keys with nothing left to propose below them
        self.on_new = None            # callback(id) when a node is materialized
        self.on_disable = None        # callback(id) when a materialized node is exhausted
        self._children: dict = {}

    def children(self, node):
        """The node's edges, less any to a terminal no real construction builds (a node has at
        most one terminal child, its End at the handle: one check per expanded node)."""
        ch = self._children.get(node.key)
        if ch is None:
            real = getattr(self.space, "realizable", None)
            ch = tuple(e for e in self.space.children(node)
                       if real is None or not e.child.terminal or real(e.child))
            self._children[node.key] = ch
        return ch

    def live_edges(self, node):
        dis = self.disabled
        return [e for e in self.children(node) if e.child.key not in dis]

    def has_live_child(self, node) -> bool:
        dis = self.disabled
        return any(e.child.key not in dis for e in self.children(node))

    def materialize(self, node) -> int:
        i = self.ids.get(node.key)
        if i is None:
            i = len(self.nodes)
            self.ids[node.key] = i
            self.nodes.append(node)
            if self.on_new:
                self.on_new(i)
            if node.key in self.disabled and self.on_disable:
                self.on_disable(i)
        return i

    def disable(self, node):
        if node.key in self.disabled:
            return
        self.disabled.add(node.key)
        i = self.ids.get(node.key)
        if i is not None and self.on_disable:
            self.on_disable(i)

    def reserve(self, terminal, path=()):
        """Mark a terminal as taken and prune the ancestors on `path` it exhausts."""
        self.disable(terminal)
        for u in reversed(list(path)):
            if u.terminal or self.has_live_child(u):
                break
            self.disable(u)

    def rollout(self, start, policy: RolloutPolicy, rng: np.random.Generator):
        """Walk from `start` to an unevaluated terminal; None if `start` is exhausted.

        Returns the path [start, ..., terminal]; the terminal is reserved.
        """
        if start.key in self.disabled:
            return None
        path = [start]
        while True:
            u = path[-1]
            if u.terminal:
                self.reserve(u, path[:-1])
                return path
            edges = self.live_edges(u)
            if not edges:
                self.disable(u)      # stale: found exhausted on arrival
                path.pop()
                if not path:
                    return None
                continue
            path.append(policy.choose(u, edges, rng).child)

    def sample_unseen(self, rng: np.random.Generator, tries: int):
        """A terminal drawn uniformly among the unseen ones (seen: disabled), or None once
        none is left. Uniform draws over all terminals until an unseen one comes; after
        `tries` misses in a row most of the space is used up, and a space that can list its
        terminals (a swept one) draws uniformly from the list of unseen ones instead. A
        space too large to list (tens of millions of terminals) keeps drawing: no search
        budget comes near using it up."""
        for _ in range(tries):
            t = self.space.sample_terminal(rng)
            if t.key not in self.disabled:
                self.disable(t)
                return t
        every = self.space.terminals()
        if every is None:
            while True:
                t = self.space.sample_terminal(rng)
                if t.key not in self.disabled:
                    self.disable(t)
                    return t
        unseen = [t for t in every if t.key not in self.disabled]
        if not unseen:
            return None
        t = unseen[int(rng.integers(len(unseen)))]
        self.disable(t)
        return t
