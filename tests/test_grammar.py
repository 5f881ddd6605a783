"""The constructive grammar: legality rules, canonical keys, exact counts on small grammars."""
import json
import subprocess
import sys

import pytest
import yaml

from hot_core.design import Design
from hot_core.errors import ConfigError
from hot_core.tasks import load_task
from hot_core.library import load_library
from hot_core.space import Space, count_space
from task_path import TASKS, need_reference


def adds(g, state):
    return [(a, c) for a, c in g.transitions(state) if a[0] == "add"]


def labels(g, state):
    return {g.label(state, a) for a, _ in adds(g, state)}


def add_by_label(g, state, asset, pf, pd, cf=0, cd=0, facing=0, starts=False):
    for a, c in adds(g, state):
        l = g.label(state, a)
        if (l.asset, l.parent_face, l.parent_dock, l.child_face, l.child_dock, l.facing, a[3]) == (asset, pf, pd, cf, cd, facing, starts):
            return c
    raise AssertionError(f"no such AddLink: {asset} {pf}/{pd} {cf}/{cd} f{facing} starts={starts}")


def end(g, state):
    ends = [c for a, c in g.transitions(state) if a[0] == "end"]
    assert ends, "End is not legal here"
    return ends[0]


@pytest.fixture(scope="module")
def g3():
    """The grammar-only fixture's grammar with 3 head links: the full library, one group, the
    three rotation modes (the bolt and the sweep tasks' grammar, whatever its group is called)."""
    return load_task("holding").grammar(max_head_links=3)


def test_published_small_grammar_counts():
    # the reference implementation's published counts: 1 and 2 head links, one group, the full
    # library, three modes
    # library, three modes; it keeps tools whose panels meet by a seam line only (one_piece off)
    one = count_space(load_task("holding").grammar(one_piece=False)).summary()
    assert (one["terminals"], one["nodes"], one["edges"]) == (120, 364, 363)
    two = count_space(load_task("holding").grammar(max_head_links=2, one_piece=False)).summary()
    assert (two["terminals"], two["nodes"], two["edges"]) == (10992, 93436, 112731)
    assert two["dead_nodes"] == 0


def test_one_piece_drops_exactly_the_seam_joined_tools():
    g = load_task("holding").grammar(max_head_links=2)
    ours = count_space(g).summary()
    space = Space.for_task("holding", max_head_links=2, one_piece=False)
    rg = space.grammar
    handle = rg.initial_state("roll")[3][0][0]
    n = space.terminal_count()
    refused = sum(1 for i in range(n) if not rg.one_piece(handle, space.terminal_at(i).state[2]))
    assert n == count_space(rg).summary()["terminals"] and 0 < refused < n
    assert n - refused == ours["terminals"]


def test_action_labels_match_reference(g3):
    # 3 rotations + End + 214 placements x {starts group, not}: 432 labels.
    assert 3 + 1 + 2 * len(g3.labels()) == 432


def test_blocked_face_and_docks(g3):
    s = g3.initial_state("roll")
    faces = {l.parent_face for l in labels(g3, s)}
    assert faces == {0, 1, 3, 4, 5}            # face 2 (+Y, the grip end) is blocked
    # Occupancy: once a child hangs on the end cap, no second child is offered there.
    s1 = end(g3, add_by_label(g3, s, "cube", 5, 0, starts=True))
    assert 5 not in {l.parent_face for l in labels(g3, s1)}


def test_facing_options(g3):
    s = g3.initial_state("roll")
    ls = labels(g3, s)
    # Cube centre in-dock: facing 0 only; panel on a face: facings 0 and 1 only.
    assert {l.facing for l in ls if l.asset == "cube" and l.child_dock == 0} == {0}
    assert {l.facing for l in ls if l.asset == "panel"} == {0, 1}
    # Panel on a panel edge: the butt joint offers all four orientations.
    p = add_by_label(g3, s, "panel", 5, 0, facing=1, starts=True)
    assert {l.facing for l in labels(g3, p) if l.asset == "panel"} == {0, 1, 2, 3}


def test_overlap_rule(g3):
    s = g3.initial_state("roll")
    # A cube on the +Z side dock at y=-40 mm, then nothing may overlap it; touching is fine.
    s1 = add_by_label(g3, s, "cube", 0, 0, starts=True)
    s1 = end(g3, s1)
    boxes_before = {b >> 4 for b in s1[2]}
    for a, c in adds(g3, s1):
        new = [b >> 4 for b in c[2] if b >> 4 not in boxes_before][0]
        x0, y0, z0, x1, y1, z1 = g3.boxes[new]
        for old in boxes_before:
            bx0, by0, bz0, bx1, by1, bz1 = g3.boxes[old]
            assert not (x0 < bx1 and bx0 < x1 and y0 < by1 and by0 < y1 and z0 < bz1 and bz0 < z1)
    # The cube on face 0 and a cube on face 1 would overlap near the edge: not offered.
    assert not any(g3.label(s1, a).parent_face == 1 and g3.label(s1, a).asset == "cube"
                   and g3.label(s1, a).child_dock == 0 for a, _ in adds(g3, s1))


