"""A small canonical DAG with the Space protocol, for tests and quick benchmarks.

States are (rotation, sorted multiset of items): adding items in any order
reaches the same state, so the graph is a DAG with merges, like the real
space. Items stand for head boxes at fixed places; a deterministic subset of
(item-set, item) additions is illegal so that the graph is irregular, and a
state can End once it holds an item. Every node has a terminal below it.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass
from itertools import combinations_with_replacement

import numpy as np

from hot_core.geometry import Body, Group, ToolGeometry


@dataclass(frozen=True)
class ToyAction:
    kind: str
    item: int = -1
    starts_group: bool = False
    reuses_face: bool = False


@dataclass(frozen=True)
class ToyEdge:
    action: ToyAction
    child: "ToyNode"


class ToyNode:
    __slots__ = ("key", "terminal", "depth", "n_links", "n_groups")

    def __init__(self, key):
        self.key = key
        self.terminal = key is not None and key[0] == "T"
        items = () if key is None or key[0] == "root" else key[2]
        self.depth = 0 if self.terminal else len(items)
        self.n_links = len(items)
        self.n_groups = 1 if items else 0

    def __repr__(self):
        return f"<ToyNode {self.key}>"


def _h(*parts) -> int:
    return int.from_bytes(hashlib.sha256(repr(parts).encode()).digest()[:8], "little")


class ToySpace:
    """Rotation x multisets of up to `max_links` items out of `n_items`."""

    def __init__(self, n_items: int = 10, max_links: int = 4, modes=("roll", "pitch", "yaw"),
                 illegal_rate: float = 0.15, seed: int = 0, task: str | None = None):
        self.n_items, self.max_links, self.modes = n_items, max_links, tuple(modes)
        self.illegal_rate, self.seed, self.task = illegal_rate, seed, task
        self._nodes: dict = {}
        self._edges: dict = {}
        self.root = self._node(("root",))
        self._terms = [("T", m, items) for m in self.modes for size in range(1, max_links + 1)
                       for items in combinations_with_replacement(range(n_items), size)
                       if self._reachable(items)]

    def _node(self, key):
        n = self._nodes.get(key)
        if n is None:
            n = self._nodes[key] = ToyNode(key)
        return n

    def _legal(self, items, item) -> bool:
        return _h(self.seed, items, item) % 1000 >= self.illegal_rate * 1000

    def _reachable(self, items) -> bool:
        # reachable by adding items in sorted order only if some order is legal; checking
        # the sorted order suffices because the prefix sets of that order are all states
        return any(self._legal_order(items, perm) for perm in [tuple(sorted(items))])

    def _legal_order(self, items, order) -> bool:
        acc = ()
        for it in order:
            if not self._legal(acc, it):
                return False
            acc = tuple(sorted(acc + (it,)))
        return True

    def children(self, node):
        got = self._edges.get(node.key)
        if got is not None:
            return got
        key = node.key
        if key[0] == "T":
            out = ()
        elif key[0] == "root":
            out = tuple(ToyEdge(ToyAction("rotation"), self._node(("P", m, ()))) for m in self.modes)
        else:
            _, mode, items = key
            out = []
            if items:
                out.append(ToyEdge(ToyAction("end"), self._node(("T", mode, items))))
            if len(items) < self.max_links:
                for it in range(self.n_items):
                    new = tuple(sorted(items + (it,)))
                    # only additions whose result sits on a legal sorted order keep every child live
                    if self._legal(items, it) and self._reachable(new):
                        out.append(ToyEdge(ToyAction("add", it, starts_group=not items,
                                                     reuses_face=it in items),
                                           self._node(("P", mode, new))))
            out = tuple(out)
        self._edges[key] = out
        return out

    def terminal_count(self) -> int:
        return len(self._terms)

    def sample_terminal(self, rng: np.random.Generator):
        return self._node(self._terms[int(rng.integers(len(self._terms)))])

    def terminals(self):
        return [self._node(k) for k in self._terms]

    def path_to(self, terminal):
        _, mode, items = terminal.key
        out = [self.root, self._node(("P", mode, ()))]
        acc = ()
        for it in sorted(items):
            acc = tuple(sorted(acc + (it,)))
            out.append(self._node(("P", mode, acc)))
        out.append(terminal)
        return out

    def design(self, terminal):
        return _ToyDesign(self, terminal)

    # -- geometric features (hot_core.search.pooled): items stand for boxes --------------
    def terminal_features(self, terminal) -> list:
        _, mode, items = terminal.key
        return [("mode", mode), ("size", len(items))] + [("box", it) for it in sorted(set(items))]

    def edge_feature(self, node, edge):
        if edge.action.kind == "rotation":
            return ("mode", edge.child.key[1])
        if edge.action.kind == "add":
            return ("box", edge.action.item)
        return ("size", len(node.key[2]))

    def mode_twin(self, node, mode):
        return self._node((node.key[0], mode) + tuple(node.key[2:]))


class _ToyDesign:
    def __init__(self, space, terminal):
        self.space, self.terminal = space, terminal

    def geometry(self) -> ToolGeometry:
        _, mode, items = self.terminal.key
        eye = np.eye(3)
        bodies = [Body("handle", np.zeros(3), np.array([0.0045, 0.04, 0.0045]), eye, -1, None, False)]
        for j, it in enumerate(items):
            ang = 2 * np.pi * it / self.space.n_items
            centre = np.array([0.02 * np.cos(ang), -0.05 - 0.02 * j, 0.02 * np.sin(ang)])
            bodies.append(Body("cube", centre, np.full(3, 0.01), eye, 0, 0, j == len(items) - 1))
        marker = np.mean([b.center for b in bodies[1:]], axis=0)
        return ToolGeometry(mode, tuple(bodies), (Group("torque", 1, (len(bodies) - 1,), marker),))
