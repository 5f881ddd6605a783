"""Degenerate tools, on every task on the task path: each must be refused before simulation or
fail in it.

Refused (every task with a reference tool): the bare handle (as a geometry and as a Design), the
reference tool with its heads 10 mm off the handle, a part of an asset the task does not offer,
and, for a task of several functions, one part that starts one group only. Legal but useless
(every simulated task): one part per function of each asset the task offers, each on its own
handle face (the end cap for a task of one function), facing 0, unless that is the reference
tool itself: a real stage-1 evaluation (hot_core.evaluate.evaluate, seed 0, the task's own
budget) that must not succeed; these carry the `simulation` marker (`pytest -m "not simulation"`
leaves them out). Each task's own useless tools (its function turned away) are in
tests/tasks/test_NAME.py. The reference tools are refused by nothing.
"""
from __future__ import annotations

import dataclasses

import pytest
from task_path import TASKS, need_reference, need_simulated

from hot_core.design import Design
from hot_core.evaluate import evaluate
from hot_core.geometry import ToolGeometry
from hot_core.tasks import load_task
from hot_core.validate import check_tool, grammar_groups

END_CAP, PLUS_X, MINUS_X = 5, 1, 3    # handle faces (config/assets.yaml: 0 +Z, 1 +X, 3 -X, 5 -Y: the head end)


def link(asset, parent, parent_face, facing=0, starts=False, parent_dock=0):
    return {"asset": asset, "parent": parent, "parent_face": parent_face, "parent_dock": parent_dock,
            "child_face": 0, "child_dock": 0, "facing": facing, "starts_group": starts}


def design(name, links):
    """A Design whose groups are what the grammar builds from the links."""
    task = load_task(name)
    s = {"rotation_mode": task.reference_design().structure["rotation_mode"], "links": links, "groups": []}
    s["groups"] = grammar_groups(s, task.grammar().tg.functions)
    return Design(task=name, structure=s)


def one_per_function(name, asset) -> Design:
    """One part of `asset` per function, each starting its group on its own handle face."""
    n = len(load_task(name).functions)
    faces = (END_CAP,) if n == 1 else (MINUS_X, PLUS_X, 0, 4)[:n]
    return design(name, [link(asset, 0, f, 0, True) for f in faces])


def bare_handle(name) -> ToolGeometry:
    g = load_task(name).reference_design().geometry()
    return ToolGeometry(g.rotation_mode, g.bodies[:1], (), g.handle_radius)


def head_off_handle(name, gap=0.010) -> ToolGeometry:
    """The reference tool with every head moved `gap` metres straight off the handle."""
    g = load_task(name).reference_design().geometry()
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


def _refused(name, tool, reason):
    task = need_reference(name)
    _, why = check_tool(task, tool)
    assert why.startswith("design: ") and reason in why, why
    if task.simulated:
        ev = evaluate(name, tool, seed=0)
        assert not ev.valid and not ev.success and ev.reason == why
        assert ev.core_seconds < 1.0          # refused, not simulated


# ---- refused before any simulation -------------------------------------------------------------

@pytest.mark.parametrize("name", TASKS)
def test_the_bare_handle_is_refused(name):
    need_reference(name)
    _refused(name, bare_handle(name), "the bare handle")
    _refused(name, design(name, []), "design: structure.links: 0 links start")


@pytest.mark.parametrize("name", TASKS)
def test_heads_10_mm_off_the_handle_are_refused(name):
    need_reference(name)
    _refused(name, head_off_handle(name), "10.000 mm apart")


@pytest.mark.parametrize("name", TASKS)
def test_a_part_the_task_does_not_offer_is_refused(name):
    task = need_reference(name)
    others = [a for a in ("cube", "panel", "small_cuboid") if a not in task.cfg["grammar"]["assets"]]
    if not others:
        pytest.skip(f"{name} offers every head asset")
    g = load_task(name).reference_design().geometry()
    wrong = dataclasses.replace(g, bodies=(g.bodies[0], dataclasses.replace(g.bodies[1], asset=others[0]), *g.bodies[2:]))
    _refused(name, wrong, f"asset '{others[0]}' is not one of the task's assets")


@pytest.mark.parametrize("name", TASKS)
def test_one_part_for_a_task_of_several_functions_is_refused(name):
    task = need_reference(name)
    if len(task.functions) < 2:
        pytest.skip(f"{name} has one function: one part can carry it")
    asset = task.cfg["grammar"]["assets"][0]
    _refused(name, design(name, [link(asset, 0, END_CAP, 0, True)]), "1 links start a function group")


# ---- legal but useless: the real stage-1 evaluation must not succeed ---------------------------

@pytest.mark.simulation
@pytest.mark.parametrize("asset", ["cube", "panel", "small_cuboid"])
@pytest.mark.parametrize("name", TASKS)
def test_one_part_per_function_fails_in_simulation(name, asset):
    task = need_simulated(name)
    if asset not in task.cfg["grammar"]["assets"]:
        pytest.skip(f"{name} does not offer {asset} (refused: test_a_part_the_task_does_not_offer_is_refused)")
    tool = one_per_function(name, asset)
    g = task.grammar()
    if g.structure_key(tool.structure) == g.structure_key(task.reference_design().structure):
        pytest.skip(f"one {asset} per function is {name}'s reference tool")
    assert check_tool(task, tool)[1] == ""      # legal: the grammar builds it
    ev = evaluate(name, tool, seed=0)
    assert ev.valid, ev.reason
    assert not ev.success, f"one {asset} per function succeeds on {name}: {ev.milestones}/{ev.milestones_total}"


# ---- the reference tools pass every check ------------------------------------------------------

@pytest.mark.parametrize("name", TASKS)
def test_reference_tool_is_refused_by_nothing(name):
    task = need_reference(name)
    ref = task.reference_design()
    g, why = check_tool(task, ref)
    assert why == "" and len(g.bodies) == len(ref.structure["links"]) + 1
    assert check_tool(task, ref.geometry())[1] == ""
    assert check_tool(task, "reference")[1] == ""
