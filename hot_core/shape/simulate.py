"""The rollout that stage 2 needs, built on the simulation layer (hot_core.sim).

`task_rollout(task, geometry)` returns `rollout(shape, action_init) ->
(success, loss, action)`: it builds the task scene holding the ToolShape
(hot_core.sim.scene.build_spec: every deformed head a convex mesh geom of the
same density, so mass follows volume, the function markers moved with the
deformation), re-optimizes the action with the stage-1 optimizer starting from
`action_init`, and scores the result.

The loss is the sum of the task's stage losses of the returned action, scored
on the model that holds the deformed tool. A primitive that is still an
axis-aligned box stays a box geom, so the undeformed tool is exactly stage 1's
model; any other deformed primitive becomes a convex mesh geom. MuJoCo's box
and mesh colliders do not give identical contacts, so the first deformation of
a part also changes its collider; the acceptance rule judges that too.
"""
from __future__ import annotations

import numpy as np

from hot_core.geometry import ToolGeometry
from hot_core.cage import ToolShape


def build_shaped(task, shape: ToolShape):
    """(built model, Simulator, Rules) for the task scene holding the deformed tool: the one
    model builder (hot_core.evaluate._setup) on the ToolShape."""
    from hot_core.evaluate import _setup
    return _setup(task, shape)


def start_obstacles(task, shape: ToolShape, ground: bool = True):
    """The task's collidable box geoms and the ground at the start, and the tool's start pose.

    Returns (scene boxes in the world, [(R, p)] handle frame -> world), what
    validity.check_shape needs to reject a proposal that would start inside the
    scene. Non-box scene geoms (balls) are left to the simulator's own start check.
    """
    import mujoco

    from hot_core.shape.validity import SceneBox
    built, _, _ = build_shaped(task, shape.zero())
    m = built.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    boxes = []
    for gid in range(m.ngeom):
        if m.geom_bodyid[gid] == built.tool_body or not (m.geom_contype[gid] or m.geom_conaffinity[gid]):
            continue
        if m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_BOX:
            boxes.append(SceneBox(d.geom_xpos[gid].copy(), m.geom_size[gid].copy(), d.geom_xmat[gid].reshape(3, 3).copy()))
        elif ground and m.geom_type[gid] == mujoco.mjtGeom.mjGEOM_PLANE:
            # the half-space under the plane as a thick box, 1 m deep and 20 m wide
            rot = d.geom_xmat[gid].reshape(3, 3).copy()
            boxes.append(SceneBox(d.geom_xpos[gid] - rot[:, 2] * 1.0, np.array([10.0, 10.0, 1.0]), rot))
    pose = (d.xmat[built.tool_body].reshape(3, 3).copy(), d.xpos[built.tool_body].copy())
    return boxes, [pose]


def score_action(tk, sim, action) -> tuple[bool, float]:
    """(every stage gate passes, summed stage loss) of a fixed action, without optimizing.

    TODO(sim): uses the stage problem of hot_core.optimize.stage1 (a private
    class); a public scoring function there would remove this coupling.
    """
    from hot_core.optimize.stage1 import BIG, _Problem
    x = np.asarray(action, dtype=float)
    total, ok = 0.0, True
    for s in range(len(tk.stages)):
        prob = _Problem(tk, sim, x, s)
        loss, gate, _ = prob(prob.z0()[None])
        if loss[0] >= BIG:
            return False, float("inf")
        total += float(loss[0])
        ok = ok and bool(gate[0])
    return ok, total


