"""Task objects behave as the task means them: the nails hold a Coulomb threshold
(not a damper), the bolt turns only under torque and does not coast, and a tool-scene contact
uses the friction the config states."""
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hot_core.tasks import reference_design
from hot_core.evaluate import _setup, replay
from hot_core.sim.scene import build_model
from hot_core.tasks import load_task


def _push(task, body, force=None, torque=None, seconds=1.0, dt=None):
    """Hold a constant world force (z) or torque (x) on a scene body; return each scene joint's travel."""
    built = build_model(load_task(task), reference_design(task).geometry(), timestep=dt)
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]          # the tool holds still, away from the scene
    start = {j: float(d.qpos[a]) for j, a in built.scene_qpos.items()}
    bid = built.scene_bodies[body]
    for _ in range(int(round(seconds / m.opt.timestep))):
        if force is not None:
            d.xfrc_applied[bid, 2] = force
        if torque is not None:
            d.xfrc_applied[bid, 3] = torque
        mujoco.mj_step(m, d)
    return {j: float(d.qpos[a]) - start[j] for j, a in built.scene_qpos.items()}


@pytest.mark.parametrize("dt", [0.002, 0.001])
def test_nails_hold_a_dry_friction_threshold(dt):
    cfg = {b["name"]: b["joint"]["frictionloss"] for b in load_task("hammer_extract_nail").config()["scene"]["bodies"]}
    assert max(abs(v) for v in _push("hammer_extract_nail", "nail_up", force=0.0, dt=dt).values()) < 1e-6  # gravity
    # a steady 5 N pull for 1 s: under 0.5 mm (a damper-like friction pulled it fully out)
    assert abs(_push("hammer_extract_nail", "nail_up", force=5.0, dt=dt)["nail_up"]) < 0.0005
    # just below / above the threshold
    assert abs(_push("hammer_extract_nail", "nail_up", force=cfg["nail_up"] - 1.0, dt=dt)["nail_up"]) < 1e-5
    assert _push("hammer_extract_nail", "nail_up", force=cfg["nail_up"] + 1.0, dt=dt)["nail_up"] > 0.015
    # the down-nail: the drive's hardest press does nothing, more than its friction drives it
    press = load_task("hammer_extract_nail").config()["drive"]["slide"]["force_limit"]
    assert press < cfg["nail_down"]
    assert abs(_push("hammer_extract_nail", "nail_down", force=-press, dt=dt)["nail_down"]) < 1e-5
    assert _push("hammer_extract_nail", "nail_down", force=-(cfg["nail_down"] + 2.0), dt=dt)["nail_down"] > 0.015


def test_the_bolt_turns_only_under_torque_and_does_not_coast():
    bolt = next(b for b in load_task("torque_bolt").config()["scene"]["bodies"] if b["name"] == "bolt")
    friction = bolt["joint"]["frictionloss"]
    assert abs(_push("torque_bolt", "bolt", torque=0.8 * friction, seconds=0.5)["bolt"]) < 1e-6
    assert _push("torque_bolt", "bolt", torque=1.5 * friction, seconds=0.5)["bolt"] > 0.5
    # a spinning bolt left alone stops within a few degrees
    built = build_model(load_task("torque_bolt"), reference_design("torque_bolt").geometry())
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]
    d.qvel[built.scene_qvel["bolt"]] = 5.0        # rad/s
    a = built.scene_qpos["bolt"]
    q0 = float(d.qpos[a])
    for _ in range(250):
        mujoco.mj_step(m, d)
    assert np.degrees(float(d.qpos[a]) - q0) < 3.0


@pytest.mark.parametrize("task", ["torque_bolt", "hammer_extract_nail", "sweep_balls", "scoop_balls"])
def test_tool_scene_contacts_use_the_configured_tool_friction(task):
    built = build_model(load_task(task), reference_design(task).geometry())
    m = built.model
    tool_mu = float(load_task(task).config()["sim"]["tool_friction"][0])
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == built.tool_body:
            assert m.geom_contype[g] != 0, "every part of the tool collides, the handle included"
            assert m.geom_friction[g][0] == pytest.approx(tool_mu)
            scene = [h for h in range(m.ngeom) if m.geom_bodyid[h] != built.tool_body and m.geom_conaffinity[h] & 2]
            # no tie with a scene geom the tool touches: a tie would take the larger friction; the
            # tool outranks the scene except where a scene geom says otherwise (smooth steel shanks)
            for h in scene:
                assert m.geom_priority[h] != m.geom_priority[g], mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, h)


