"""Exactly uniform terminal draws, and a tight size estimate, for spaces too large to sweep.

Rejection sampling from an overlap-free superset whose path counts are exact.

In `Grammar.transitions` and `Grammar.end_child`, only one test reads the boxes of a
state: an added box must not overlap the bodies already placed. Every other rule (the
group flags, a group's leaf-depth range against the task's delta, the remaining and
missing links, End's rules on the stack, the groups and the leaves) and the candidate
placements themselves (`Grammar._expansion` of the cursor's port descriptor, with the
child's descriptor) read only an *abstract state*:

    (n_links, per stack entry (group, is_leaf, port descriptor), per group (min, max leaf depth))

(an entry's depth is its position on the stack). Drop the overlap test and the number of
action sequences from a state to a terminal, P(abstract state), is a small memoized
recursion over abstract states: the *superset* of paths, of which the grammar's own
paths (mode node to terminal, every step legal) are a subset.

A draw: pick a rotation mode uniformly (the mode changes no legality), then walk from the
mode node choosing each action with probability P(child) / P(current), i.e. one superset
path uniformly out of P_super = P(initial state); apply each action with the real grammar
and restart as soon as it refuses one (an overlap). A real path that ends in terminal T is
one of N(T) real paths to T (N(T) the number of distinct paths from the mode node to T in
the canonical DAG, `hot_core.space.estimate.count_paths_to`); exactly one of them is the first in
the order Grammar.transitions yields actions, and only that one is accepted (`first_path`:
a reachability search over T's own boxes, cheaper than counting the N(T) paths, and no
coin to throw). Each terminal is then returned with probability exactly 1 / P_super per
attempt: uniform. A path whose every step is legal and that ends in a terminal visits only
productive states, so T and its path are in the space as `Space.children` expands it.

The same attempts estimate the size: an attempt is accepted with probability exactly
T_mode / P_super, so modes x P_super x the acceptance rate is an unbiased estimate of the
terminal count with a binomial standard error (`estimate_terminals`).
"""
from __future__ import annotations

import bisect
import math
import time

import numpy as np

from hot_core.space.paths import boxes_of, steps_toward


