"""The design space: a lazily expanded canonical DAG over construction states.

Two ways in:
- `count_space(grammar)`: an exact, layer-synchronous sweep of the whole DAG
  (every distinct canonical partial state and terminal), with productive
  pruning and one representative root path per terminal, so terminals can be
  indexed and sampled uniformly. Layers are indexed by the number of actions
  taken, which every path to a state shares, so only two layers of keys are
  alive at once; older layers keep only compact numpy arrays.
- `Space`: the lazy DAG that search walks: nodes are created on first touch in
  a transposition table keyed by the canonical key, children are filtered to
  productive ones, and terminals are sampled uniformly from the enumeration (or, in
  spaces too large to sweep, by exact rejection sampling: hot_core.space.uniform).

The rotation mode is the first action and never changes geometry or legality
(it is a label in the state), so the sweep runs one mode and the totals are
1 + modes x nodes, modes + modes x edges, modes x terminals.
"""
from __future__ import annotations

import gc
import hashlib
import json
import os
from array import array
import resource
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hot_core.grammar import Grammar

END = 0
SWEEP_FORMAT = 1   # layout of the cached sweep (SpaceCount.save)


def encode_action(action, n_cands: int = 1024) -> int:
    """Actions as ints for compact storage: 0 = End, else 1 + (port * n_cands + cand) * 2 + starts."""
    if action[0] == "end":
        return END
    _, port, cand, starts = action
    return 1 + (port * n_cands + cand) * 2 + int(starts)


def decode_action(code: int, n_cands: int = 1024):
    if code == END:
        return ("end",)
    code -= 1
    starts = bool(code & 1)
    port, cand = divmod(code >> 1, n_cands)
    return ("add", port, cand, starts)


@dataclass
class SpaceCount:
    task: str
    terminals: int
    partial_states: int
    nodes: int
    edges: int
    dead_nodes: int
    seconds: float
    peak_rss_mb: float
    per_mode: dict
    layers: list            # per layer: dict(nodes=..., edges=...)
    # Representative paths: row i holds the action codes from the mode node to
    # terminal i (of one mode), padded with -1.
    term_paths: np.ndarray

    def summary(self) -> dict:
        return {"task": self.task, "terminals": self.terminals, "partial_states": self.partial_states,
                "nodes": self.nodes, "edges": self.edges, "dead_nodes": self.dead_nodes,
                "merged_transitions": self.edges - (self.nodes - 1),
                "seconds": round(self.seconds, 2), "peak_rss_mb": round(self.peak_rss_mb, 1),
                "per_mode": self.per_mode}

    def terminal_path(self, index: int) -> list:
        """Action codes from the mode node to terminal `index` (of one mode)."""
        row = self.term_paths[index]
        return [int(c) for c in row[row >= 0]]

    def save(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp.npz")
        meta = {k: v for k, v in self.__dict__.items() if k != "term_paths"}
        np.savez_compressed(tmp, term_paths=self.term_paths, meta=np.array(json.dumps(meta)))
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: Path) -> "SpaceCount":
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
            return cls(term_paths=z["term_paths"], **meta)


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def count_space(g: Grammar, progress=None, tick=None) -> SpaceCount:
    """Exact sweep of one rotation mode's DAG; see the module docstring.
    progress(layer, states, next_states, terminals) after each layer; tick(layer, done, states,
    terminals) every TICK_STATES states inside a layer (a layer of the 3-head space takes seconds)."""
    # Millions of live key tuples make every cyclic-GC pass walk them all; keys hold
    # no cycles, so collection is paused for the sweep (it dominated the run time).
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        return _count_space(g, progress, tick)
    finally:
        if was_enabled:
            gc.enable()


TICK_STATES = 512   # a state of an early layer can take a millisecond: tick often, it is cheap


