"""One evaluation of one structure: build the task model, check feasibility,
optimize the action (stage 1), certify the result at the certification time
step, and report. This is what the structure search calls in worker processes:
it builds everything locally and takes only small, picklable arguments."""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np

from hot_core.tasks import load_task


@dataclass
class Evaluation:
    task: str
    valid: bool
    feasible: bool
    success: bool
    milestones: int
    milestones_total: int
    progress: float
    loss: float
    core_seconds: float
    action: dict | None = None
    trajectory: dict | None = None
    reason: str = ""
    optimizer: str = ""
    seed: int = 0
    details: dict = field(default_factory=dict)
    # the stage-1 verdict re-simulated from scratch at the certification step (None: nothing to certify)
    certified: bool | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["loss"] = None if not np.isfinite(self.loss) else float(self.loss)
        return d


def _setup(task, tool, timestep=None, overrides=None):
    """(BuiltModel, Simulator, Rules) of the task scene holding `tool` (a Design, a ToolGeometry
    or a ToolShape: a Design's stage-2 shape is built too): the one model builder of stage 1,
    stage 2, replay and certification. Refuses (DesignInvalid) a tool that hot_core.validate
    does not pass."""
    from hot_core.sim.rollout import Simulator
    from hot_core.sim.scene import build_model
    from hot_core.validate import validated_tool
    task = load_task(task)
    tool = validated_tool(task, tool)
    built = build_model(task, tool, timestep=timestep, overrides=overrides)
    cfg = task.config(overrides)
    sim = Simulator.from_config(built, cfg, task.path)
    from hot_core.cage import geometry_of
    return built, sim, task.rules(task, cfg, built, sim, geometry_of(tool))


def action_doc(sim, action: np.ndarray) -> dict:
    return {"parameterization": "piecewise_linear_setpoints_v1",
            "dof": ["x", "y", "z", "rot"], "knots": int(sim.K), "horizon_s": float(sim.nstep * sim.dt),
            "timestep_s": float(sim.dt), "knot_times_s": [float(k * sim.dt) for k in sim.knot_steps[1:]],
            "values": np.round(np.asarray(action), 9).tolist(),
            # the drive envelope the knots were shaped with (None: plain linear interpolation)
            "envelope": None if sim.envelope is None else sim.envelope.as_dict()}


def replay(task, design, action_values, timestep=None, overrides=None):
    """Re-simulate a stored action (no optimization): (Outcome, Trace, Simulator, Rules).
    task: a hot_core.tasks.Task or its name; design: a Design (its shape included), a
    ToolGeometry or a ToolShape."""
    task = load_task(task)
    built, sim, tk = _setup(task, design, timestep, overrides)
    a = np.asarray(action_values["values"] if isinstance(action_values, dict) else action_values, dtype=float)
    if a.shape != (sim.K, 4):
        raise ValueError(f"action must have shape ({sim.K}, 4) for {task.name}, got {a.shape}")
    tr = sim.rollout_action(a[None])
    return tk.outcome(tr), tr, sim, tk


def certify(task, design, action_values, overrides: dict | None = None) -> dict:
    """Re-simulate an action from scratch at each of the task's certification steps
    (sim.certify_timesteps: half and a quarter of the optimization step) and judge it again:
    a success that holds at every one is a certified one. The same knots at their same
    times; only the physics' step changes. Stage 1 and stage 2 (a shaped tool) both certify
    here. Returns the verdict at the first step that fails (or the last),
    with `runs`, one verdict per step tried."""
    from hot_core.sim.rollout import SimulationInvalid
    task = load_task(task)
    sim_cfg = task.config(overrides)["sim"]
    runs = []
    for dt in [float(x) for x in sim_cfg.get("certify_timesteps") or [sim_cfg["timestep"]]]:
        try:
            out, tr, _, tk = replay(task, design, action_values, timestep=dt, overrides=overrides)
        except SimulationInvalid as exc:
            runs.append({"timestep_s": dt, "success": False, "milestones": 0, "reason": f"certification run invalid: {exc}"})
            break
        if not tr.valid[0]:
            runs.append({"timestep_s": dt, "success": False, "milestones": 0,
                         "reason": "certification run diverged (non-finite or runaway state)"})
            break
        runs.append({"timestep_s": dt, "success": bool(out.success), "milestones": int(out.milestones),
                     "reason": out.reason, "max_penetration_m": out.details.get("max_penetration_m"),
                     "failed": out.details.get("failed")})
        if not out.success:
            break
    return dict(runs[-1], runs=runs)


