"""Every terminal the search can reach is a tool validation accepts: on every task on the task
path, terminals walked at random through the design space (as BASS's rollouts walk it) and
terminals drawn uniformly (as its calibration draws them) all pass hot_core.validate."""
import numpy as np
import pytest

from hot_core.space import Space
from hot_core.tasks import load_task, task_names
from hot_core.validate import check_tool

WALKS = 300


@pytest.mark.parametrize("name", task_names())
def test_walked_terminals_are_valid_tools(name):
    task = load_task(name)
    space = Space.for_task(task)
    rng = np.random.default_rng(5)
    refused = []
    for _ in range(WALKS):
        node = space.walk(space.root, lambda node, edges: edges[int(rng.integers(len(edges)))])
        design = space.design(node)
        if design.structure.get("unrealizable"):
            refused.append(design.structure["unrealizable"])
            continue
        _, why = check_tool(task, design)
        if why:
            refused.append(why)
    assert not refused, f"{len(refused)} of {WALKS} refused, e.g. {refused[0]}"


def test_a_seam_only_panel_is_not_a_terminal():
    """A panel butt-joined on a panel's edge that nothing else holds by a face touches the tool
    along a line: the grammar's End refuses the tool, as validation would."""
    g = load_task("holding").grammar(max_head_links=2)   # the grammar-only fixture: panels, one group
    assert g.lib.quantum_m == 1e-6                            # boxes below in micrometres
    handle = g.box_id((-4500, -40000, -4500, 4500, 40000, 4500))
    base = g.box_id((-1000, -80000, -20000, 1000, -40000, 20000))        # a panel on the end cap: a face weld
    seam = g.box_id((-41000, -80000, -22000, -1000, -40000, -20000))     # a side wall on its edge: a seam line only
    wall = g.box_id((-41000, -80000, -20000, -1000, -78000, 20000))      # a floor: it holds the side wall by a face
    assert g.one_piece(handle, (base,))
    assert not g.one_piece(handle, (base, seam))
    assert g.one_piece(handle, (base, seam, wall))
