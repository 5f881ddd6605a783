"""Geometric oracles: outcomes come from a terminal's boxes, never from its DAG path."""
import numpy as np
import pytest

from hot_core.search.config import oracle_config
from hot_core.search.geometric import GeometricOracle, census, task_oracle, terminal_geometry
from hot_core.tasks import load_task
from hot_core.tasks.boxes import TerminalGeometry
from hot_core.tasks.sweep_balls import geometric_outcome as sweep_balls
from hot_core.tasks.torque_bolt import geometric_outcome as torque_bolt
from hot_core.grammar import Grammar
from hot_core.space import Node, Space


def _geom(mode, boxes, leaves):
    b = np.asarray(boxes, float)
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], np.asarray([leaves], bool))


# jaws beside the bolt head (centre (0, -0.081035, 0), half 0.003), 0.5 mm clear on each side
JAW_M = (-0.010, -0.085, -0.005, -0.0035, -0.078, 0.005)
JAW_P = (0.0035, -0.085, -0.005, 0.010, -0.078, 0.005)


def test_torque_jaw_slot_is_the_feature():
    c = load_task("torque_bolt").cfg["oracle"]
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
    c = load_task("sweep_balls").cfg["oracle"]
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
        ms, _ = o.geometry_outcome(terminal_geometry(small, small.terminal_at(i)))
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
    assert o.geometry_outcome(terminal_geometry(small, t)) == o2.geometry_outcome(terminal_geometry(small, t))


# -- the 4-head oracles ----------------------------------------------------------------------
# ScoopBalls' reference scoop (mm, handle frame): a base panel on the end cap as the back wall,
# two side walls and a floor butt-joined to its edges
S_BACK = (-0.001, -0.080, -0.020, 0.001, -0.040, 0.020)
S_SIDE_M = (-0.041, -0.080, -0.022, -0.001, -0.040, -0.020)
S_SIDE_P = (-0.041, -0.080, 0.020, -0.001, -0.040, 0.022)
S_FLOOR = (-0.041, -0.080, -0.020, -0.001, -0.078, 0.020)
SCOOP = [S_BACK, S_SIDE_M, S_SIDE_P, S_FLOOR]


def test_scoop_cavity_is_the_feature():
    from hot_core.tasks.scoop_balls import geometric_outcome as scoop_balls
    c = load_task("scoop_balls").cfg["oracle"]
    leaves = [False, True, True, True]
    assert scoop_balls(_geom("pitch", SCOOP, leaves), c) == (3, 1.0)
    assert scoop_balls(_geom("roll", SCOOP, leaves), c) == (2, 0.999)      # the mode gates the lift
    # near misses: one side wall (sweep, not lift), no side walls, no back wall, a floor too thick
    assert scoop_balls(_geom("pitch", [S_BACK, S_SIDE_M, S_FLOOR], [False, True, True]), c)[0] == 2
    assert scoop_balls(_geom("pitch", [S_BACK, S_FLOOR], [False, True]), c)[0] == 2
    assert scoop_balls(_geom("pitch", [S_SIDE_M, S_SIDE_P, S_FLOOR], [True, True, True]), c)[0] == 1
    thick = (-0.041, -0.080, -0.020, -0.001, -0.070, 0.020)                  # 10 mm: no room under a ball
    assert scoop_balls(_geom("pitch", [S_BACK, S_SIDE_M, S_SIDE_P, thick], leaves), c)[0] == 0
    # a block in the cavity's mouth: everything but the lift
    plug = (-0.030, -0.078, -0.005, -0.020, -0.070, 0.005)
    assert scoop_balls(_geom("pitch", SCOOP + [plug], leaves + [True]), c) == (2, 0.75)
    # a cavity one ball wide (side walls 15 mm apart) holds one ball, not two
    narrow_m = (-0.041, -0.080, -0.0075, -0.001, -0.040, -0.0055)
    narrow_p = (-0.041, -0.080, 0.0055, -0.001, -0.040, 0.0075)
    assert scoop_balls(_geom("pitch", [S_BACK, narrow_m, narrow_p, S_FLOOR], leaves), c)[0] == 2


# Hammer&ExtractNail: a cube hammer on the handle's -x side; a claw: a cube on +x with two small
# cuboids on its +x face, 7.07 mm apart along y (docks 3 and 4), their 6.93 mm along z
H_CUBE = (-0.0255, -0.0505, -0.0105, -0.0045, -0.0295, 0.0105)
C_ROOT = (0.0045, -0.0505, -0.0105, 0.0255, -0.0295, 0.0105)
PRONG_1 = (0.0255, -0.050465, -0.003465, 0.03957, -0.043535, 0.003465)
PRONG_2 = (0.0255, -0.036465, -0.003465, 0.03957, -0.029535, 0.003465)


def _hammer_geom(mode, boxes, hammer, extract):
    b = np.asarray(boxes, float)
    return TerminalGeometry(mode, b[:, :3], b[:, 3:], np.asarray([hammer, extract], bool))