def _count_space(g: Grammar, progress, tick=None) -> SpaceCount:
    t0 = time.perf_counter()
    mode = g.tg.rotation_modes[0]
    layer_states = [g.initial_state(mode)]
    term_index: dict = {}
    term_layer, term_parent, term_action = [], [], []
    layer_parent = [np.zeros(1, np.int32)]
    layer_action = [np.zeros(1, np.int32)]
    # CSR children per layer; child ids >= 0 index the next layer, < 0 are -1 - terminal id.
    csr_offsets, csr_children = [], []
    depth = 0
    while layer_states:
        nxt: dict = {}
        # array('i') keeps millions of small ints at 4 bytes each instead of a Python object each.
        parents, actions = array("i"), array("i")
        offsets = np.zeros(len(layer_states) + 1, np.int64)
        children = array("i")
        append = children.append
        for i, state in enumerate(layer_states):
            if tick is not None and i % TICK_STATES == 0:
                tick(depth, i, len(layer_states), len(term_index))
            for action, child in g.transitions(state):
                # setdefault hashes the (deep) key once, where get-then-set hashes it twice.
                if child[0] == "T":
                    tid = term_index.setdefault(child, len(term_layer))
                    if tid == len(term_layer):
                        term_layer.append(depth)
                        term_parent.append(i)
                        term_action.append(encode_action(action))
                    append(-1 - tid)
                else:
                    cid = nxt.setdefault(child, len(parents))
                    if cid == len(parents):
                        parents.append(i)
                        actions.append(encode_action(action))
                    append(cid)
            offsets[i + 1] = len(children)
        csr_offsets.append(offsets)
        csr_children.append(np.frombuffer(children, np.int32).copy())
        del children
        if progress:
            progress(depth, len(layer_states), len(nxt), len(term_index))
        layer_states = list(nxt)
        del nxt
        if layer_states:
            layer_parent.append(np.frombuffer(parents, np.int32).copy())
            layer_action.append(np.frombuffer(actions, np.int32).copy())
        depth += 1
    # Productive pruning, deepest layer first: a node lives iff a child lives.
    alive_next = None
    nodes = edges = dead = 0
    layers = []
    for d in range(len(csr_offsets) - 1, -1, -1):
        off, ch = csr_offsets[d], csr_children[d]
        if alive_next is None:
            child_alive = ch < 0
        else:
            child_alive = (ch < 0) | alive_next[np.maximum(ch, 0)]
        # Live children per row; bincount copes with empty rows anywhere (reduceat does not).
        rows = np.repeat(np.arange(len(off) - 1), np.diff(off))
        counts = np.bincount(rows, weights=child_alive, minlength=len(off) - 1)
        alive = counts > 0
        # Only edges out of live nodes into live children count.
        live_edges = int(np.sum(np.where(np.repeat(alive, np.diff(off)), child_alive, False)))
        nodes += int(alive.sum())
        dead += int((~alive).sum())
        edges += live_edges
        layers.append({"layer": d, "nodes": int(alive.sum()), "edges": live_edges})
        alive_next = alive
    layers.reverse()
    n_modes = len(g.tg.rotation_modes)
    n_terms = len(term_layer)
    term_paths = _terminal_paths(np.array(term_layer), np.array(term_parent, np.int64), np.array(term_action),
                                 layer_parent, layer_action)
    per_mode = {"terminals": n_terms, "nodes": nodes + n_terms, "edges": edges}
    return SpaceCount(
        task=g.tg.task, terminals=n_modes * n_terms, partial_states=1 + n_modes * nodes,
        nodes=1 + n_modes * (nodes + n_terms), edges=n_modes + n_modes * edges, dead_nodes=n_modes * dead,
        seconds=time.perf_counter() - t0, peak_rss_mb=_rss_mb(), per_mode=per_mode, layers=layers,
        term_paths=term_paths)


def _terminal_paths(term_layer, term_parent, term_action, layer_parent, layer_action) -> np.ndarray:
    """Walk every terminal's first-parent chain back to the mode node, all terminals at once."""
    n, depth = len(term_layer), int(term_layer.max()) + 1 if len(term_layer) else 1
    paths = np.full((n, depth), -1, np.int32)
    paths[np.arange(n), term_layer] = term_action
    idx, cur = term_parent.copy(), term_layer.copy()
    for layer in range(depth - 1, 0, -1):
        m = cur == layer
        paths[m, layer - 1] = layer_action[layer][idx[m]]
        idx[m] = layer_parent[layer][idx[m]]
        cur[m] -= 1
    return paths


