"""Calibration and random draws are uniform over terminals: a chi-square test over a
partition of a swept space (rotation mode x which handle faces carry a box), which a
uniform random walk over live children (the former sampler of the spaces too large to
sweep; tests/test_space_uniform.py tests their exact sampler) fails on the same partition."""
import collections

import numpy as np
from scipy.stats import chi2

from hot_core.search import make_searcher
from hot_core.space import Space

DRAWS = 3000
ALPHA = 1e-3


def _cell(space, t):
    g, h = space.grammar, space.grammar.handle.half
    faces = []
    for b in t.key[2]:
        x0, y0, z0, x1, y1, z1 = g.boxes[b]
        face = ("z+" if z0 == h[2] else "z-" if z1 == -h[2] else "x+" if x0 == h[0] else
                "x-" if x1 == -h[0] else "cap" if y1 == -h[1] else None)
        if face:
            faces.append(face)
    return t.key[1], tuple(sorted(faces))


def _chi2(space, keys, sizes, without_replacement):
    T, n = sum(sizes.values()), len(keys)
    seen = collections.Counter(keys)
    stat = sum((seen.get(c, 0) - n * k / T) ** 2 / (n * k / T) for c, k in sizes.items())
    # sampling without replacement shrinks each cell's variance by (1 - n/T)
    return stat / (1.0 - n / T) if without_replacement else stat


def test_calibration_draws_are_uniform_and_a_walk_is_not():
    sp = Space.for_task("holding", max_head_links=2)   # the grammar-only fixture, 2 heads
    T = sp.terminal_count()
    sizes = collections.Counter(_cell(sp, sp.terminal_at(i)) for i in range(T))
    limit = chi2.ppf(1 - ALPHA, len(sizes) - 1)
    s = make_searcher("random", sp, DRAWS, seed=3)
    props = s.propose(DRAWS)
    assert len({p.terminal.key for p in props}) == DRAWS          # without replacement
    assert _chi2(sp, [_cell(sp, p.terminal) for p in props], sizes, True) < limit
    rng = np.random.default_rng(3)
    walk = [_cell(sp, sp.walk(sp.root, lambda n, e: e[int(rng.integers(len(e)))])) for _ in range(2 * DRAWS)]
    assert _chi2(sp, walk, sizes, False) > limit                   # the test has the power to fail