def test_hammer_needs_a_face_and_a_claw():
    from hot_core.tasks.hammer_extract_nail import geometric_outcome as hammer_extract_nail
    c = load_task("hammer_extract_nail").cfg["oracle"]
    tool = [H_CUBE, C_ROOT, PRONG_1, PRONG_2]
    hammer, extract = [True, False, False, False], [False, False, True, True]
    assert hammer_extract_nail(_hammer_geom("roll", tool, hammer, extract), c) == (5, 1.0)
    assert hammer_extract_nail(_hammer_geom("pitch", tool, hammer, extract), c) == (4, 0.999)
    # prongs 3 mm further apart: a slot too wide for the shank (nail_down, no transfer)
    wide = (0.0255, -0.033465, -0.003465, 0.03957, -0.026535, 0.003465)
    assert hammer_extract_nail(_hammer_geom("roll", [H_CUBE, C_ROOT, PRONG_1, wide], hammer, extract), c)[0] == 2
    # prongs apart along z, 14 mm along x (the reference claw before issue 12: docks 1, 2): a slot
    # (transfer) whose shank would run along the handle, or whose prongs are too thick to sit
    # under the cap: no engage
    ref = [H_CUBE, C_ROOT, (0.0255, -0.043465, -0.010465, 0.03957, -0.036535, -0.003535),
           (0.0255, -0.043465, 0.003535, 0.03957, -0.036535, 0.010465)]
    assert hammer_extract_nail(_hammer_geom("roll", ref, hammer, extract), c)[0] == 3
    # a hammer on the end cap faces along the handle: no striking face
    end = (-0.0105, -0.061, -0.0105, 0.0105, -0.040, 0.0105)
    assert hammer_extract_nail(_hammer_geom("roll", [end, C_ROOT, PRONG_1, PRONG_2], hammer, extract), c)[0] == 0
    # a small-cuboid hammer: a face too small for the cap (6.93 x 14.07 mm): contact, not nail_down
    small = (-0.0114, -0.047035, -0.003465, -0.0045, -0.032965, 0.003465)
    assert hammer_extract_nail(_hammer_geom("roll", [small, C_ROOT, PRONG_1, PRONG_2], hammer, extract), c)[0] == 0
    # something in front of the striking face
    block = (-0.0325, -0.0505, -0.0105, -0.0255, -0.0295, 0.0105)
    got = hammer_extract_nail(_hammer_geom("roll", tool + [block], hammer + [False], extract + [False]), c)
    assert got[0] == 0


@pytest.mark.parametrize("task", ["scoop_balls", "hammer_extract_nail"])
def test_4head_outcome_reads_geometry_only(task):
    """Box order and construction order do not matter: permuted boxes, and the same tool
    built by two action orders in the DAG (one terminal key), get one outcome."""
    feature = task_oracle(task)[0]
    c = load_task(task).cfg["oracle"]
    if task == "scoop_balls":
        boxes, leaves, mode = SCOOP, [[False, True, True, True]], "pitch"
    else:
        boxes, leaves, mode = [H_CUBE, C_ROOT, PRONG_1, PRONG_2], [[True, False, False, False], [False, False, True, True]], "roll"
    b, lv = np.asarray(boxes, float), np.asarray(leaves, bool)
    want = feature(TerminalGeometry(mode, b[:, :3], b[:, 3:], lv), c)
    for perm in ([3, 2, 1, 0], [1, 3, 0, 2]):
        assert feature(TerminalGeometry(mode, b[perm, :3], b[perm, 3:], lv[:, perm]), c) == want
    # two construction orders in the DAG: the claw's prongs (or the scoop's walls) added the other way round
    from hot_core.tasks import reference_design
    sp = Space.for_task(task)
    st = reference_design(task, check=False).structure
    other = dict(st, links=list(st["links"]))
    other["links"][-2], other["links"][-1] = st["links"][-1], st["links"][-2]
    n1, n2 = sp.node_for_structure(st), sp.node_for_structure(other)
    assert sp.grammar.actions_from_structure(st)[1] != sp.grammar.actions_from_structure(other)[1]
    assert n1.key == n2.key                    # two action orders, one canonical terminal
    o = GeometricOracle(sp, 0, len(load_task(task).milestones), task=task)
    assert o.geometry_outcome(terminal_geometry(sp, n1)) == o.geometry_outcome(terminal_geometry(sp, n2))
    assert o.geometry_outcome(terminal_geometry(sp, n1))[0] == len(load_task(task).milestones)   # both build a success


def test_pruned_census_finds_every_success():
    """The pruned enumeration against the full one, where both run: ScoopBalls' grammar with
    panels only (the reference scoop is four panels); Hammer's sub-DAGs below a hammer and a claw
    root, and one below a hammer and a plain connector (which the prune cuts at once). The full
    enumeration of the 2-head TorqueBolt space matches its exact sweep."""
    from hot_core.search.geometric import dfs_census
    sp = Space.for_task("scoop_balls", assets=["panel"], rotation_modes=["pitch"])
    full, pruned = dfs_census(sp, "scoop_balls", prune=False), dfs_census(sp, "scoop_balls")
    assert full["successes"] == pruned["successes"] > 0
    assert pruned["terminals_scored"] < full["terminals_scored"] / 10
    from hot_core.tasks import reference_design
    hs = Space.for_task("hammer_extract_nail", rotation_modes=["roll"])
    g = hs.grammar
    st = reference_design("hammer_extract_nail", check=False).structure
    _, actions, _ = g.actions_from_structure(st)
    s = g.initial_state("roll")
    for act in actions[:2]:                      # the hammer cube, then End
        s = g.apply(s, act)
    found = 0
    roots = [(a, ch) for a, ch in g.transitions(s) if a[0] == "add"]
    claw_root = g.apply(s, actions[2])
    plain = next(ch for a, ch in roots if not a[3])
    other = next(ch for a, ch in roots if a[3] and ch[2] != claw_root[2])
    for start in (claw_root, plain, other):
        f = dfs_census(hs, "hammer_extract_nail", prune=False, start=start)
        p = dfs_census(hs, "hammer_extract_nail", start=start)
        assert f["successes"] == p["successes"]
        found += f["successes"]
    assert found > 0
    small = Space.for_task("torque_bolt", max_head_links=2)
    sweep = census(small, "torque_bolt")
    d = dfs_census(small, "torque_bolt", prune=False)
    assert d["successes"] == sweep["per_mode_successes"]["roll"]
    assert d["terminals_scored"] == small.count().per_mode["terminals"]
