"""Chi-square p-values of the exact uniform sampler (hot_core.space.uniform) against exact
enumerations, with more draws than the tests take (the README's figures):

    .venv/bin/python tests/uniform_pvalues.py [--skip-3head]

- the sweepable 4-head grammar of tests/test_space_uniform.py (partitions: mode x heads x
  N(T), and mode x which handle faces carry a box), 5,000 and 20,000 draws, and the
  p-values of a uniform walk and of a sampler without the 1/N(T) correction (5,000 each);
- the swept 3-head space (the grammar-only fixture with 3 heads: the bolt task's grammar), the sampler itself (not the sweep's enumeration)
  against the sweep: mode x heads x handle faces, 20,000 draws (the sweep first, about
  45 s on a cold cache).
"""
import argparse
import collections
import json
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv=None):
    sys.path.insert(0, str(HERE.parent))
    sys.path.insert(0, str(HERE))
    os.environ["HOT_TASK_PATH"] = os.pathsep.join(p for p in (str(HERE / "fixtures" / "tasks"), os.environ.get("HOT_TASK_PATH")) if p)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-3head", action="store_true")
    args = ap.parse_args(argv)
    import numpy as np
    import test_space_uniform as T
    from hot_core.space import Space
    from hot_core.space.uniform import UniformSampler

    out = {}
    sp = Space.for_task("holding", **T.SMALL4)
    paths = T._paths_per_terminal(sp)
    for seed, n in ((5, 5000), (11, 20000)):
        rng = np.random.default_rng(seed)
        t = time.perf_counter()
        keys = [sp.sample_terminal(rng).key for _ in range(n)]
        out[f"4-head fixture, sampler, seed {seed}, {n} draws"] = dict(T._p_values(sp, paths, keys),
                                                                       seconds=round(time.perf_counter() - t, 1))
    rng = np.random.default_rng(5)
    walk = [sp.walk(sp.root, lambda n, e: e[int(rng.integers(len(e)))]).key for _ in range(5000)]
    out["4-head fixture, uniform walk, seed 5, 5000 draws"] = T._p_values(sp, paths, walk)
    s, rng, real = UniformSampler(sp), np.random.default_rng(5), []
    while len(real) < 5000:
        got = s.attempt(rng)
        if got is not None:
            real.append(got[2])
    out["4-head fixture, no 1/N(T) correction, seed 5, 5000 draws"] = T._p_values(sp, paths, real)
    print(json.dumps(out), flush=True)
    if args.skip_3head:
        return 0
    sp = Space.for_task("holding", max_head_links=3)
    c = sp.count()
    cells = collections.Counter()
    for i in range(c.per_mode["terminals"]):
        k = sp.terminal_at(i).key
        cells[(len(k[2]), T._faces(sp, k))] += 1
    sizes = {(m,) + cell: n for cell, n in cells.items() for m in sp.grammar.tg.rotation_modes}
    s, rng = UniformSampler(sp), np.random.default_rng(7)
    t = time.perf_counter()
    draws = collections.Counter()
    for _ in range(20000):
        _, _, k = s.sample(rng)
        draws[(k[1], len(k[2]), T._faces(sp, k))] += 1
    out["3-head space, sampler, seed 7, 20000 draws (mode x heads x handle faces)"] = {
        "cells": len(sizes), "p": T._chi2_p(draws, sizes), "seconds": round(time.perf_counter() - t, 1)}
    print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
