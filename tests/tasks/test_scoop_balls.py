"""ScoopBalls' own physics and rules (config/tasks/scoop_balls.yaml, hot_core/tasks/scoop_balls.py):
its water, its approach angle, a scoop's walls held by faces, its geometric oracle and its
pruned census, its stored reference action under the arm. The generic tests run on it too
(tests/task_path.py); these are the ones that only it has."""
import copy
import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from sim_helpers import boxes, fails_in_simulation, kept_under_arm, replayed_handle
from task_path import stored_action, stored_design, still_design

from hot_core.design import Design
from hot_core.evaluate import _setup
from hot_core.execution.task_scene import drive_coordinates, execute_in_task
from hot_core.search.geometric import dfs_census
from hot_core.space import Space
from hot_core.tasks import load_task, reference_design
from hot_core.tasks.scoop_balls import geometric_outcome
from hot_core.validate import check_tool

TASK = "scoop_balls"

# the reference scoop (m, handle frame): a base panel on the end cap as the back wall, two side
# walls and a floor butt-joined to its edges
S_BACK = (-0.001, -0.080, -0.020, 0.001, -0.040, 0.020)
S_SIDE_M = (-0.041, -0.080, -0.022, -0.001, -0.040, -0.020)
S_SIDE_P = (-0.041, -0.080, 0.020, -0.001, -0.040, 0.022)
S_FLOOR = (-0.041, -0.080, -0.020, -0.001, -0.078, 0.020)
SCOOP = [S_BACK, S_SIDE_M, S_SIDE_P, S_FLOOR]


def test_the_reference_keeps_its_success_under_the_arm_at_close_to_its_own_timing():
    """The arm keeps every milestone within its tracking and limit bars; with its drive envelope
    the arm follows at close to the design's timing (without one: 1.6-2x slower, and 3.4x in
    its lift)."""
    r = kept_under_arm(TASK, stored_design(TASK))
    assert r["time_stretch"] < 1.5