def test_group_rules(g3):
    s = g3.initial_state("roll")
    # End at the root needs the required group.
    assert not [a for a, _ in g3.transitions(s) if a[0] == "end"]
    grp = add_by_label(g3, s, "cube", 5, 0, starts=True)
    # No nesting: inside a group no AddLink may start another group.
    assert all(not a[3] for a, _ in adds(g3, grp))
    # A plain connector outside any group, then a leaf under it outside any group: not completable.
    plain = add_by_label(g3, s, "cube", 5, 0, starts=False)
    inner = add_by_label(g3, plain, "small_cuboid", 4, 0, starts=False)
    assert not [a for a, _ in g3.transitions(inner) if a[0] == "end"]      # a leaf outside every group
    # With one link left, a plain connector may only carry a group root.
    g2 = load_task("holding").grammar(max_head_links=2)
    plain2 = add_by_label(g2, g2.initial_state("roll"), "cube", 5, 0, starts=False)
    assert adds(g2, plain2) and all(a[3] for a, _ in adds(g2, plain2))
    # Once the only group exists, no plain connector is offered outside it.
    done = end(g3, grp)
    assert all(a[3] is False for a, _ in adds(g3, done)) and not adds(g3, done)


def test_link_count_bound():
    g = load_task("holding").grammar()
    s = add_by_label(g, g.initial_state("roll"), "cube", 5, 0, starts=True)
    assert not adds(g, s)                  # max_head_links 1


def test_leaf_depth_delta():
    def cube_with_one_prong(g):
        s = add_by_label(g, g.initial_state("roll"), "cube", 5, 0, starts=True)
        s = end(g, add_by_label(g, s, "small_cuboid", 4, 1))     # a group leaf at depth 2
        return add_by_label(g, s, "cube", 1, 0)                   # a group body at depth 2
    g0 = load_task("holding").grammar(max_head_links=4)
    u = cube_with_one_prong(g0)
    # delta 0: a child at depth 3 could only give leaves deeper than the recorded depth 2.
    assert not adds(g0, u)
    assert [a for a, _ in g0.transitions(u) if a[0] == "end"]   # a second leaf at depth 2 is fine
    g1 = load_task("holding").grammar(max_head_links=4, leaf_depth_delta=1)
    assert adds(g1, cube_with_one_prong(g1))                  # the scoop task's delta 1 allows depth 3


def test_two_orders_one_key(g3):
    s = g3.initial_state("yaw")
    a = add_by_label(g3, s, "cube", 5, 0, starts=True)
    a2 = end(g3, add_by_label(g3, end(g3, add_by_label(g3, a, "small_cuboid", 4, 1)), "small_cuboid", 4, 2))
    b2 = end(g3, add_by_label(g3, end(g3, add_by_label(g3, a, "small_cuboid", 4, 2)), "small_cuboid", 4, 1))
    assert a2 == b2                     # the partial states merge although the order differed
    ta, tb = end(g3, end(g3, a2)), end(g3, end(g3, b2))
    assert ta == tb and ta[0] == "T"
    # Different docks, same geometry: a cube on the end cap's centre dock by its own off-centre
    # in-dock lands off-centre; the one hung centrally is a different tool.
    off = [c for a_, c in adds(g3, s) if g3.label(s, a_).asset == "cube" and g3.label(s, a_).parent_face == 5]
    assert len({c[2] for c in off}) == len(off)   # deduplicated: no two candidates share box + ports


def _brute_force(g, mode="roll"):
    """All construction sequences, no merging during the walk; dedup by canonical key at the end.
    Counts the productive part only (states from which some terminal is reachable), as the sweep."""
    nodes, terminals = set(), set()
    edges = set()
    productive = {}

    def walk(state) -> bool:
        if state in productive:
            return productive[state]
        live = False
        for _, child in g.transitions(state):
            if child[0] == "T":
                terminals.add(child)
                nodes.add(child)
                ok = True
            else:
                ok = walk(child)
            if ok:
                edges.add((state, child))
                live = True
        productive[state] = live
        if live:
            nodes.add(state)
        return live
    walk(g.initial_state(mode))
    return len(terminals), len(nodes), len(edges)


@pytest.mark.parametrize("overrides", [{}, {"max_head_links": 2, "assets": ["cube", "small_cuboid"]},
                                       {"max_head_links": 2, "assets": ["panel", "small_cuboid"]}])
def test_lazy_count_equals_brute_force(overrides):
    g = load_task("holding").grammar(**overrides)
    t, n, e = _brute_force(g)
    c = count_space(g).per_mode
    assert (c["terminals"], c["nodes"], c["edges"]) == (t, n, e)


