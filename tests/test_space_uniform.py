"""Exact uniform draws for spaces too large to sweep (hot_core.space.uniform): the
superset's path counts, the abstraction they rest on, uniformity against an exact
enumeration (a 4-head grammar small enough to sweep), the size estimate, and the wiring
into Space.sample_terminal and Dag.sample_unseen."""
import collections

import numpy as np
import pytest
from scipy.stats import chi2

from hot_core.search.dag import Dag
from hot_core.space import Space
from hot_core.space.estimate import count_paths_to
from hot_core.space.uniform import UniformSampler, estimate_terminals

ALPHA = 1e-3
# A 4-head grammar whose exact sweep takes seconds (48,074 terminals per mode): panels and
# small cuboids, one group, leaf depths within 1, two rotation modes.
SMALL4 = dict(max_head_links=4, assets=["small_cuboid", "panel"], functions=["a"], leaf_depth_delta=1,
              rotation_modes=["roll", "pitch"])


@pytest.fixture(scope="module")
def small4():
    sp = Space.for_task("holding", **SMALL4)
    assert not sp.sweepable          # so sample_terminal takes the new sampler
    return sp


def _real_step(g, state, action):
    for act, child in g.transitions(state, only=action):
        if act == action:
            return child
    return None


def _enumerate_superset(sp):
    """Every superset path of one mode, followed with the real grammar: (superset paths,
    real paths, sum over real paths of 1/N(T), distinct terminals)."""
    s, g = sp.uniform_sampler(), sp.grammar
    out = {"super": 0, "real": 0, "weight": 0.0}
    terms = {}

    def dfs(state, a):
        if a == "T":
            out["real"] += 1
            n = terms.get(state) or terms.setdefault(state, count_paths_to(sp, state))
            out["weight"] += 1.0 / n
            return
        cum, picks = s._draw_table(a, state[3][-1][5])
        assert cum[-1] == s.count(a)         # the table sums to the state's count
        for action, child, c in picks:
            acts = [action] if action[0] == "end" else [("add", action[1], ci, action[3]) for ci in action[2]]
            for act in acts:
                nxt = _real_step(g, state, act)
                if nxt is None:
                    out["super"] += c        # the whole superset subtree below a refused step
                else:
                    if a != "T" and child != "T":
                        assert s.abstract(nxt) == child   # the abstraction follows the real state
                    dfs(nxt, child)

    dfs(s._init_state, s.abstract(s._init_state))
    out["super"] += out["real"]
    return out, terms


def test_superset_count_is_the_space_where_nothing_can_overlap():
    # one head on the handle: no overlap test ever runs, so superset = real, N(T) = 1
    sp = Space.for_task("holding")
    s = sp.uniform_sampler()
    assert len(s.modes) * s.p_super == sp.terminal_count() == 120


@pytest.mark.parametrize("task,overrides", [("torque_bolt", {"max_head_links": 2}),
                                            ("holding", dict(SMALL4, max_head_links=3))])
def test_superset_enumeration_is_exact(task, overrides):
    """Walking every superset path: the counts add up, every real path is one of them, and
    sum 1/N(T) over real paths is the exact sweep's terminal count."""
    sp = Space.for_task(task, **overrides)
    out, terms = _enumerate_superset(sp)
    per_mode = sp.count().per_mode["terminals"]
    assert out["super"] == sp.uniform_sampler().p_super
    assert len(terms) == per_mode
    assert out["weight"] == pytest.approx(per_mode, rel=1e-9)
    assert sum(terms.values()) == out["real"]


