"""Joint friction is dry friction in motion too (sim.dry_friction): every scene joint with a
frictionloss, launched on its own (the tool held away), stops where Coulomb friction stops it,
within 25 % at each certification step, and its friction never pushes along the motion. The
prediction integrates the joint's own equation of motion finely: inertia M, the constant
generalized force at rest (its weight along the joint), viscous damping c and the Coulomb
force F against the motion."""
import mujoco
import numpy as np
import pytest
from task_path import simulated_tasks

from hot_core.sim.scene import build_model
from hot_core.tasks import load_task

LAUNCH = {int(mujoco.mjtJoint.mjJNT_SLIDE): 1.0, int(mujoco.mjtJoint.mjJNT_HINGE): 5.0}   # m/s, rad/s


def _joints():
    out = []
    for task in simulated_tasks():
        for b in load_task(task).cfg["scene"].get("bodies") or []:
            j = b.get("joint") or {}
            if float(j.get("frictionloss", 0.0)) > 0:
                out.append((task, j.get("name", b["name"])))
    return out


def _coulomb_travel(M, bias, F, c, v0, dt=1e-6):
    """Distance until rest of M dv/dt = -bias - F sign(v) - c v from v0 > 0."""
    x, v = 0.0, v0
    while v > 0:
        v -= dt * (bias + F + c * v) / M
        x += dt * max(v, 0.0)
    return x


def _launch(task, joint, dt):
    t = load_task(task)
    built = build_model(t, t.reference_design(check=False).geometry(), timestep=dt)
    m = built.model
    d = mujoco.MjData(m)
    jid = m.joint(joint).id
    qa, va = m.jnt_qposadr[jid], m.jnt_dofadr[jid]
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]           # the tool holds still, away from the scene
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    inertia, bias = float(M[va, va]), float(d.qfrc_bias[va])
    F, c = float(m.dof_frictionloss[va]), float(m.dof_damping[va])
    v0 = LAUNCH[int(m.jnt_type[jid])]
    d.qvel[va] = v0
    q0 = float(d.qpos[qa])
    along = 0.0
    for _ in range(int(0.5 / dt)):
        v = float(d.qvel[va])
        mujoco.mj_step(m, d)
        rows = [i for i in range(d.nefc) if d.efc_type[i] == mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF
                and d.efc_id[i] == va]
        if rows and abs(v) > 1e-3:               # moving (not the step it comes to rest in)
            along = max(along, float(d.efc_force[rows[0]]) * np.sign(v))
        if abs(d.qvel[va]) < 1e-6:
            break
    return float(d.qpos[qa]) - q0, _coulomb_travel(inertia, bias, F, c, v0), along, F


@pytest.mark.parametrize("task,joint", _joints())
def test_a_launched_joint_stops_where_coulomb_friction_stops_it(task, joint):
    steps = [float(x) for x in load_task(task).cfg["sim"].get("certify_timesteps") or [load_task(task).cfg["sim"]["timestep"]]]
    for dt in steps:
        travel, predicted, along, F = _launch(task, joint, dt)
        assert predicted > 0
        assert abs(travel - predicted) <= 0.25 * predicted, (dt, travel, predicted)
        assert along <= 0.01 * F, (dt, along)          # friction never pushes along the motion


def test_without_dry_friction_the_joint_slides_too_far():
    """The check can fail: MuJoCo's default friction time constant lets a launched joint run on."""
    task, joint = _joints()[0]
    t = load_task(task)
    dt = float(t.cfg["sim"]["timestep"])
    built = build_model(t, t.reference_design(check=False).geometry(), timestep=dt,
                        overrides={"sim": {"dry_friction": False}})
    m = built.model
    d = mujoco.MjData(m)
    jid = m.joint(joint).id
    mujoco.mj_forward(m, d)
    d.ctrl[:] = d.qpos[built.tool_qpos]
    d.qvel[m.jnt_dofadr[jid]] = LAUNCH[int(m.jnt_type[jid])]
    q0 = float(d.qpos[m.jnt_qposadr[jid]])
    for _ in range(int(0.5 / dt)):
        mujoco.mj_step(m, d)
    soft = float(d.qpos[m.jnt_qposadr[jid]]) - q0
    travel, predicted, _, _ = _launch(task, joint, dt)
    assert soft > 1.25 * predicted > travel