def test_lazy_space_and_enumeration_agree():
    space = Space.for_task("holding", max_head_links=2, assets=["cube", "small_cuboid"])
    n = space.terminal_count()
    seen = {space.terminal_at(i).key for i in range(0, n, max(1, n // 300))}
    assert len(seen) == len(range(0, n, max(1, n // 300)))
    # A lazy walk reaches only terminals the enumeration knows, and structures replay to them.
    import numpy as np
    rng = np.random.default_rng(0)
    for _ in range(20):
        t = space.walk(space.root, lambda node, edges: edges[rng.integers(len(edges))])
        assert t.terminal
        design = space.design(t)
        assert space.node_for_structure(design.structure) is t


def test_malformed_assets_yaml_names_file_and_key(tmp_path):
    from hot_core import config_dir
    raw = yaml.safe_load((config_dir() / "assets.yaml").read_text())
    raw["assets"]["cube"]["half_extents"] = [0.0105, "wide", 0.0105]
    p = tmp_path / "assets.yaml"
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError) as exc:
        load_library(p)
    assert str(p) in str(exc.value) and "assets.cube.half_extents" in str(exc.value)
    del raw["assets"]["cube"]["half_extents"]
    p.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="assets.cube.half_extents"):
        load_library(p)


def test_malformed_task_yaml_names_file_and_key(tmp_path):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump({"name": "bad", "grammar": {"assets": ["cube", "anvil"], "max_head_links": 2,
                                                            "functions": ["x"], "leaf_depth_delta": 0},
                                 "milestones": [{"name": "m", "end_knot": 1}]}))
    with pytest.raises(ConfigError) as exc:
        load_task(p).grammar()
    assert str(p) in str(exc.value) and "grammar.assets" in str(exc.value)
    p.write_text(yaml.safe_dump({"name": "bad", "grammar": {"assets": ["cube"], "max_head_links": "three",
                                                            "functions": ["x"], "leaf_depth_delta": 0},
                                 "milestones": [{"name": "m", "end_knot": 1}]}))
    with pytest.raises(ConfigError, match="grammar.max_head_links"):
        load_task(p).grammar()


def test_hot_space_cli_json():
    out = subprocess.run([sys.executable, "-m", "hot_core.cli", "space", "holding", "--json"],
                         capture_output=True, text=True, check=True)
    got = json.loads(out.stdout)
    assert got["task"] == "holding" and got["terminals"] == 120 and got["partial_states"] == 364 - 120
    assert {"seconds", "peak_rss_mb", "nodes", "edges"} <= set(got)
    bad = subprocess.run([sys.executable, "-m", "hot_core.cli", "space", "no_such_task"], capture_output=True, text=True)
    assert bad.returncode == 2 and "unknown task" in bad.stderr


def test_sampled_designs_rebuild_their_terminal():
    # Designs name the docks of actual bodies; replaying them must land on the same canonical
    # terminal (merged states keep a representative whose rotation may differ).
    import numpy as np
    space = Space.for_task("holding", max_head_links=2)
    rng = np.random.default_rng(4)
    realized = unrealizable = 0
    for _ in range(150):
        t = space.sample_terminal(rng)
        d = space.design(t)
        if d.structure.get("unrealizable"):
            unrealizable += 1
            with pytest.raises(ValueError, match="unrealizable"):
                Design.from_dict(d.to_dict())
            continue
        realized += 1
        # (the task's own grammar has other limits than this space's: its key is the space's)
        _, _, state = space.grammar.actions_from_structure(Design.from_dict(d.to_dict()).structure)
        assert space.grammar.stable_key(state) == space.stable_id(t)
        geo = d.geometry()
        for i, a in enumerate(geo.bodies):
            for j in range(i + 1, len(geo.bodies)):
                b = geo.bodies[j]
                if b.parent == i or a.parent == j:
                    continue
                overlap = (a.hi > b.lo + 1e-12) & (b.hi > a.lo + 1e-12)
                assert not overlap.all()
    assert realized > 0.9 * 150




@pytest.mark.parametrize("name", TASKS)
def test_a_reference_design_round_trips_through_json(name, tmp_path):
    task = need_reference(name)
    d = task.reference_design()
    d.action = {"knots": [[0.1, 0.2, 0.3, 0.4]], "dt": 0.002}
    d.trajectory = {"t": [0.0, 0.5], "position": [[0, 0, 0], [0.01, 0, 0]], "quaternion": [[1, 0, 0, 0]] * 2}
    d.evaluation = {"success": True, "milestones": len(task.milestones)}
    path = tmp_path / "d.json"
    d.to_json(path)
    back = Design.from_json(path)
    assert back.to_dict() == d.to_dict()
    g = task.grammar()
    assert g.structure_key(back.structure) == g.structure_key(d.structure)
    assert [b.asset for b in back.geometry().bodies] == ["handle"] + [lk["asset"] for lk in d.structure["links"]]
    with pytest.raises(ValueError, match="version"):
        Design.from_dict({**d.to_dict(), "version": 99})
    with pytest.raises(ValueError, match=r"links\[0\].facing"):
        bad = d.to_dict()
        del bad["structure"]["links"][0]["facing"]
        Design.from_dict(bad)
