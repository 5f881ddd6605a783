"""Grammar-level helpers for paths toward a known terminal (the estimators and the exact
uniform sampler share them): which head boxes a state holds, and the steps out of a state
that can still lead to a terminal made of given boxes."""
from __future__ import annotations

from hot_core.grammar import Grammar


def boxes_of(state) -> frozenset:
    if state[0] == "T":
        return frozenset(state[2])
    return frozenset(b >> 4 for b in state[2])



def steps_toward(g: Grammar, state, allowed: frozenset):
    """The transitions out of `state` that can still lie on a path to a target whose head
    boxes are `allowed` (boxes_of(target)): End, and AddLinks that add one of those boxes
    (bodies are never removed)."""
    n_links = len(allowed)
    for action, child in g.transitions(state):
        if action[0] == "add" and (child[1] > n_links or child[3][-1][0] not in allowed):
            continue
        yield action, child