def test_the_turning_bolt_meets_its_full_dry_friction_while_the_tool_turns_it():
    """While the reference jaw turns the bolt (the stored action), the seat's friction is the
    configured frictionloss, not a fraction of it: with 10 noslip iterations the coupled
    jaw-bolt contacts left it under-resolved (median 0.137 of 0.2 N m), so stage 1 met an
    easier bolt than the arm's model did (issue 12)."""
    stored = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())["torque_bolt"]
    out, tr, sim, tk = replay("torque_bolt", reference_design("torque_bolt"), stored["values"])
    assert out.success
    m, d = sim.m, mujoco.MjData(sim.m)
    dof = m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "bolt")]
    seat = float(m.dof_frictionloss[dof])
    held = []
    for k in range(0, tr.qpos.shape[1], 5):
        d.qpos[:], d.qvel[:], d.ctrl[:] = tr.qpos[0, k], tr.qvel[0, k], tr.ctrl[0, k]
        mujoco.mj_forward(m, d)
        if abs(d.qvel[dof]) > 0.05:
            rows = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
                    and d.efc_id[i] == dof]
            held.append(abs(d.efc_force[rows[0]]))
    assert len(held) > 20                          # the bolt turned for a while
    assert np.median(held) > 0.98 * seat and max(held) <= seat * (1 + 1e-6)


def test_hammer_penetration_counts_at_every_step():
    """No holding window: one step deeper than max_penetration anywhere in the rollout fails the
    success, one step deeper than severe_penetration makes the rollout infeasible."""
    stored = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())
    out, tr, sim, tk = replay("hammer_extract_nail", reference_design("hammer_extract_nail"),
                              stored["hammer_extract_nail"]["values"])
    feasible, within, why, _ = tk.penetration_verdict(tr)
    assert feasible and within, why
    body = next(iter(tk.b.contact_sensor))
    a = tk.b.contact_sensor[body]
    j = tr.sensor.shape[1] // 2
    for depth, ok in ((0.5 * tk.thr("max_penetration"), (True, True)),
                      (1.2 * tk.thr("max_penetration"), (True, False)),
                      (1.2 * tk.thr("severe_penetration"), (False, False))):
        tr.sensor[0, j, a], tr.sensor[0, j, a + 1] = 1.0, -depth     # one step, that deep
        assert tk.penetration_verdict(tr)[:2] == ok, depth
    assert tk.thr("severe_penetration") < 0.005         # a 5 mm spike stays infeasible


def test_a_stage_guess_ramp_from_must_be_a_known_value():
    from hot_core.errors import ConfigError
    from hot_core.optimize.stage1 import optimize
    built, sim, tk = _setup("hammer_extract_nail", reference_design("hammer_extract_nail").geometry())
    tk.cfg = dict(tk.cfg, optimizer=dict(tk.cfg["optimizer"], ramp_from="elsewhere"))
    with pytest.raises(ConfigError, match="optimizer.ramp_from"):
        optimize(tk, sim, budget_steps=10000)


def test_the_stored_hammer_success_pries_with_a_claw_that_straddles_the_shaft():
    """The stored Hammer action: the nail comes out while the claw grips the cap on both sides of
    the shaft with nothing under its middle column (the reference claw on docks 3 and 4)."""
    stored = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())
    out, tr, sim, tk = replay("hammer_extract_nail", reference_design("hammer_extract_nail"),
                              stored["hammer_extract_nail"]["values"])
    assert out.success
    k0 = tk.knot_index(tk.stages[-1].k0 - 1, 0) + 1
    assert tk.pried_share(tr, k0, tr.qpos.shape[1] - 1)[0] >= tk.thr("pried_share")
    assert tk.pry_grip(tr)[0].max() >= tk.thr("pry_force")


def test_the_stored_hammer_success_holds_at_a_quarter_of_the_step():
    """The strike's outcome holds under finer steps: the stored success (optimized at 2 ms,
    certified at 1 and 0.5 ms) succeeds at 0.25 ms too, and the down-nail's depth has converged
    there (0.5 -> 0.25 ms within 15 %). The 2 ms step drives the nail further than the converged
    depth (its dry friction relaxes over 4 ms, as long as the blow): the certification steps,
    not stage 1's, decide whether a blow drove the nail."""
    stored = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())
    values = stored["hammer_extract_nail"]["values"]
    depth = {}
    for dt in (0.002, 0.0005, 0.00025):
        out, tr, sim, tk = replay("hammer_extract_nail", reference_design("hammer_extract_nail"), values, timestep=dt)
        assert out.success, dt
        depth[dt] = float(tk.scene_q(tr, "nail_down")[0, tk.knot_index(tk.stages[1].k1, 0)])
    assert abs(depth[0.00025] - depth[0.0005]) <= 0.15 * depth[0.0005]
    assert depth[0.00025] >= tk.thr("down_depth")
    assert depth[0.002] >= depth[0.0005]          # the coarse step over-drives, never under-drives
