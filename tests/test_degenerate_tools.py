"""Degenerate tools, per task: each must be refused before simulation or fail in it.

Per task: the bare handle, one cube, one small cuboid, one panel (refused as an
illegal asset where the task has no panel), the reference tool with its head 10 mm
off the handle, and the reference tool with its function facing away. The ones the
grammar allows are real stage-1 evaluations (hot_core.evaluate.evaluate, seed 0,
the task's own budget) that must not succeed; they carry the `simulation` marker
(`pytest -m "not simulation"` leaves them out). The four reference tools are
refused by nothing.
"""
from __future__ import annotations

import copy
import dataclasses

import pytest

from hot_core.design import Design
from hot_core.tasks import reference_design
from hot_core.evaluate import evaluate
from hot_core.geometry import ToolGeometry
from hot_core.tasks import load_task
from hot_core.validate import check_tool, grammar_groups

TASKS = ("torque_bolt", "sweep_balls", "scoop_balls", "hammer_extract_nail")
END_CAP, PLUS_X, MINUS_X, PLUS_Z = 5, 1, 3, 0    # handle faces (hot_facts section 1.3)


def link(asset, parent, parent_face, facing=0, starts=False, parent_dock=0):
    return {"asset": asset, "parent": parent, "parent_face": parent_face, "parent_dock": parent_dock,
            "child_face": 0, "child_dock": 0, "facing": facing, "starts_group": starts}


def design(task, links, mode=None):
    """A Design whose groups are what the grammar builds from the links."""
    s = {"rotation_mode": mode or reference_design(task).structure["rotation_mode"], "links": links, "groups": []}
    s["groups"] = grammar_groups(s, load_task(task).grammar().tg.functions)
    return Design(task=task, structure=s)


def bare_handle(task) -> ToolGeometry:
    g = reference_design(task).geometry()
    return ToolGeometry(g.rotation_mode, g.bodies[:1], (), g.handle_radius)


def head_off_handle(task, gap=0.010) -> ToolGeometry:
    """The reference tool with every head moved `gap` metres straight off the handle."""
    g = reference_design(task).geometry()
    bodies = list(g.bodies)
    groups = list(g.groups)
    for first in [i for i, b in enumerate(bodies) if b.parent == 0]:
        shift = -bodies[first].attach_normal * gap          # away from the handle
        sub, stack = [], [first]
        while stack:
            i = stack.pop()
            sub.append(i)
            stack.extend(j for j, b in enumerate(bodies) if b.parent == i)
        for i in sub:
            bodies[i] = dataclasses.replace(bodies[i], center=bodies[i].center + shift)
        groups = [dataclasses.replace(gr, marker=gr.marker + shift) if gr.root in sub else gr for gr in groups]
    return ToolGeometry(g.rotation_mode, tuple(bodies), tuple(groups), g.handle_radius)


def facing_away(task) -> Design:
    """The reference tool with its function turned away from where the task needs it."""
    ref = reference_design(task)
    s = copy.deepcopy(ref.structure)
    if task == "torque_bolt":        # the jaw's prongs on the cube's +X side face instead of its far face
        for lk in s["links"][1:]:
            lk["parent_face"] = PLUS_X
    elif task == "sweep_balls":      # the panel turned 90 deg on the end cap: edge-on to the sweep
        s["links"][0]["facing"] = 0
    elif task == "scoop_balls":      # the box folded to the other side of its base panel
        s["links"][1]["facing"] = s["links"][2]["facing"] = 3
        s["links"][3]["facing"] = 1
    else:                            # hammer head and claw swapped: claw on -X, hammer on +X
        s["links"][0]["parent_face"], s["links"][1]["parent_face"] = PLUS_X, MINUS_X
    return Design(task=task, structure=s)