def evaluate(task, design_or_geometry, optimizer: str | None = None, seed: int = 0,
             budget_steps: int | None = None, overrides: dict | None = None, start: str | None = None) -> Evaluation:
    """Optimize one structure and certify its success. Never raises for a bad simulation: a
    diverging or timed-out run is returned with valid=False, an impossible start with
    feasible=False. A stage-1 success counts only if it holds again when re-simulated at the
    certification step (`certify`); `start` overrides the optimizer's start (kinematic or zero).
    Deterministic: the work stops on counts (budget_steps simulation steps at most, default the
    task's optimizer.budget_steps), so the same task, structure and seed give the same
    Evaluation on any machine at any load; core_seconds is reported, never acted on."""
    from hot_core.optimize.stage1 import optimize
    from hot_core.sim.rollout import SimulationInvalid
    from hot_core.validate import check_tool
    t0 = time.process_time()
    task = load_task(task)
    task_name = task.name
    cfg = task.config(overrides)
    # an illegal tool is refused before any simulation: no evidence, and it must not stop a run
    tool, refused = check_tool(task, design_or_geometry)
    if refused:
        return Evaluation(task=task_name, valid=False, feasible=False, success=False, milestones=0,
                          milestones_total=len(cfg["milestones"]), progress=0.0, loss=float("inf"),
                          core_seconds=round(time.process_time() - t0, 4), reason=refused,
                          optimizer=optimizer or cfg["optimizer"].get("default", "cma"), seed=seed)
    method = optimizer or cfg["optimizer"].get("default", "cma")
    np.random.seed(seed)

    def done(**kw):
        base = dict(task=task_name, valid=True, feasible=True, success=False, milestones=0,
                    milestones_total=len(cfg["milestones"]), progress=0.0, loss=float("inf"),
                    core_seconds=0.0, optimizer=method, seed=seed)
        base.update(kw)
        base["core_seconds"] = round(time.process_time() - t0, 4)
        return Evaluation(**base)

    try:
        built, sim, tk = _setup(task, tool, overrides=overrides)
    except ValueError as exc:
        return done(valid=False, feasible=False, reason=f"model: {exc}")
    why = tk.feasibility()
    if why:
        return done(feasible=False, reason=why)
    try:
        res = optimize(tk, sim, method=method, seed=seed, budget_steps=budget_steps, start=start)
        tr = sim.rollout_action(res.action[None])
    except SimulationInvalid as exc:
        return done(valid=False, reason=str(exc))
    if not tr.valid[0]:
        return done(valid=False, reason="simulation diverged (non-finite or runaway state) on the final action",
                    action=action_doc(sim, res.action))
    out = tk.outcome(tr)
    loss = float(sum(r.loss for r in res.stages)) if res.stages else float("inf")
    every = max(1, int(round(0.01 / sim.dt)))   # 100 Hz path: enough for the arm's time parameterization
    details = {"stages": [asdict(r) for r in res.stages], "outcome": out.details, "rollouts": sim.rollouts,
               "sim_steps": sim.steps, "invalid_rollouts": res.invalid_rollouts, "stage1_success": out.success,
               "start": res.start}
    success, milestones, reason, certified = out.success, out.milestones if out.feasible else 0, out.reason, None
    if out.success:
        cert = certify(task, tool, res.action, overrides)
        details["certification"] = cert
        certified = cert["success"]
        if not certified:
            # a milestone that does not hold at the finer step was not reached
            success, milestones = False, min(milestones, cert["milestones"], len(cfg["milestones"]) - 1)
            reason = f"not certified at dt {cert['timestep_s'] * 1000:g} ms: " + (cert["reason"] or f"{cert['milestones']} milestones")
    return done(feasible=out.feasible, success=success, milestones=milestones, certified=certified,
                progress=0.99 if out.success and not success else out.progress, loss=loss,
                action=action_doc(sim, res.action), trajectory=sim.handle_path(tr, 0, every), reason=reason,
                details=details)