# ----------------------------------------------------------------------------
# The lazy DAG.


@dataclass(frozen=True)
class Action:
    kind: str                 # "rotation", "add" or "end"
    raw: tuple                # the grammar's action tuple (or ("rotation", mode))
    starts_group: bool = False
    reuses_face: bool = False


@dataclass(frozen=True)
class Edge:
    action: Action
    child: "Node"


class Node:
    __slots__ = ("state", "key", "terminal", "depth", "n_links", "n_groups", "parent", "via", "_edges", "_stable")

    def __init__(self, state, parent=None, via=None):
        self.state = state
        self.key = state
        self.terminal = state is not None and state[0] == "T"
        self.parent, self.via = parent, via        # first discovery: a representative root path
        if state is None:                          # the root, before the rotation choice
            self.depth = self.n_links = self.n_groups = 0
        elif self.terminal:
            self.depth, self.n_links, self.n_groups = 0, len(state[2]), len(state[3])
        else:
            self.depth, self.n_links, self.n_groups = len(state[3]) - 1, state[1], len(state[4])
        self._edges = None
        self._stable = None

    def __repr__(self):
        kind = "terminal" if self.terminal else "root" if self.state is None else "partial"
        return f"<Node {kind} links={self.n_links} depth={self.depth}>"


class Space:
    """The canonical DAG of one task grammar, expanded on demand."""

    def __init__(self, grammar: Grammar):
        self.grammar = grammar
        self.task = grammar.tg.task              # the task's name
        self.source = grammar.tg.source          # the loaded hot_core.tasks.Task (None for a bare grammar)
        self.root = Node(None)
        self._nodes: dict = {}
        self._productive: dict = {}
        self._realizable: dict = {}
        self._count: SpaceCount | None = None
        self._uniform = None

    @classmethod
    def for_task(cls, task, **overrides) -> "Space":
        """The space of a task (a hot_core.tasks.Task, or its name), its grammar limits overridden."""
        from hot_core.tasks import load_task
        return cls(load_task(task).grammar(**overrides))

    # -- structure ------------------------------------------------------------------

    def node(self, state, parent=None, via=None) -> Node:
        n = self._nodes.get(state)
        if n is None:
            n = self._nodes[state] = Node(state, parent, via)
        return n

    def children(self, node: Node) -> tuple[Edge, ...]:
        if node._edges is None:
            g = self.grammar
            if node.state is None:
                node._edges = tuple(Edge(Action("rotation", ("rotation", m)), self.node(g.initial_state(m), node, ("rotation", m)))
                                    for m in g.tg.rotation_modes)
            else:
                edges = []
                for action, child in g.transitions(node.state):
                    if not self.productive(child):
                        continue
                    if action[0] == "add":
                        act = Action("add", action, starts_group=action[3], reuses_face=g.reuses_face(node.state, action))
                    else:
                        act = Action("end", action)
                    edges.append(Edge(act, self.node(child, node, action)))
                node._edges = tuple(edges)
        return node._edges

    def realizable(self, node: Node) -> bool:
        """Does an actual dock sequence build this terminal? The canonical keys merge ports by
        position and normal only (as the reference's do), so a few percent of the terminals
        they reach are built by no real construction (Grammar.realize). The space counts them
        (its counts are the canonical DAG's) but never hands one out: uniform draws draw
        again, walks and the searchers' rollouts pass them by. Memoized; the node's own path
        is tried first (a tenth of a millisecond), other construction orders after it."""
        got = self._realizable.get(node.state)
        if got is None:
            try:
                self.grammar.realize(node.state, prefer=self.actions_to(node)[1:])
                got = True
            except ValueError:
                got = False
            self._realizable[node.state] = got
        return got

    def productive(self, state) -> bool:
        """Can this state still reach a terminal? Depth-first, memoized."""
        if state[0] == "T":
            return True
        got = self._productive.get(state)
        if got is None:
            # Cheap sufficient test first: ending every open body completes the tool.
            s = state
            while s is not None and s[0] != "T":
                s = self.grammar.end_child(s)
            if s is not None:
                self._productive[state] = True
                return True
            got = False
            # End first: it finishes fastest when a completion exists.
            kids = sorted(self.grammar.transitions(state), key=lambda ac: ac[0][0] != "end")
            for _, child in kids:
                if self.productive(child):
                    got = True
                    break
            self._productive[state] = got
        return got

    def path_to(self, node: Node) -> list[Node]:
        """A representative root path (root first): the path by which the node was first reached."""
        out = [node]
        while out[-1].parent is not None:
            out.append(out[-1].parent)
        return out[::-1]

    def actions_to(self, node: Node) -> list:
        return [n.via for n in self.path_to(node)[1:]]

    def stable_id(self, node: Node) -> str:
        if node._stable is None:
            node._stable = "root" if node.state is None else self.grammar.stable_key(node.state)
        return node._stable

    # -- terminals -------------------------------------------------------------------

    @property
    def cache_path(self) -> Path:
        """Where the exact sweep is cached. Keyed by the grammar alone: SweepBalls and
        TorqueBolt share one space and one sweep."""
        return cache_dir() / f"space-{space_fingerprint(self.grammar)}.npz"

    @property
    def counted(self) -> bool:
        """The exact sweep is in memory or in the cache (count() will not sweep)."""
        return self._count is not None or self.cache_path.is_file()

    def count(self, progress=None, tick=None) -> SpaceCount:
        """The exact sweep, cached on disk per grammar (HOT_CACHE_DIR, default ~/.cache/hot)."""
        if self._count is None:
            path = self.cache_path
            if path.is_file():
                try:
                    self._count = SpaceCount.load(path)
                    self._count.task = self.task
                except Exception:   # a damaged cache is recomputed, never trusted
                    self._count = None
            if self._count is None:
                self._count = count_space(self.grammar, progress, tick)
                try:
                    self._count.save(path)
                except OSError:
                    pass
        return self._count

    @property
    def sweepable(self) -> bool:
        """Small enough for the exact sweep (config/space.yaml)."""
        import yaml
        from hot_core import config_dir
        limit = int(yaml.safe_load((config_dir() / "space.yaml").read_text())["sweep_max_head_links"])
        return self.grammar.tg.max_head_links <= limit

    def terminal_count(self) -> int | None:
        """Exact terminal count, or None for spaces too large to sweep (see `hot space --estimate`)."""
        if not self.sweepable:
            return None
        return self.count().terminals

    def terminal_at(self, index: int) -> Node:
        """Terminal `index` in a fixed enumeration order (mode-major); walks its representative path."""
        c = self.count()
        per_mode = c.per_mode["terminals"]
        if not 0 <= index < c.terminals:
            raise IndexError(f"terminal index {index} outside 0..{c.terminals - 1}")
        mode_i, local = divmod(index, per_mode)
        node = self.children(self.root)[mode_i].child
        # The enumerated path is productive by construction: step along it without
        # expanding (or testing) any sibling.
        for code in c.terminal_path(local):
            action = decode_action(code)
            node = self.node(self.grammar.apply(node.state, action), node, action)
        return node

    def sample_terminal(self, rng: np.random.Generator) -> Node:
        """A realizable terminal drawn uniformly (callers exclude seen ones by drawing again):
        an index into the exact sweep's enumeration, or, in spaces too large to sweep, a
        rejection draw from the overlap-free superset (hot_core.space.uniform), also exactly
        uniform; an unrealizable one (realizable) is drawn again."""
        while True:
            # a terminal no real construction builds is drawn again: uniform over the others
            if not self.sweepable:
                node = self.uniform_sampler().sample_node(rng)
            else:
                node = self.terminal_at(int(rng.integers(self.terminal_count())))
            if self.realizable(node):
                return node

    def uniform_sampler(self):
        """The exact uniform sampler of spaces too large to sweep (built once, about a second)."""
        if self._uniform is None:
            from hot_core.space.uniform import UniformSampler
            self._uniform = UniformSampler(self)
        return self._uniform

    def terminals(self) -> list[Node] | None:
        """Every terminal in enumeration order where the exact sweep exists (or is allowed);
        None for a space too large to list."""
        if not (self.sweepable or self.counted):
            return None
        every = (self.terminal_at(i) for i in range(self.count().terminals))
        return [t for t in every if self.realizable(t)]

    def walk(self, node: Node, choose, tries: int = 1000) -> Node:
        """Follow `choose(node, edges) -> edge` down to a realizable terminal, starting over
        where a walk ends at one no real construction builds (realizable)."""
        start = node
        for _ in range(tries):
            node = start
            while not node.terminal:
                node = choose(node, self.children(node)).child
            if self.realizable(node):
                return node
        raise ValueError(f"{tries} walks from {start!r} all ended at unrealizable terminals")

    # -- geometric features (hot_core.search.pooled) -------------------------------------
    # What a tool is, read off its canonical key: the rotation mode, the number of head
    # boxes, and each head box (place, size and orientation, one interned id; the mode
    # is left out of a box so that one box informs every mode).

    @staticmethod
    def terminal_features(terminal: Node) -> list:
        _, mode, heads, _ = terminal.key
        return [("mode", mode), ("size", len(heads))] + [("box", b) for b in heads]

    @staticmethod
    def edge_feature(node: Node, edge: Edge):
        """The feature an edge fixes: the mode it picks, the box it adds, or (End) the size."""
        if edge.action.kind == "rotation":
            return ("mode", edge.action.raw[1])
        if edge.action.kind == "add":
            return ("box", edge.child.key[3][-1][0])
        return ("size", node.key[1])

    def mode_twin(self, node: Node, mode: str) -> Node:
        """The same state under another rotation mode: the mode changes no geometry and no
        legality (module docstring), so the twin exists and has the same future."""
        k = node.key
        return self.node((k[0], mode) + k[2:] if node.terminal else (mode,) + k[1:])

    # -- designs ------------------------------------------------------------------------

    def structure(self, node: Node) -> dict:
        """The Design structure of a terminal node (dock labels of actual bodies)."""
        if not node.terminal:
            raise ValueError("only terminal nodes are complete structures")
        return self.grammar.realize(node.state, prefer=self.actions_to(node)[1:])

    def design(self, node: Node, **provenance):
        """The Design of a terminal. A terminal that no actual dock sequence builds (an
        artefact of merging ports by position and normal only, which the reference's keys
        share; a few percent of the 3-head space) gets a structure marked `unrealizable`:
        Design.from_dict refuses it, so evaluating it is an invalid evaluation, never a
        wrong tool."""
        from hot_core.design import Design
        try:
            structure = self.structure(node)
        except ValueError as exc:
            structure = {"rotation_mode": node.state[1], "links": [], "groups": [], "unrealizable": str(exc)}
        return Design(task=self.task, structure=structure,
                      provenance={"space_id": self.stable_id(node), **provenance})

    def node_for_structure(self, structure: dict) -> Node:
        mode, actions, _ = self.grammar.actions_from_structure(structure)
        node = next(e.child for e in self.children(self.root) if e.action.raw[1] == mode)
        for action in actions:
            node = next(e.child for e in self.children(node) if e.action.raw == action)
        return node


def cache_dir() -> Path:
    return Path(os.environ.get("HOT_CACHE_DIR") or Path.home() / ".cache" / "hot")


def space_fingerprint(g: Grammar) -> str:
    """Identifies a grammar + library for caches."""
    from hot_core.grammar import RULES_VERSION
    # The rules' version stands for the code that defines the space: bump it (grammar.py)
    # with any change to legality, placement or keys, and every cache is rebuilt.
    # the number of function groups shapes the space, their labels do not (a group's label is
    # its position): tasks with the same grammar share one sweep, whatever they call their functions
    text = repr((RULES_VERSION, SWEEP_FORMAT, g.tg.assets, g.tg.max_head_links, len(g.tg.functions),
                 g.tg.leaf_depth_delta, g.tg.rotation_modes, g.tg.one_piece, Path(g.lib.path).read_text()))
    return hashlib.sha256(text.encode()).hexdigest()[:16]