def one_panel(task) -> Design:
    if task == "sweep_balls":        # the reference is one panel on the end cap: here on a side face
        return design(task, [link("panel", 0, PLUS_Z, 0, True)])
    return design(task, [link("panel", 0, END_CAP, 1, True)])


def one_per_function(task, asset) -> Design:
    """For a two-function task, 'one cube' is one part per function: two separate blocks."""
    n = len(load_task(task).grammar().tg.functions)
    faces = (MINUS_X, PLUS_X)
    return design(task, [link(asset, 0, faces[k], 0, True) for k in range(n)])


# ---- refused before any simulation -------------------------------------------------------------

REFUSED = [
    *[(t, "bare handle (geometry)", lambda t=t: bare_handle(t), "the bare handle") for t in TASKS],
    *[(t, "bare handle (Design)", lambda t=t: design(t, []), "design: structure.links: 0 links start") for t in TASKS],
    *[(t, "head 10 mm off the handle", lambda t=t: head_off_handle(t), "10.000 mm apart") for t in TASKS],
    ("hammer_extract_nail", "one cube", lambda: design("hammer_extract_nail", [link("cube", 0, END_CAP, 0, True)]),
     "1 links start a function group"),
    ("hammer_extract_nail", "one small cuboid",
     lambda: design("hammer_extract_nail", [link("small_cuboid", 0, END_CAP, 0, True)]), "1 links start a function group"),
    ("hammer_extract_nail", "one panel", lambda: design("hammer_extract_nail", [link("panel", 0, END_CAP, 1, True)]),
     "'panel' is not one of the task's assets"),
]


@pytest.mark.parametrize("task,what,build,reason", REFUSED, ids=[f"{t}-{w}" for t, w, _, _ in REFUSED])
def test_degenerate_tool_is_refused_before_simulation(task, what, build, reason):
    tool = build()
    _, why = check_tool(load_task(task), tool)
    assert why.startswith("design: ") and reason in why, why
    ev = evaluate(task, tool, seed=0)
    assert not ev.valid and not ev.success and ev.reason == why
    assert ev.core_seconds < 1.0          # refused, not simulated


# ---- legal but useless: the real stage-1 evaluation must not succeed ---------------------------

SIMULATED = [
    *[(t, "one cube", lambda t=t: design(t, [link("cube", 0, END_CAP, 0, True)])) for t in TASKS[:3]],
    *[(t, "one small cuboid", lambda t=t: design(t, [link("small_cuboid", 0, END_CAP, 0, True)])) for t in TASKS[:3]],
    *[(t, "one panel", lambda t=t: one_panel(t)) for t in TASKS[:3]],
    ("hammer_extract_nail", "one cube per function", lambda: one_per_function("hammer_extract_nail", "cube")),
    ("hammer_extract_nail", "one small cuboid per function",
     lambda: one_per_function("hammer_extract_nail", "small_cuboid")),
    *[(t, "function facing away", lambda t=t: facing_away(t)) for t in TASKS],
]


@pytest.mark.simulation
@pytest.mark.parametrize("task,what,build", SIMULATED, ids=[f"{t}-{w}" for t, w, _ in SIMULATED])
def test_degenerate_tool_fails_in_simulation(task, what, build):
    tool = build()
    assert check_tool(load_task(task), tool)[1] == ""      # legal: the grammar builds it
    ev = evaluate(task, tool, seed=0)
    assert ev.valid, ev.reason
    assert not ev.success, f"{what} succeeds on {task}: {ev.milestones}/{ev.milestones_total} milestones"


# ---- the reference tools pass every check ------------------------------------------------------

@pytest.mark.parametrize("task", TASKS)
def test_reference_tool_is_refused_by_nothing(task):
    ref = reference_design(task)
    g, why = check_tool(load_task(task), ref)
    assert why == "" and len(g.bodies) == len(ref.structure["links"]) + 1
    assert check_tool(load_task(task), ref.geometry())[1] == ""
    assert check_tool(load_task(task), "reference")[1] == ""
