"""Geometric oracles: outcomes come from a terminal's boxes, never from its DAG path."""
import numpy as np
import pytest

from hot_core.search.config import oracle_config
from hot_core.search.geometric import GeometricOracle, TerminalGeometry, census, sweep_balls, torque_bolt
from hot_core.grammar import Grammar
from hot_core.space import Node, Space


def _geom(mode, boxes, leaves):
    b = np.asarray(boxes, float)
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], np.asarray([leaves], bool))


# jaws beside the bolt head (centre (0, -0.081035, 0), half 0.003), 0.5 mm clear on each side
JAW_M = (-0.010, -0.085, -0.005, -0.0035, -0.078, 0.005)
JAW_P = (0.0035, -0.085, -0.005, 0.010, -0.078, 0.005)


def test_torque_jaw_slot_is_the_feature():
    c = oracle_config()["tasks"]["torque_bolt"]
    assert torque_bolt(_geom("roll", [JAW_M, JAW_P], [True, True]), c) == (3, 1.0)
    # the right jaws on the wrong axis engage but cannot turn the bolt
    assert torque_bolt(_geom("pitch", [JAW_M, JAW_P], [True, True]), c) == (2, 0.999)
    # one jaw: engaged, not turning
    assert torque_bolt(_geom("roll", [JAW_M], [True]), c)[0] == 2
    # the second jaw 3 mm too far out: a slot too wide for the head
    wide = (0.0065, -0.085, -0.005, 0.013, -0.078, 0.005)
    assert torque_bolt(_geom("roll", [JAW_M, wide], [True, True]), c)[0] == 2
    # jaws that reach through the wall, or into the head, fail at once
    long_jaw = (0.0035, -0.100, -0.005, 0.010, -0.078, 0.005)
    assert torque_bolt(_geom("roll", [JAW_M, long_jaw], [True, True]), c) == (0, 0.0)
    into = (-0.002, -0.085, -0.005, 0.010, -0.078, 0.005)
    assert torque_bolt(_geom("roll", [into], [True]), c) == (0, 0.0)
    # far from the bolt: no milestone, progress grows as a box comes closer
    far = torque_bolt(_geom("roll", [(-0.01, -0.05, -0.01, 0.01, -0.04, 0.01)], [True]), c)
    nearer = torque_bolt(_geom("roll", [(-0.01, -0.065, -0.01, 0.01, -0.04, 0.01)], [True]), c)
    assert far[0] == nearer[0] == 0 and far[1] < nearer[1]


def test_sweep_needs_a_wide_face_with_two_lips():
    c = oracle_config()["tasks"]["sweep_balls"]
    face = (-0.001, -0.080, -0.020, 0.001, -0.040, 0.020)       # a panel across both balls
    lip_m = (-0.041, -0.080, -0.022, -0.001, -0.040, -0.020)
    lip_p = (-0.041, -0.080, 0.020, -0.001, -0.040, 0.022)
    assert sweep_balls(_geom("pitch", [face, lip_m, lip_p], [False, True, True]), c) == (3, 1.0)
    assert sweep_balls(_geom("roll", [face, lip_m, lip_p], [False, True, True]), c) == (2, 0.999)
    ms, prog = sweep_balls(_geom("pitch", [face, lip_m], [False, True]), c)
    assert ms == 2 and prog == pytest.approx(0.5)               # one lip of two
    narrow = (-0.001, -0.080, -0.008, 0.001, -0.040, 0.008)      # one ball wide, not two
    assert sweep_balls(_geom("pitch", [narrow], [True]), c)[0] == 1
    dig = (-0.001, -0.090, -0.020, 0.001, -0.040, 0.020)         # into the table
    assert sweep_balls(_geom("pitch", [dig], [True]), c) == (0, 0.0)


@pytest.fixture(scope="module")
def small():
    return Space.for_task("torque_bolt", max_head_links=2)


def test_outcome_depends_on_geometry_only(small):
    """Same tool, other DAG path or none at all, other box numbering: same outcome."""
    o = GeometricOracle(small, 3, 3, task="torque_bolt")
    other = Space(Grammar(small.grammar.tg))   # its own box numbering
    n = small.terminal_count()
    # intern the other space's boxes in another order: walk its terminals backwards first
    for i in range(n - 1, n - 400, -1):
        other.terminal_at(i)
    o2 = GeometricOracle(other, 3, 3, task="torque_bolt")
    rng = np.random.default_rng(0)
    differ = 0
    for i in rng.choice(n, 300, replace=False):
        t, t2 = small.terminal_at(int(i)), other.terminal_at(int(i))
        differ += t.key != t2.key
        orphan = Node(t.state)                 # no parent: no path to read
        assert o(t) == o(orphan) == o2(t2)
    assert differ > 0                          # the keys really were numbered differently


def test_census_counts_every_terminal(small):
    got = census(small, "torque_bolt")
    o = GeometricOracle(small, 0, 3, task="torque_bolt")
    hist = [0] * 4
    for i in range(small.terminal_count()):
        ms, _ = o.geometry_outcome(TerminalGeometry.of(small, small.terminal_at(i)))
        hist[ms] += 1
    assert got["milestone_histogram"] == hist and got["terminals"] == small.terminal_count()
    assert got["successes"] == hist[3] and o.successes == hist[3]


def test_noise_rates_and_successes_never_hidden(small):
    cfg = oracle_config()["noise"]
    o = GeometricOracle(small, 5, 3, task="torque_bolt")
    rng = np.random.default_rng(1)
    outs = [o(small.terminal_at(int(i))) for i in rng.choice(small.terminal_count(), 3000, replace=False)]
    invalid = sum(not x.valid for x in outs) / len(outs)
    infeasible = sum(x.valid and not x.feasible for x in outs) / len(outs)
    assert abs(invalid - cfg["invalid_rate"]) < 4 * np.sqrt(cfg["invalid_rate"] / 3000)
    assert abs(infeasible - cfg["infeasible_rate"]) < 4 * np.sqrt(cfg["infeasible_rate"] / 3000) + 0.002
    # the seed moves the noise, not the geometry
    o2 = GeometricOracle(small, 6, 3, task="torque_bolt")
    t = small.terminal_at(17)
    assert o.geometry_outcome(TerminalGeometry.of(small, t)) == o2.geometry_outcome(TerminalGeometry.of(small, t))