def task_rollout(task, geometry: ToolGeometry, seed: int = 0, budget_steps: int | None = None,
                 optimizer: str | None = None):
    """A rollout callable for hot_core.shape.refine.refine on one task.

    Each call scores the warm-start action on the new shape and also re-optimizes
    from it, and returns the better successful of the two: the stage optimizer
    stops at the first candidate that passes a stage's gate and holds the later
    knots when it starts a stage, so on its own it can end worse than its start.
    """
    from hot_core.optimize.stage1 import optimize
    from hot_core.tasks import load_task
    from hot_core.validate import validated_geometry

    task = load_task(task)
    validated_geometry(task, geometry)   # DesignInvalid before any simulation
    method = optimizer or task.cfg["optimizer"].get("default", "cma")

    def rollout(shape: ToolShape, action_init):
        if shape.geometry is not geometry and shape.geometry != geometry:
            raise ValueError("the shape belongs to another tool geometry")
        _, sim, tk = build_shaped(task, shape)
        if tk.feasibility():
            return False, float("inf"), action_init
        results = []
        if action_init is not None:
            x0 = np.asarray(action_init, dtype=float)
            ok, loss = score_action(tk, sim, x0)
            tr = sim.rollout_action(x0[None])
            if ok and tr.valid[0] and tk.outcome(tr).success:
                results.append((loss, x0))
        else:
            x0 = None
        res = optimize(tk, sim, method=method, seed=seed, budget_steps=budget_steps, x0=x0)
        tr = sim.rollout_action(res.action[None])
        if tr.valid[0] and tk.outcome(tr).success:
            ok, loss = score_action(tk, sim, res.action)
            if ok:
                results.append((loss, res.action))
        if not results:
            return False, float("inf") if not res.stages else float(sum(r.loss for r in res.stages)), res.action
        loss, action = min(results, key=lambda r: r[0])
        return True, float(loss), action

    return rollout


def refine_design(design, seed: int = 0, budget_steps: int | None = None, progress=None):
    """Stage 2 on a Design: returns (refined Design, RefineResult, report dict).

    An illegal design (hot_core.validate) raises DesignInvalid before any simulation.

    A design without an action is first run through stage 1 (hot_core.evaluate).
    The baseline loss is measured by the stage-2 rollout on the undeformed tool
    (see the module docstring for why it differs from the stored stage-1 loss).
    The refined Design carries the shape, the re-optimized action and its
    handle trajectory; its evaluation keeps the stage-1 record and adds 'stage2'.
    """
    import copy
    import time

    from hot_core.evaluate import action_doc, certify, evaluate
    from hot_core.shape.refine import refine
    from hot_core.tasks import load_task
    from hot_core.validate import validated_geometry

    t0 = time.process_time()
    task = load_task(design.task)
    geometry = validated_geometry(task, design)   # DesignInvalid names the broken rule
    shape0 = ToolShape.from_dict(geometry, design.shape)
    evaluation = copy.deepcopy(design.evaluation) if design.evaluation else None
    action = design.action
    ran_stage1 = False
    if not action or "values" not in action:
        ev = evaluate(task, design, seed=seed)
        if not ev.success:
            raise ValueError(f"stage 1 does not succeed on this design ({ev.reason or 'no success'}); nothing to refine")
        action, evaluation, ran_stage1 = ev.action, ev.to_dict(), True
    x0 = np.asarray(action["values"], dtype=float)
    rollout = task_rollout(task, geometry, seed=seed, budget_steps=budget_steps)
    ground = bool((task.cfg.get("shape") or {}).get("ground_check", True))
    boxes, poses = start_obstacles(task, shape0, ground=ground)
    res = refine(shape0, x0, rollout, seed=seed, scene_boxes=boxes, poses=poses, progress=progress)
    # the refined design is certified as stage 1's are: re-simulated from scratch at the
    # certification step; one that does not hold there is not kept (the stage-1 design is)
    cert = certify(task, res.shape, res.action)
    if not cert["success"] and not res.shape.is_zero():
        res.shape, res.action = shape0, x0
    _, sim, tk = build_shaped(task, res.shape)
    tr = sim.rollout_action(np.asarray(res.action, dtype=float)[None])
    every = max(1, int(round(0.01 / sim.dt)))
    out = copy.deepcopy(design)
    out.shape = res.shape.to_dict() if not res.shape.is_zero() else design.shape
    out.action = action_doc(sim, res.action)
    out.trajectory = sim.handle_path(tr, 0, every)
    report = res.summary()
    report["stage1_loss_stored"] = None if not evaluation else evaluation.get("loss")
    report["stage1_run_here"] = ran_stage1
    report["core_seconds"] = round(time.process_time() - t0, 3)
    report["seed"] = seed
    report["certification"] = cert
    report["certified"] = bool(cert["success"])
    if not cert["success"]:
        report["note"] = ("the refined design did not hold at the certification step "
                          f"({cert['reason'] or str(cert['milestones']) + ' milestones'}); the stage-1 design is kept")
    out.evaluation = dict(evaluation or {})
    out.evaluation["stage2"] = report
    out.provenance = dict(design.provenance or {})
    out.provenance["stage2"] = {"seed": seed, "rollouts": res.rollouts, "core_seconds": report["core_seconds"]}
    return out, res, report