def test_water_floats_balls_at_their_buoyant_depth():
    from hot_core.sim import passive as water
    built, sim, tk = _setup(TASK, reference_design(TASK).geometry())
    assert water.install() in ("c", "python")
    tr = sim.rollout_action(np.zeros((1, sim.K, 4)))
    z = tk.ball(tr, "ball3")[0, :, 2]
    level = tk.level
    r = tk.r
    # 300 kg/m^3 in water: a spherical cap of 30 % volume is submerged (depth 0.73 r)
    rho = 300.0
    from scipy.optimize import brentq
    s = brentq(lambda s: s * s * (3 * r - s) / (4 * r ** 3) - rho / 1000.0, 0, 2 * r)
    expect = level - s + r
    assert abs(z[-1] - expect) < 3e-4
    assert np.ptp(z[len(z) // 2:]) < 3e-4        # at rest, not bobbing away
    # without the water the same ball sits on the box floor
    dry = _setup(TASK, reference_design(TASK).geometry(), overrides={"water": {"density": 0.0}})
    tr_dry = dry[1].rollout_action(np.zeros((1, dry[1].K, 4)))
    assert dry[2].ball(tr_dry, "ball3")[0, -1, 2] < expect - 0.004


def test_water_holds_the_balls_up_in_the_combined_model():
    r = execute_in_task(TASK, still_design(TASK), keep=True)
    tr, _, _ = r["observer"].trace()
    b = r["observer"].tk.b
    z0 = load_task(TASK).config()["scene"]["bodies"][0]["pos"][2]
    for ball in ("ball3", "ball4"):
        z = tr.qpos[0, :, b.scene_qpos[ball] + 2]
        # without buoyancy a ball would sink 6 mm to the pool's floor within the run
        assert np.abs(z - z0).max() < 5e-4
    assert r["milestones"] == 0


def test_drive_rot_is_the_same_for_a_pose_reached_a_full_joint_turn_away():
    """q and -q are one orientation (the arm's joint 7 can sit a full turn away): the
    recovered rot must not jump by 360 deg, which would fail the scoop's approach angle."""
    _, tk, p, q = replayed_handle(TASK, stored_action(TASK))
    a = drive_coordinates(tk.b.model, p, q)
    flipped = drive_coordinates(tk.b.model, p, -q)
    assert np.abs(a[:, 3]).max() > 0.1
    assert np.allclose(a, flipped, atol=1e-9)


def test_a_panel_held_by_a_seam_alone_is_refused():
    """The scoop's side walls touch their base panel along a seam line (the grammar's edge
    butt joint) and are held by the floor's faces; without the floor they hang by lines."""
    g = reference_design(TASK).geometry()
    assert check_tool(load_task(TASK), g)[1] == ""
    walls = dataclasses.replace(g, bodies=g.bodies[:4], groups=(dataclasses.replace(
        g.groups[0], leaves=(2, 3), marker=np.mean([g.bodies[2].center, g.bodies[3].center], axis=0)),))
    geometry, why = check_tool(load_task(TASK), walls)
    assert geometry is None and "body 2 (panel): touches the rest of the tool only along edges or at corners" in why


def test_its_space_is_too_large_to_sweep_and_hot_space_says_so():
    big = subprocess.run([sys.executable, "-m", "hot_core.cli", "space", TASK], capture_output=True, text=True)
    assert big.returncode == 2 and "--estimate" in big.stderr


def test_scoop_cavity_is_the_feature():
    c = load_task(TASK).cfg["oracle"]
    leaves = [False, True, True, True]
    assert geometric_outcome(boxes("pitch", SCOOP, leaves), c) == (3, 1.0)
    assert geometric_outcome(boxes("roll", SCOOP, leaves), c) == (2, 0.999)      # the mode gates the lift
    # near misses: one side wall (sweep, not lift), no side walls, no back wall, a floor too thick
    assert geometric_outcome(boxes("pitch", [S_BACK, S_SIDE_M, S_FLOOR], [False, True, True]), c)[0] == 2
    assert geometric_outcome(boxes("pitch", [S_BACK, S_FLOOR], [False, True]), c)[0] == 2
    assert geometric_outcome(boxes("pitch", [S_SIDE_M, S_SIDE_P, S_FLOOR], [True, True, True]), c)[0] == 1
    thick = (-0.041, -0.080, -0.020, -0.001, -0.070, 0.020)                  # 10 mm: no room under a ball
    assert geometric_outcome(boxes("pitch", [S_BACK, S_SIDE_M, S_SIDE_P, thick], leaves), c)[0] == 0
    # a block in the cavity's mouth: everything but the lift
    plug = (-0.030, -0.078, -0.005, -0.020, -0.070, 0.005)
    assert geometric_outcome(boxes("pitch", SCOOP + [plug], leaves + [True]), c) == (2, 0.75)
    # a cavity one ball wide (side walls 15 mm apart) holds one ball, not two
    narrow_m = (-0.041, -0.080, -0.0075, -0.001, -0.040, -0.0055)
    narrow_p = (-0.041, -0.080, 0.0055, -0.001, -0.040, 0.0075)
    assert geometric_outcome(boxes("pitch", [S_BACK, narrow_m, narrow_p, S_FLOOR], leaves), c)[0] == 2


def test_pruned_census_finds_every_success_with_panels_only():
    """The pruned enumeration against the full one, where both run: the grammar with panels only
    (the reference scoop is four panels)."""
    sp = Space.for_task(TASK, assets=["panel"], rotation_modes=["pitch"])
    full, pruned = dfs_census(sp, TASK, prune=False), dfs_census(sp, TASK)
    assert full["successes"] == pruned["successes"] > 0
    assert pruned["terminals_scored"] < full["terminals_scored"] / 10


def test_the_reference_is_a_success_of_its_geometric_oracle():
    from hot_core.search.geometric import GeometricOracle, terminal_geometry
    sp = Space.for_task(TASK)
    o = GeometricOracle(sp, 0, len(load_task(TASK).milestones), task=TASK)
    n = sp.node_for_structure(reference_design(TASK, check=False).structure)
    assert o.geometry_outcome(terminal_geometry(sp, n))[0] == len(load_task(TASK).milestones)


@pytest.mark.simulation
def test_the_box_folded_the_other_way_fails_in_simulation():
    """The box folded to the other side of its base panel."""
    s = copy.deepcopy(reference_design(TASK).structure)
    s["links"][1]["facing"] = s["links"][2]["facing"] = 3
    s["links"][3]["facing"] = 1
    fails_in_simulation(TASK, Design(task=TASK, structure=s))