class UniformSampler:
    """Exact uniform terminals of a `Space` by rejection from the overlap-free superset.

    Abstract states are compressed further: a port descriptor enters them as its class at
    level r, r = the links still allowed. Two descriptors share a level-r class when their
    expansions agree up to r further AddLinks: the same multiset, over open ports, of
    (level r-1 class of the ports left after, multiset of level r-1 classes of the
    candidate children). Level 0 is one class. A descriptor's future under at most r more
    links depends only on its level-r class, so the counts are exact; the rotated copies
    of a body, which the handle frame keeps apart, fall into one class (a dozen classes
    per level instead of ~1,700 descriptors).
    """

    def __init__(self, space):
        self.space = space
        self.g = space.grammar
        self._cls: dict = {}       # (level, descriptor) -> class id
        self._sig: dict = {}       # class signature -> class id
        self._rep: list = []       # class id -> a descriptor of that class
        self._ports: dict = {}     # (level, descriptor) -> grouped expansion
        self._count: dict = {}     # abstract state -> superset paths to a terminal
        self._table: dict = {}     # (abstract state, cursor descriptor) -> draw table
        self.attempts = 0          # superset paths drawn
        self.real = 0              # of which every step was legal (they end in a terminal)
        self.accepted = 0
        g = self.g
        self.modes = tuple(g.tg.rotation_modes)
        self._init_state = g.initial_state(self.modes[0])
        self.p_super = self.count(self.abstract(self._init_state))

    # -- descriptor classes -----------------------------------------------------------

    def cls(self, level: int, desc: int) -> int:
        key = (level, desc)
        got = self._cls.get(key)
        if got is None:
            if level == 0:
                sig = (0,)
            else:
                sig = (level, tuple(sorted((after_c, tuple(sorted((kc, len(cis)) for kc, cis in kids)))
                                           for _, after_c, kids in self.ports(level, desc))))
            got = self._sig.get(sig)
            if got is None:
                got = self._sig[sig] = len(self._rep)
                self._rep.append(desc)
            self._cls[key] = got
        return got

    def ports(self, level: int, desc: int) -> tuple:
        """The expansion of `desc` with `level` links left, children grouped by class:
        ((port idx, level-1 class of the ports after, ((child class, cand idxs), ...)), ...)."""
        key = (level, desc)
        got = self._ports.get(key)
        if got is None:
            out = []
            for port_idx, after, kids in self.g._expansion(desc):
                by: dict = {}
                for kid in kids:
                    by.setdefault(self.cls(level - 1, kid[6]), []).append(kid[7])
                out.append((port_idx, self.cls(level - 1, after), tuple((c, tuple(v)) for c, v in sorted(by.items()))))
            got = self._ports[key] = tuple(out)
        return got

    def abstract(self, state) -> tuple:
        """The box-free part of a partial state that all legality but the overlap test
        reads, descriptors as their classes at the level of the links still allowed."""
        _, n_links, _, stack, groups = state
        r = self.g.max_links - n_links
        return (n_links, tuple((e[2], e[4], self.cls(r, e[5])) for e in stack), tuple((lo, hi) for _, lo, hi in groups))

    # -- the superset ----------------------------------------------------------------

    def _choices(self, a, desc):
        """Children of abstract state `a` whose cursor is descriptor `desc` (of the cursor's
        class): (('end',), child, 1) and (('add', port, cand idxs, starts), child, len(cand idxs))."""
        g = self.g
        n_links, stack, groups = a
        cgroup, cleaf, _ = stack[-1]
        cdepth = len(stack) - 1
        out = []
        missing = g.n_groups - len(groups)
        r = g.max_links - n_links
        if r > 0:
            flags = g.add_flags(cgroup, groups[cgroup][0] if cgroup >= 0 else None, cdepth, r, missing)
            if flags:
                rep = self._rep
                base = tuple((eg, el, self.cls(r - 1, rep[ec])) for eg, el, ec in stack[:-1])
                for port_idx, after_c, kids in self.ports(r, desc):
                    parent = (cgroup, False, after_c)
                    for kc, cis in kids:
                        for starts in flags:
                            if starts:
                                grp, new_groups = len(groups), groups + ((None, None),)
                            else:
                                grp, new_groups = cgroup, groups
                            child = (n_links + 1, base + (parent, (grp, True, kc)), new_groups)
                            out.append((("add", port_idx, cis, starts), child, len(cis)))
        end = self._end(a)
        if end is not None:
            out.append((("end",), end, 1))
        return out

    def _end(self, a):
        """End on an abstract state: the mirror of Grammar.end_child; 'T' for a terminal."""
        g = self.g
        n_links, stack, groups = a
        cgroup, cleaf, _ = stack[-1]
        if len(stack) == 1:
            return "T" if len(groups) == g.n_groups and n_links > 0 else None
        if cleaf:
            if cgroup < 0:
                return None
            cdepth = len(stack) - 1
            g_min, g_max = groups[cgroup]
            lo = cdepth if g_min is None else min(g_min, cdepth)
            hi = cdepth if g_max is None else max(g_max, cdepth)
            if hi - lo > g.delta:
                return None
            groups = groups[:cgroup] + ((lo, hi),) + groups[cgroup + 1:]
        return (n_links, stack[:-1], groups)

    def count(self, a) -> int:
        """Superset action sequences from abstract state `a` to a terminal (exact)."""
        if a == "T":
            return 1
        got = self._count.get(a)
        if got is None:
            desc = self._rep[a[1][-1][2]]
            got = sum(mult * self.count(child) for _, child, mult in self._choices(a, desc))
            self._count[a] = got
        return got

    TABLE_LIMIT = 200_000   # draw tables kept (per abstract state and cursor descriptor)

    def _draw_table(self, a, desc):
        key = (a, desc)
        t = self._table.get(key)
        if t is None:
            cum, picks, total = [], [], 0
            for action, child, mult in self._choices(a, desc):
                c = self.count(child)
                if c:
                    total += mult * c
                    cum.append(total)
                    picks.append((action, child, c))
            if len(self._table) >= self.TABLE_LIMIT:
                self._table.clear()
            t = self._table[key] = (cum, picks)
        return t

    # -- draws --------------------------------------------------------------------------

    def attempt(self, rng: np.random.Generator):
        """One superset path drawn uniformly, followed with the real grammar.
        Returns (mode index, actions, terminal state) if every step was legal, else None."""
        g = self.g
        self.attempts += 1
        mode_i = int(rng.integers(len(self.modes)))
        state = g.initial_state(self.modes[mode_i])
        a = self.abstract(state)
        actions = []
        while a != "T":
            cum, picks = self._draw_table(a, state[3][-1][5])
            r = int(rng.integers(cum[-1]))
            j = bisect.bisect_right(cum, r)
            action, child, c = picks[j]
            if action[0] == "add":
                r -= cum[j - 1] if j else 0
                action = ("add", action[1], action[2][r // c], action[3])
            nxt = None
            for act, s in g.transitions(state, only=action):
                if act == action:
                    nxt = s
                    break
            if nxt is None:
                return None          # the overlap test refused it
            actions.append(action)
            state, a = nxt, child
        self.real += 1
        return mode_i, actions, state

    def first_path(self, mode_i: int, actions, target) -> bool:
        """Is `actions` the first of the N(target) paths from the mode node to `target`, in
        the order Grammar.transitions yields actions? Exactly one path is, so accepting
        only that one accepts each terminal with probability 1 / N(T) of its real paths,
        without counting them: at each step, no earlier action may still reach `target`."""
        g = self.g
        allowed = boxes_of(target)
        memo: dict = {}

        def reaches(state) -> bool:
            if state == target:
                return True
            if state[0] == "T":
                return False
            got = memo.get(state)
            if got is None:
                got = memo[state] = any(reaches(c) for _, c in steps_toward(g, state, allowed))
            return got

        state = g.initial_state(self.modes[mode_i])
        for drawn in actions:
            for action, child in steps_toward(g, state, allowed):
                if action == drawn:
                    state = child
                    break
                if reaches(child):
                    return False
            else:  # pragma: no cover - the drawn path is legal by construction
                raise AssertionError("a drawn action the grammar does not offer")
        return True

    def sample(self, rng: np.random.Generator):
        """(mode index, actions, terminal state), uniform over the space's terminals."""
        while True:
            got = self.attempt(rng)
            if got is not None and self.first_path(*got):
                self.accepted += 1
                return got

    def sample_node(self, rng: np.random.Generator):
        """The Space node of a uniform terminal, reached along the drawn path."""
        mode_i, actions, _ = self.sample(rng)
        sp = self.space
        node = sp.children(sp.root)[mode_i].child
        for action in actions:
            node = sp.node(self.g.apply(node.state, action), node, action)
        return node

    def stats(self) -> dict:
        return {"p_super_per_mode": self.p_super, "abstract_states": len(self._count),
                "descriptor_classes": len(self._rep), "attempts": self.attempts,
                "real_paths": self.real, "accepted": self.accepted}


def estimate_terminals(space, samples: int, seed: int = 0, progress=None) -> dict:
    """The terminal count from `samples` sampler attempts: each attempt is accepted with
    probability exactly T_mode / P_super, so modes x P_super x the acceptance rate is
    unbiased, with the binomial standard error. Also the sampler's cost per accepted draw,
    measured on the same attempts."""
    t0 = time.perf_counter()
    sampler = space.uniform_sampler() if hasattr(space, "uniform_sampler") else UniformSampler(space)
    t_dp = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    accepted = real = 0
    t1 = time.perf_counter()
    for i in range(samples):
        got = sampler.attempt(rng)
        if got is not None:
            real += 1
            accepted += sampler.first_path(*got)
        if progress and (i + 1) % 10000 == 0:
            progress(i + 1, samples)
    t_draw = time.perf_counter() - t1
    p = accepted / samples
    scale = len(sampler.modes) * sampler.p_super
    se = math.sqrt(p * (1 - p) / (samples - 1)) if samples > 1 else float("nan")
    return {"task": space.task, "method": "superset-rejection", "samples": samples, "seed": seed,
            "terminals": round(scale * p), "terminals_stderr": round(scale * se),
            "terminals_per_mode": round(sampler.p_super * p),
            "superset_paths_per_mode": sampler.p_super, "abstract_states": len(sampler._count),
            "descriptor_classes": len(sampler._rep),
            "real_paths": real, "accepted": accepted, "acceptance_rate": round(p, 6),
            "ms_per_accepted_draw": round(1000 * t_draw / accepted, 2) if accepted else None,
            "seconds_setup": round(t_dp, 2), "seconds": round(time.perf_counter() - t0, 2)}