@pytest.mark.parametrize("task", ["scoop_balls", "hammer_extract_nail", "torque_bolt"])
def test_overlap_is_the_only_box_dependent_rule(task):
    """Along random real walks, the grammar's legal actions are exactly the superset's
    actions minus those whose new box overlaps a placed body other than the cursor, and
    every legal child has the abstract state the superset predicts."""
    sp = Space.for_task(task)
    s, g = sp.uniform_sampler(), sp.grammar
    rng = np.random.default_rng(4)
    checked = 0
    for _ in range(12):
        state = g.initial_state(s.modes[int(rng.integers(len(s.modes)))])
        while state[0] != "T":
            a = s.abstract(state)
            desc = state[3][-1][5]
            real = dict(g.transitions(state))
            cum, picks = s._draw_table(a, desc)
            expect = {}
            for action, child, _ in s._choices(a, desc):
                for ci in ([None] if action[0] == "end" else action[2]):
                    act = action if ci is None else ("add", action[1], ci, action[3])
                    expect[act] = child
            assert set(real) <= set(expect)
            cbox = state[3][-1][0]
            c0 = g.boxes[cbox]
            centre = [(c0[i] + c0[i + 3]) // 2 for i in range(3)]
            placed = [g.boxes[b >> 4] for b in state[2] if b >> 4 != cbox]
            if len(state[3]) > 1:
                placed.append(g.boxes[state[3][0][0]])
            kids = {(p, k[7]): k for p, _, ks in g._expansion(desc) for k in ks}
            for act, child in expect.items():
                if act in real:
                    nxt = real[act]
                    assert (child == "T") == (nxt[0] == "T")
                    if child != "T":
                        assert s.abstract(nxt) == child
                    continue
                k = kids[(act[1], act[2])]
                box = [centre[i] + k[i] - k[3 + i] for i in range(3)] + [centre[i] + k[i] + k[3 + i] for i in range(3)]
                assert any(all(box[i] < b[i + 3] and b[i] < box[i + 3] for i in range(3)) for b in placed), act
                checked += 1
            # step on along a legal action that still leads to a terminal (a productive child)
            live = [c for act, c in real.items() if sp.productive(c)]
            state = live[int(rng.integers(len(live)))]
    assert checked > 0                        # some overlap refusals were seen and explained


def _paths_per_terminal(sp):
    """Every terminal of the space with its exact number of root paths N(T), by a forward
    count over the whole DAG, layer by layer (an independent check of the sampler's
    counting; the mode changes nothing, so one mode is counted and copied to the others)."""
    g = sp.grammar
    modes = g.tg.rotation_modes
    layer, out = {g.initial_state(modes[0]): 1}, collections.Counter()
    while layer:
        nxt = collections.defaultdict(int)
        for state, c in layer.items():
            for _, child in g.transitions(state):
                if child[0] == "T":
                    out[child] += c
                else:
                    nxt[child] += c
        layer = nxt
    return {(k[0], m) + k[2:]: n for k, n in out.items() for m in modes}


def _faces(sp, key):
    """Which handle faces carry a box."""
    g, h = sp.grammar, sp.grammar.handle.half
    faces = []
    for b in key[2]:
        x0, y0, z0, x1, y1, z1 = g.boxes[b]
        face = ("z+" if z0 == h[2] else "z-" if z1 == -h[2] else "x+" if x0 == h[0] else
                "x-" if x1 == -h[0] else "cap" if y1 == -h[1] else None)
        if face:
            faces.append(face)
    return tuple(sorted(faces))


# Two partitions of the terminals: rotation mode x number of heads x N(T) (a sampler that
# forgets the 1/N(T) correction over-draws the terminals with many paths), and rotation
# mode x which handle faces carry a box.
PARTITIONS = {"heads_paths": lambda sp, key, n: (key[1], len(key[2]), n),
              "faces": lambda sp, key, n: (key[1], _faces(sp, key))}


def _chi2_p(counts, sizes, min_expected=5.0):
    """Pearson's chi-square p-value of draws `counts` against exact cell sizes; cells whose
    expected count is below `min_expected` are pooled into one."""
    n, T = sum(counts.values()), sum(sizes.values())
    assert set(counts) <= set(sizes)          # nothing outside the space
    obs, exp, rest_o, rest_e = [], [], 0, 0.0
    for c, k in sizes.items():
        e = n * k / T
        if e < min_expected:
            rest_o, rest_e = rest_o + counts.get(c, 0), rest_e + e
        else:
            obs.append(counts.get(c, 0))
            exp.append(e)
    if rest_e > 0:
        obs.append(rest_o)
        exp.append(rest_e)
    stat = sum((o - e) ** 2 / e for o, e in zip(obs, exp))
    return float(chi2.sf(stat, len(obs) - 1))


@pytest.fixture(scope="module")
def exact4(small4):
    paths = _paths_per_terminal(small4)
    assert len(paths) == small4.count().terminals                  # the same terminals as the sweep
    rng = np.random.default_rng(0)
    keys = list(paths)
    for i in rng.choice(len(keys), 20, replace=False):             # and the sampler's path counter agrees
        assert count_paths_to(small4, keys[i]) == paths[keys[i]]
    return paths


def _p_values(sp, paths, keys):
    out = {}
    for name, cell in PARTITIONS.items():
        sizes = collections.Counter(cell(sp, k, n) for k, n in paths.items())
        out[name] = _chi2_p(collections.Counter(cell(sp, k, paths[k]) for k in keys), sizes)
    return out


DRAWS = 5000


def test_four_head_draws_are_uniform(small4, exact4):
    rng = np.random.default_rng(5)
    draws = [small4.sample_terminal(rng) for _ in range(DRAWS)]
    assert all(t.terminal and small4.path_to(t)[0] is small4.root for t in draws)
    p = _p_values(small4, exact4, [t.key for t in draws])
    assert min(p.values()) > ALPHA, p


def test_the_uniformity_test_can_fail(small4, exact4):
    """The same test rejects a uniform walk over live children and a sampler that accepts
    every real path (no 1/N(T) correction)."""
    rng = np.random.default_rng(5)
    walk = [small4.walk(small4.root, lambda n, e: e[int(rng.integers(len(e)))]).key for _ in range(DRAWS)]
    assert min(_p_values(small4, exact4, walk).values()) < ALPHA
    s = UniformSampler(small4)
    rng = np.random.default_rng(5)
    real = []
    while len(real) < DRAWS:
        got = s.attempt(rng)
        if got is not None:
            real.append(got[2])
    assert _p_values(small4, exact4, real)["heads_paths"] < ALPHA


def test_estimate_matches_the_exact_counts(small4):
    for sp in (small4, Space.for_task("torque_bolt", max_head_links=2)):
        exact = sp.count().terminals
        est = estimate_terminals(sp, 3000, seed=2)
        assert abs(est["terminals"] - exact) <= 4 * est["terminals_stderr"], (est, exact)
        # walks that end in a tool End refuses (not one piece) count zero: a wider spread than
        # a space without dead ends, still a few per cent
        assert est["terminals_stderr"] < 0.08 * exact
        assert 0 < est["acceptance_rate"] < 1


def test_sample_unseen_is_uniform_over_the_rest_and_ends():
    """With all but a few terminals seen, the draw is uniform among the few (no rollout),
    and None once every terminal is seen."""
    sp = Space.for_task("holding")
    every = sp.terminals()
    keep = [every[i] for i in (3, 50, 97, 118)]
    counts = collections.Counter()
    rng = np.random.default_rng(6)
    for _ in range(400):
        dag = Dag(sp)
        for t in every:
            if t not in keep:
                dag.disable(t)
        counts[dag.sample_unseen(rng, 8).key] += 1
    assert _chi2_p(counts, {t.key: 1 for t in keep}) > ALPHA
    dag = Dag(sp)
    got = {dag.sample_unseen(rng, 8).key for _ in range(len(every))}
    assert len(got) == len(every) and dag.sample_unseen(rng, 8) is None
