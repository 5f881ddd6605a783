"""Geometric oracles: outcomes come from a terminal's boxes, never from its DAG path. On every
task with an `oracle:` section and a geometric_outcome() in its rules module (the others are
skipped, saying so); each task's own features are tested in tests/tasks/test_NAME.py."""
import numpy as np
import pytest
from task_path import TASKS, need_oracle

from hot_core.grammar import Grammar
from hot_core.search.config import oracle_config
from hot_core.search.geometric import GeometricOracle, census, dfs_census, task_oracle, terminal_geometry
from hot_core.space import Node, Space
from hot_core.tasks import load_task
from hot_core.tasks.boxes import TerminalGeometry

_SMALL: dict = {}


def small(name):
    """The task's space with at most 2 head links (small enough to sweep), once per process."""
    need_oracle(name)
    if name not in _SMALL:
        _SMALL[name] = Space.for_task(name, max_head_links=2)
    return _SMALL[name]


def oracle_tasks():
    return [n for n in TASKS if load_task(n).simulated and "oracle" in load_task(n).cfg]


@pytest.mark.parametrize("name", TASKS)
def test_outcome_depends_on_geometry_only(name):
    """Same tool, other DAG path or none at all, other box numbering: same outcome."""
    sp = small(name)
    stages = len(load_task(name).milestones)
    o = GeometricOracle(sp, 3, stages, task=name)
    other = Space(Grammar(sp.grammar.tg))      # its own box numbering
    n = sp.terminal_count()
    # intern the other space's boxes in another order: walk its terminals backwards first
    for i in range(n - 1, max(n - 400, -1), -1):
        other.terminal_at(i)
    o2 = GeometricOracle(other, 3, stages, task=name)
    rng = np.random.default_rng(0)
    differ = 0
    for i in rng.choice(n, min(n, 300), replace=False):
        t, t2 = sp.terminal_at(int(i)), other.terminal_at(int(i))
        differ += t.key != t2.key
        orphan = Node(t.state)                 # no parent: no path to read
        assert o(t) == o(orphan) == o2(t2)
    assert differ > 0                          # the keys really were numbered differently


@pytest.mark.parametrize("name", TASKS)
def test_census_counts_every_terminal(name):
    sp = small(name)
    stages = len(load_task(name).milestones)
    got = census(sp, name)
    o = GeometricOracle(sp, 0, stages, task=name)
    hist = [0] * (stages + 1)
    for i in range(sp.terminal_count()):
        ms, _ = o.geometry_outcome(terminal_geometry(sp, sp.terminal_at(i)))
        hist[ms] += 1
    assert got["milestone_histogram"] == hist and got["terminals"] == sp.terminal_count()
    assert got["successes"] == hist[stages] and o.successes == hist[stages]


@pytest.mark.parametrize("name", TASKS)
def test_the_full_walk_of_the_oracles_mode_matches_the_sweep_and_pruning_keeps_every_success(name):
    """dfs_census without pruning scores every terminal of the oracle's mode, as the sweep
    counts them; with the rules' geometric_viable it enters fewer states and finds the same
    successes."""
    sp = small(name)
    feature, viable, c = task_oracle(name)
    sweep = census(sp, name)
    full = dfs_census(sp, name, prune=False)
    mode = c["mode"] if c["mode"] in sp.grammar.tg.rotation_modes else sp.grammar.tg.rotation_modes[0]
    assert full["successes"] == sweep["per_mode_successes"][mode]
    assert full["terminals_scored"] == sp.count().per_mode["terminals"]
    if viable is None:
        pytest.skip(f"{name}: its rules module has no geometric_viable (no pruned census)")
    assert dfs_census(sp, name)["successes"] == full["successes"]


@pytest.mark.parametrize("name", TASKS)
def test_the_reference_tools_outcome_is_the_same_whatever_the_order_of_its_boxes_and_links(name):
    """Box order and construction order do not matter: the reference tool's boxes permuted, and
    the reference built by another order of its last two links where that builds the same tool
    (one terminal key), get one outcome (every milestone for the 4-head tasks' references; the
    oracle is a proxy, and not every reference meets its features: tests/tasks/)."""
    task = need_oracle(name)
    feature, _, c = task_oracle(name)
    sp = Space.for_task(name)
    st = task.reference_design(check=False).structure
    n1 = sp.node_for_structure(st)
    o = GeometricOracle(sp, 0, len(task.milestones), task=name)
    g = terminal_geometry(sp, n1)
    want = o.geometry_outcome(g)
    rng = np.random.default_rng(0)
    for _ in range(3):
        perm = rng.permutation(len(g.lo))
        assert feature(TerminalGeometry(g.mode, g.lo[perm], g.hi[perm], g.leaves[:, perm]), c) == want
    if len(st["links"]) < 2 or st["links"][-1]["parent"] != st["links"][-2]["parent"]:
        pytest.skip(f"{name}: its reference's last two links do not share a parent (no other order to build)")
    other = dict(st, links=list(st["links"]))
    other["links"][-2], other["links"][-1] = st["links"][-1], st["links"][-2]
    n2 = sp.node_for_structure(other)
    assert sp.grammar.actions_from_structure(st)[1] != sp.grammar.actions_from_structure(other)[1]
    assert n1.key == n2.key                    # two action orders, one canonical terminal
    assert o.geometry_outcome(terminal_geometry(sp, n2)) == want


def test_noise_rates_and_successes_never_hidden():
    """The oracle's noise (config/oracles.yaml), on the first task with an oracle on the task path."""
    if not oracle_tasks():
        pytest.skip("no task with a geometric oracle on the task path")
    name = oracle_tasks()[0]
    sp = small(name)
    cfg = oracle_config()["noise"]
    stages = len(load_task(name).milestones)
    o = GeometricOracle(sp, 5, stages, task=name)
    rng = np.random.default_rng(1)
    n = min(3000, sp.terminal_count())
    assert n >= 1000, f"{name}'s 2-head space has only {n} terminals"
    outs = [o(sp.terminal_at(int(i))) for i in rng.choice(sp.terminal_count(), n, replace=False)]
    invalid = sum(not x.valid for x in outs) / len(outs)
    infeasible = sum(x.valid and not x.feasible for x in outs) / len(outs)
    assert abs(invalid - cfg["invalid_rate"]) < 4 * np.sqrt(cfg["invalid_rate"] / n)
    assert abs(infeasible - cfg["infeasible_rate"]) < 4 * np.sqrt(cfg["infeasible_rate"] / n) + 0.002
    # the seed moves the noise, not the geometry
    o2 = GeometricOracle(sp, 6, stages, task=name)
    t = sp.terminal_at(17)
    assert o.geometry_outcome(terminal_geometry(sp, t)) == o2.geometry_outcome(terminal_geometry(sp, t))


def test_a_task_without_an_oracle_says_what_to_add():
    plain = [n for n in TASKS if load_task(n).simulated and "oracle" not in load_task(n).cfg]
    if not plain:
        pytest.skip("every simulated task on the task path has an oracle")
    with pytest.raises(ValueError, match="declares no geometric oracle: give .* an `oracle:` section"):
        task_oracle(plain[0])
