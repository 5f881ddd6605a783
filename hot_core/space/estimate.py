"""Unbiased estimates of design-space sizes too large to sweep (4-head grammars).

Method (Knuth's tree-size estimator, corrected for a DAG): walk from the mode
node to a terminal, choosing uniformly among productive children, so a path
prefix pi to node v has probability p(pi) = prod 1/deg. A node v has N(v)
distinct root paths; then 1 / (p(pi) N(v)) has expectation sum_v 1 over the
nodes of v's layer, and deg(v) / (p(pi) N(v)) estimates the layer's edges.
N(v) is exact: a depth-first count of paths restricted to states whose bodies
are a subset of v's (bodies are never removed, so every ancestor of v is such a
state). Checked against the exact sweep on the 3-head space
(tests/test_space_estimate.py).
"""
from __future__ import annotations

import math
import time

import numpy as np

from hot_core.grammar import Grammar
from hot_core.space.dag import Space
from hot_core.space.paths import boxes_of, steps_toward


def count_paths_to(space: Space, target) -> int:
    """Number of distinct paths in the canonical DAG from the mode node to `target`."""
    g = space.grammar
    allowed = boxes_of(target)
    memo = {}

    def paths(state) -> int:
        if state == target:
            return 1
        if state[0] == "T":
            return 0
        got = memo.get(state)
        if got is not None:
            return got
        total = 0
        for _, child in steps_toward(g, state, allowed):
            total += paths(child)
        memo[state] = total
        return total

    return paths(g.initial_state(target[1] if target[0] == "T" else target[0]))


def estimate_space(g: Grammar, samples: int = 1000, seed: int = 0, progress=None) -> dict:
    space = Space(g)
    rng = np.random.default_rng(seed)
    mode_node = space.children(space.root)[0].child
    t0 = time.perf_counter()
    term_x, node_x, edge_x = [], [], []
    for i in range(samples):
        node, logp = mode_node, 0.0
        nodes_sum = 1.0          # the mode node itself, reached with probability 1
        edges_sum = 0.0
        while True:
            edges = space.children(node)
            if node is not mode_node:
                w = math.exp(logp) / count_paths_to(space, node.state)
                nodes_sum += w
                edges_sum += w * len(edges) if not node.terminal else 0.0
            else:
                edges_sum += len(edges)
            if node.terminal:
                term_x.append(w)
                break
            logp += math.log(len(edges))
            node = edges[int(rng.integers(len(edges)))].child
        node_x.append(nodes_sum)
        edge_x.append(edges_sum)
        if progress and (i + 1) % 100 == 0:
            progress(i + 1, samples)
    modes = len(g.tg.rotation_modes)

    def est(xs, scale=1.0, offset=0.0):
        xs = np.asarray(xs)
        return {"estimate": round(offset + scale * float(xs.mean())),
                "stderr": round(scale * float(xs.std(ddof=1) / math.sqrt(len(xs))))}

    t = est(term_x, modes)
    return {"task": g.tg.task, "method": "knuth-dag-estimator", "samples": samples, "seed": seed,
            "terminals": t["estimate"], "terminals_stderr": t["stderr"],
            "nodes": est(node_x, modes, 1)["estimate"], "nodes_stderr": est(node_x, modes)["stderr"],
            "edges": est(edge_x, modes, modes)["estimate"], "edges_stderr": est(edge_x, modes)["stderr"],
            "seconds": round(time.perf_counter() - t0, 2)}
