"""A Design executed by the RM75-B inside its task scene, judged by the task's own milestones.

    execute_in_task(task, design, **kw) -> dict

One MuJoCo model holds both: the arm (hot_core.arm.model, the tool in its
gripper behind the compliant wrist) and the task scene exactly as the simulation layer
builds it (hot_core.sim.scene.build_spec: ground, static geoms, bolt, nails,
balls, water), with the sim's 4-DOF tool drive and its tool body deleted and
the remaining scene attached (MjSpec.attach) at the task world's origin under
the prefix "scene/". The arm base is placed by hot_core.arm's placement,
standing on the scene's ground (base_z = scene.ground_z), at a placement whose
whole plan keeps the arm clear of the scene (hot_core.arm.clearance). The
execution is hot_core.arm.execute_plan: the planned joint trajectory on the
arm's own servo, contacts between the tool heads and the scene active, and
the tool held through the arm's compliant wrist (hot_core.arm.model.Wrist)
with this task's drive numbers (task_wrist), so that the tool meets the scene
through the compliance stage 1 assumed. What the arm moves the wrist along is
config/arm.yaml compliant_wrist.follow (setpoint_series). Measured for
comparison with stage 1 (stage1_figures): the peak tool-scene contact force
(force_figures: net, over task_scene.force_window_s) and the tool's deviation
from the drive's set-points. The two models must agree where their solvers
have converged; the combined one can need more noslip sweeps than the sim's
own (the bolt task's seated bolt: its tests in tests/tasks/).

What is carried over from the sim model so that contact is the same physics:
  * the solver options (timestep, integrator, cone, impratio, gravity,
    disable flags, ...): copied from the task spec before attaching;
  * the heads' friction, solref and solimp: copied from the sim's own head
    geoms (the arm's model gives heads MuJoCo's defaults otherwise, and MuJoCo
    mixes both sides' contact parameters);
  * the sensors the task reads (marker positions, handle pose, tool contacts
    per scene body): re-created in the same order on the arm's tool, so the
    combined model's sensordata has the sim model's layout and is handed to
    Task.outcome unchanged;
  * the water: the same passive-force callback and parameters, with the body
    ids of the combined model.

Mapping the execution onto Task.outcome (a Trace of the sim model):
  * scene joints (qpos, qvel) are copied by name into the sim model's layout;
  * the tool's drive coordinates (x, y, z, rot), which no longer exist, are
    recovered from the executed handle pose through the sim's own drive chain
    (root frame, slide axes, hinge axis, handle mount, read from the compiled
    sim model). APPROXIMATION: rot is the twist of the handle's rotation about
    the hinge axis (swing-twist split); the arm can also tilt the tool a
    little off that axis, which the 4-DOF drive could not, and that tilt is
    dropped. Only the scoop task reads rot in its milestones (the approach angle);
    the loss terms that read it are not evaluated here.
  * time: the planner slows the design where the arm's limits require (the
    reports' time_stretch, often 2-4x), so the task's knot instants are moved
    to the execution time at which the plan passes their nominal time (the
    plan's own map from path times to timed-plan times). Each milestone is
    checked at that step, on the full-rate executed record (no resampling, so
    a brief contact is not skipped). APPROXIMATION: the scene keeps its own
    real-time dynamics while the tool moves slower, so what is evaluated is
    the slowed motion (a hammer blow lands slower, a ball rolls further ahead
    of a slower sweep). That is the honest question -- does the task still
    work when the arm, not the ideal drive, moves the tool -- not a replay of
    the ideal rollout.
  * the record continues for the execution's settle time after the plan ends;
    the last knot is the plan's end (the design's trajectory, the sim layer's
    handle_path, runs to the horizon itself).
  * Trace.ctrl (read only by loss terms, not by outcomes) holds the recovered
    drive coordinates.

Not simulated: the arm's links and gripper have no contacts (as in
hot_core.arm.model). They are checked instead: at a fixed interval, every arm
geom except the tool's is measured against every colliding scene geom
(mj_geomDistance); a penetration deeper than the tolerance is reported
(arm_scene_penetration_m, arm_scene_overlap_samples, the worst pair) and
fails `success`, because a real arm would have hit something there. The base
and joint-1 housing stand on the ground by construction and are not measured
against it.

Numbers are in config/arm.yaml, section task_scene.
"""
from __future__ import annotations

import copy
import time

import mujoco
import numpy as np

from hot_core.arm.clearance import clearance_pairs
from hot_core.arm.clearance import settings as safety_settings
from hot_core.arm.config import ArmConfig, load_arm_config
from hot_core.arm.errors import TrajectoryRefused
from hot_core.arm.execute import execute_plan
from hot_core.arm.model import HANDLE_SITE, PREFIX, Wrist
from hot_core.arm.plan import plan_trajectory
from hot_core.errors import ConfigError
from hot_core.rotations import quat_conj, quat_mul, twist_angle
from hot_core.execution.figures import (_ratio, _tool_deviation, force_figures, mount_figures, stage1_figures,
                                        tool_contact_forces)
from hot_core.execution.wrist import (TOOL_JOINTS, drive_poses, execution_timestep, follow_mode, setpoint_series,
                                      task_wrist)

SCENE_PREFIX = "scene/"
# the reason execute_plan gives when the observer's summary says the task failed
TASK_REASON = "task not achieved under arm execution"
# joint type -> (qpos, qvel) sizes, keyed by the integer model.jnt_type holds
_SIZES = {int(mujoco.mjtJoint.mjJNT_FREE): (7, 6), int(mujoco.mjtJoint.mjJNT_BALL): (4, 3),
          int(mujoco.mjtJoint.mjJNT_SLIDE): (1, 1), int(mujoco.mjtJoint.mjJNT_HINGE): (1, 1)}
# solver options of the task spec that the combined model takes over
_OPTION_FIELDS = ("timestep", "integrator", "gravity", "cone", "impratio", "noslip_iterations",
                  "disableflags", "enableflags", "density", "viscosity", "wind", "magnetic", "tolerance",
                  "iterations", "ls_iterations", "solver", "o_margin", "o_solref", "o_solimp", "o_friction")


def _settings(cfg: ArmConfig) -> dict:
    sec = cfg.raw.get("task_scene")
    if not isinstance(sec, dict):
        raise ConfigError(cfg.path, "task_scene", "missing section (hot_core.execution.task_scene)")
    for key in ("trajectory_rate_hz", "clearance_interval_s", "force_window_s"):
        if key not in sec:
            raise ConfigError(cfg.path, f"task_scene.{key}", "missing")
    safe = safety_settings(cfg)
    return {**sec, "clearance_tolerance_m": float(safe["clearance_tolerance_m"]),
            "clearance_distmax_m": float(safe["clearance_distmax_m"])}


# ---------------------------------------------------------------- the design's motion

def _as_design(task, design):
    """(the loaded task, the Design) from a task (or None: the design's own) and a Design,
    its dict or JSON."""
    from hot_core.design import Design
    from hot_core.tasks import load_task
    if isinstance(design, dict):
        design = Design.from_dict(design)
    elif isinstance(design, str):
        design = Design.from_json(design)
    if not isinstance(design, Design):
        raise TypeError(f"design must be a Design, its dict or JSON, got {type(design).__name__}")
    task = load_task(task or design.task)
    if task.name != design.task:
        raise ValueError(f"design is for task {design.task!r}, not {task.name!r}")
    return task, design


def _ideal(task, design, settings, budget_steps, seed):
    """(trajectory, ideal outcome dict or None, Task, Simulator) from the sim layer.

    A design that carries an action is replayed (the ideal drive's outcome, and
    its handle path if the design has none); one without an action is
    optimized first with hot_core.evaluate.evaluate. The Task and Simulator are
    the sim layer's own, reused to judge the arm's execution."""
    from hot_core.evaluate import evaluate, replay
    trajectory, action, ideal = design.trajectory, design.action, None
    if action is None and trajectory is None:
        ev = evaluate(task, design, seed=seed, budget_steps=budget_steps)
        ideal = {"success": bool(ev.success), "milestones": int(ev.milestones), "valid": bool(ev.valid),
                 "reason": ev.reason, "source": "evaluate", "details": _jsonable(ev.details.get("outcome", {}))}
        if ev.action is None or ev.trajectory is None:
            return None, ideal, None, None, None
        action, trajectory = ev.action, ev.trajectory
    if action is None:
        # a trajectory without its action: the ideal outcome is unknown; a rest
        # action only builds the Task and Simulator the outcome is judged with
        knots = int(task.cfg["action"]["knots"])
        _, _, sim, tk = replay(task, design, np.zeros((knots, 4)))
        return trajectory, ideal, tk, sim, None
    out, tr, sim, tk = replay(task, design, action)
    if ideal is None:
        ideal = {"success": bool(out.success), "milestones": int(out.milestones), "valid": bool(tr.valid[0]),
                 "reason": out.reason, "source": "replay", "details": _jsonable(out.details)}
    if trajectory is None:
        every = max(1, int(round(1.0 / (float(settings["trajectory_rate_hz"]) * sim.dt))))
        trajectory = sim.handle_path(tr, 0, every)
    return trajectory, ideal, tk, sim, tr


def _path(sim, coords, every):
    pos, quat = drive_poses(sim.m, coords[::every])
    t = np.arange(len(coords))[::every] * sim.dt
    return {"t": [round(float(x), 6) for x in t], "position": pos.tolist(), "quaternion": quat.tolist()}


# ---------------------------------------------------------------- the combined model

class SceneMerge:
    """scene_hook for execute_plan: the task scene (sim layer), tool drive removed, into the arm's spec."""

    def __init__(self, task, tool, timestep: float | None = None):
        # tool: a ToolGeometry or a ToolShape (hot_core.cage), the same the arm's model holds
        from hot_core.cage import geometry_of
        self.task, self.tool, self.geometry, self.timestep = task, tool, geometry_of(tool), timestep
        self.scene_joints: list[str] = []

    def __call__(self, spec: mujoco.MjSpec) -> None:
        from hot_core.sim.scene import build_spec
        scene, info = build_spec(self.task, self.tool, timestep=self.timestep)
        self.cfg = info["cfg"]
        self.scene_joints = list(info["scene_joints"])
        for name in _OPTION_FIELDS:
            if hasattr(scene.option, name):
                setattr(spec.option, name, copy.deepcopy(getattr(scene.option, name)))
        if self.timestep is not None:
            spec.option.timestep = self.timestep
        # the tool's contact parameters (and whether each part collides at all), from the
        # sim's own tool geoms: the handle and every head
        pairs = [(scene.geom("handle"), spec.geom(f"{PREFIX}tool/handle"))]
        pairs += [(scene.geom(f"head_{i}"), spec.geom(f"{PREFIX}tool/head{i - 1}"))
                  for i in range(1, len(self.geometry.bodies))]
        for h, g in pairs:
            g.friction, g.solref, g.solimp = h.friction.copy(), h.solref.copy(), h.solimp.copy()
            g.contype, g.conaffinity, g.condim, g.priority = h.contype, h.conaffinity, h.condim, h.priority
        sensors = [dict(name=s.name, type=s.type, objtype=s.objtype, objname=s.objname, reftype=s.reftype,
                        refname=s.refname, intprm=np.array(s.intprm)) for s in scene.sensors]
        # the drive and the tool it carries are the arm's job now
        for a in list(scene.actuators):
            scene.delete(a)
        for s in list(scene.sensors):
            scene.delete(s)
        scene.delete(scene.body("tool_root"))
        spec.attach(scene, prefix=SCENE_PREFIX, frame=spec.worldbody.add_frame())
        water = self.cfg.get("water")
        if water:
            # the callback finds its parameters by this exact name
            spec.numeric(SCENE_PREFIX + "hot_water").name = "hot_water"
        rename = {"tool": PREFIX + "tool", "handle_centre": HANDLE_SITE, "world": "world",
                  "handle": f"{PREFIX}tool/handle"}
        rename.update({f"head_{i}": f"{PREFIX}tool/head{i - 1}" for i in range(1, len(self.geometry.bodies))})
        rename.update({f"marker_{g.label}": f"{PREFIX}marker/{g.label}" for g in self.geometry.groups})
        for s in sensors:
            se = spec.add_sensor()
            se.name, se.type, se.objtype, se.reftype = s["name"], s["type"], s["objtype"], s["reftype"]
            se.objname = rename.get(s["objname"], SCENE_PREFIX + s["objname"])
            se.refname = rename.get(s["refname"], SCENE_PREFIX + s["refname"]) if s["refname"] else ""
            se.intprm = s["intprm"]
        if water:
            self._water(spec, water)

    def _water(self, spec, water):
        from hot_core.sim import passive as water_mod
        # body ids exist only after compiling; the execution compiles the same
        # spec again, so the ids found on this probe are the ones it will have
        probe = spec.compile()
        vals = [float(water["level_z"]), float(water["density"]), float(water["drag_coefficient"]),
                float(water["rot_damping"]), len(water["bodies"])]
        for name in water["bodies"]:
            bid = mujoco.mj_name2id(probe, mujoco.mjtObj.mjOBJ_BODY, SCENE_PREFIX + name)
            if bid < 0:
                raise ValueError(f"water body {name!r} is not in the combined model")
            vals += [float(bid), float(probe.geom_size[probe.body_geomadr[bid]][0])]
        num = spec.numeric("hot_water")
        num.data = vals + [0.0] * max(0, len(num.data) - len(vals))
        water_mod.install()


# ---------------------------------------------------------------- recording and judging

def drive_coordinates(sim_model: mujoco.MjModel, pos: np.ndarray, quat: np.ndarray) -> np.ndarray:
    """Handle poses in the task world (N,3), (N,4) -> the sim tool drive's (x, y, z, rot).

    Inverts the sim layer's chain: the tool_root body (pos, quat) carries the
    slides x, y, z and then the hinge, all in its frame; the tool body hangs
    under it at the mount quaternion. rot is the twist about the hinge axis
    (see the module docstring)."""
    m = sim_model
    root = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool_root")
    tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
    jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in TOOL_JOINTS]
    p_root, q_root, q_mount = m.body_pos[root], m.body_quat[root], m.body_quat[tool]
    R_root = np.empty(9)
    mujoco.mju_quat2Mat(R_root, q_root)
    R_root = R_root.reshape(3, 3)
    A = np.column_stack([m.jnt_axis[j] for j in jid[:3]])      # slide axes, root frame
    local = (pos - p_root) @ R_root                             # R_root^T (p - p_root), row-wise
    xyz = np.linalg.solve(A, local.T).T
    # hinge rotation = q_root^-1 * q_tool * q_mount^-1
    q_h = quat_mul(quat_mul(quat_conj(q_root)[None], quat), quat_conj(q_mount)[None])
    rot = twist_angle(q_h, m.jnt_axis[jid[3]])
    return np.column_stack([xyz, rot])


class TaskObserver:
    """observer for execute_plan: records the combined model's state each step;
    summary() judges it with the task's own outcome."""

    def __init__(self, merge: SceneMerge, tk, sim, plan, settings: dict, record_interval_s: float | None = None):
        self.merge, self.tk, self.sim, self.plan, self.settings = merge, tk, sim, plan, settings
        self.qpos, self.qvel, self.sensor, self.hpos, self.hquat = [], [], [], [], []
        self.model = None
        self.outcome = None
        # optional, for watching the execution (hot_core.render): the combined model's whole
        # qpos every record_interval_s, with its time; read only, it changes no result
        self.record_interval_s = record_interval_s
        self.recorded_t, self.recorded_qpos = [], []
        self.clearance = {"samples": 0, "overlap_samples": 0, "min_distance_m": float("inf"), "worst_pair": None}
        self.force = []          # the tool's net contact force on the scene at every step (N)
        self.normal_force = []   # and its contact points' normal forces added up (tool_contact_forces)

    def _index(self, model):
        self.model = model
        sm = self.tk.b.model
        # sensordata layout must be the sim model's, or Task.outcome would read the wrong numbers
        for i in range(sm.nsensor):
            name = sm.sensor(i).name
            j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if j < 0 or model.sensor_adr[j] != sm.sensor_adr[i] or model.sensor_dim[j] != sm.sensor_dim[i]:
                raise RuntimeError(f"sensor {name!r} is laid out differently in the combined model")
        self.q_src, self.q_dst, self.v_src, self.v_dst = [], [], [], []
        for jn in self.merge.scene_joints:
            js = mujoco.mj_name2id(sm, mujoco.mjtObj.mjOBJ_JOINT, jn)
            jc = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, SCENE_PREFIX + jn)
            nq, nv = _SIZES[int(sm.jnt_type[js])]
            self.q_src += range(model.jnt_qposadr[jc], model.jnt_qposadr[jc] + nq)
            self.q_dst += range(sm.jnt_qposadr[js], sm.jnt_qposadr[js] + nq)
            self.v_src += range(model.jnt_dofadr[jc], model.jnt_dofadr[jc] + nv)
            self.v_dst += range(sm.jnt_dofadr[js], sm.jnt_dofadr[js] + nv)
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HANDLE_SITE)
        self.tool_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PREFIX + "tool")
        self._check_water(model)
        self._clearance_pairs(model)
        self.every = max(1, int(round(float(self.settings["clearance_interval_s"]) / model.opt.timestep)))
        self.record_every = (max(1, int(round(self.record_interval_s / model.opt.timestep)))
                             if self.record_interval_s else 0)
        self.step = 0

    def _check_water(self, model):
        """The water parameters name the combined model's ball bodies (ids were taken from a probe compile)."""
        water = self.merge.cfg.get("water")
        if not water:
            return
        nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "hot_water")
        vals = model.numeric_data[model.numeric_adr[nid]:model.numeric_adr[nid] + model.numeric_size[nid]]
        for i, name in enumerate(water["bodies"]):
            if model.body(int(vals[5 + 2 * i])).name != SCENE_PREFIX + name:
                raise RuntimeError(f"water parameters point at the wrong body for {name!r}")

    def _clearance_pairs(self, model):
        """(arm geom, scene geom) pairs to measure: arm geoms except the tool's
        (its heads collide for real; its handle never collides, as in the sim)
        against scene geoms that collide with anything (hot_core.arm.clearance)."""
        self.pairs = clearance_pairs(model, self.plan.cfg, SCENE_PREFIX + "ground")[0]

    def __call__(self, model, data):
        if self.model is None:
            self._index(model)
            self.data = data
        self.qpos.append(data.qpos[self.q_src].copy())
        self.qvel.append(data.qvel[self.v_src].copy())
        self.sensor.append(data.sensordata.copy())
        self.hpos.append(data.site_xpos[self.site].copy())
        self.hquat.append(data.xquat[self.tool_body].copy())
        net, normal = tool_contact_forces(model, data, self.tool_body) if data.ncon else (0.0, 0.0)
        self.force.append(net)
        self.normal_force.append(normal)
        self.step += 1
        if self.step % self.every == 0:
            self._measure(model, data)
        if self.record_every and (self.step - 1) % self.record_every == 0:
            self.recorded_t.append(float(data.time))
            self.recorded_qpos.append(data.qpos.copy())

    def _measure(self, model, data):
        c = self.clearance
        dmax = float(self.settings["clearance_distmax_m"])
        tol = float(self.settings["clearance_tolerance_m"])
        worst = np.inf
        for a, s in self.pairs:
            d = mujoco.mj_geomDistance(model, data, a, s, dmax, None)
            if d < worst:
                worst, pair = d, (a, s)
        c["samples"] += 1
        if worst < min(c["min_distance_m"], dmax):
            c["min_distance_m"] = float(worst)
            c["worst_pair"] = [model.geom(pair[0]).name, model.geom(pair[1]).name]
        elif not np.isfinite(c["min_distance_m"]):
            c["min_distance_m"] = dmax       # nothing within reach of the measurement
        if worst < -tol:
            c["overlap_samples"] += 1

    def trace(self):
        """The execution as a Trace of the sim model, and a Simulator view whose
        knot steps are the execution steps at the knots' planned times."""
        from hot_core.sim.rollout import Trace
        sm, sim = self.tk.b.model, self.sim
        n = len(self.qpos)
        dt = float(self.model.opt.timestep)
        qpos = np.tile(sm.qpos0, (n, 1))
        qvel = np.zeros((n, sm.nv))
        qpos[:, self.q_dst] = np.asarray(self.qpos)
        qvel[:, self.v_dst] = np.asarray(self.qvel)
        drive = drive_coordinates(sm, np.asarray(self.hpos), np.asarray(self.hquat))
        qpos[:, self.tk.b.tool_qpos] = drive
        tool_v = np.gradient(drive, dt, axis=0) if n > 1 else np.zeros_like(drive)
        qvel[:, self.tk.b.tool_qvel] = tool_v
        sensor = np.asarray(self.sensor)
        t_nominal = sim.knot_steps * sim.dt
        t_exec = np.interp(t_nominal, self.plan.path_t, self.plan.timed.times)
        steps = np.clip(np.round(t_exec / dt).astype(int), 1, n)
        steps = np.maximum.accumulate(steps)
        view = copy.copy(sim)
        view.knot_steps, view.dt, view.nstep = steps, dt, n
        from hot_core.sim.rollout import BAD_WARNINGS
        warned = any(self.data.warning[w].number > 0 for w in BAD_WARNINGS)
        valid = bool(not warned and np.isfinite(qpos).all() and np.isfinite(qvel).all() and np.isfinite(sensor).all()
                     and np.abs(qvel[:, self.v_dst]).max(initial=0.0) < sim.max_speed)
        tr = Trace(t=np.arange(1, n + 1) * dt, qpos=qpos[None], qvel=qvel[None], sensor=sensor[None],
                   ctrl=drive[None], valid=np.array([valid]))
        # the gripper's clearance is the arm's own to measure (self.clearance, on the real
        # gripper), not the set-point probe's: this trace's ctrl is the tool's executed pose
        tr.gripper_pen = np.zeros((1, n))
        return tr, view, t_exec

    def summary(self) -> dict:
        tr, view, t_exec = self.trace()
        tk = copy.copy(self.tk)
        tk.sim = view
        out = tk.outcome(tr)
        self.outcome = out
        ok = bool(out.success and tr.valid[0])
        return {"name": self.tk.name, "success": ok, "milestones": int(out.milestones if out.feasible else 0),
                "milestones_total": int(self.tk.milestones_total), "progress": float(out.progress),
                "feasible": bool(out.feasible), "valid": bool(tr.valid[0]), "reason": out.reason,
                "details": _jsonable(out.details),
                "knot_times_nominal_s": [round(float(x), 4) for x in self.sim.knot_steps * self.sim.dt],
                "knot_times_executed_s": [round(float(x), 4) for x in t_exec]}


def _jsonable(d):
    if isinstance(d, dict):
        return {k: _jsonable(v) for k, v in d.items()}
    if isinstance(d, (list, tuple)):
        return [_jsonable(v) for v in d]
    if isinstance(d, (np.floating, np.integer, np.bool_)):
        return d.item()
    if isinstance(d, np.ndarray):
        return d.tolist()
    return d


# ---------------------------------------------------------------- the entry point

def execute_in_task(task: str | None, design, *, base_pose=None, base_z: float | None = None,
                    cfg: ArmConfig | None = None, follow_timing: bool | None = None,
                    budget_steps: int | None = None, seed: int = 0, keep: bool = False,
                    record_interval_s: float | None = None) -> dict:
    """Plan the design's handle trajectory for the RM75-B, execute it in the
    task scene and judge the task's milestones on the result.

    task: the task name (None: the design's). design: a Design (or its dict or
    JSON); without a trajectory its action is replayed, without either it is
    optimized first (hot_core.evaluate.evaluate, budget_steps, seed).
    base_pose: (position, yaw rad) or None for automatic placement; base_z:
    the surface the base stands on (default: the scene's ground).
    keep: also return the ExecutionReport under "report" and the TaskObserver
    (its per-step record and the Trace handed to the task) under "observer"
    (neither is JSON). record_interval_s: with keep, the observer also records the
    combined model's whole qpos every this many seconds (observer.recorded_t,
    recorded_qpos; observer.model is the model) for rendering; it changes no result.

    Returns a JSON-ready dict: success (task achieved under arm execution,
    within tracking tolerance and limits, and without the arm's body running
    into the scene), task_success, milestones, milestones_total, ideal (the
    ideal drive's outcome when known), tracking_rms_m, limit_violations,
    plan_seconds, duration_s, time_stretch, the clearance check, reasons.
    A refused trajectory gives success False, refused True and the refusal.
    """
    t0 = time.perf_counter()
    cfg = cfg or load_arm_config()
    settings = _settings(cfg)
    task, design = _as_design(task, design)
    from hot_core.validate import validated_tool
    tool = validated_tool(task, design)         # its stage-2 shape included
    total = len(task.milestones)
    base = {"task": task.name, "milestones_total": total}
    trajectory, ideal, tk, sim, tr = _ideal(task, design, settings, budget_steps, seed)
    base["ideal"] = ideal
    if trajectory is None:
        return {**base, "success": False, "refused": True, "reason": "no_trajectory", "task_success": False,
                "milestones": 0, "message": f"the design has no trajectory and optimizing it gave none ({ideal})"}
    task_cfg = task.cfg
    if base_z is None and base_pose is None:
        base_z = float(task_cfg["scene"]["ground_z"])
    wrist = task_wrist(cfg, sim.m, task_cfg, task.path) if sim is not None else Wrist.from_config(cfg)
    # what the arm moves: with the action known, the wrist's path from the drive's
    # set-points (see setpoint_series); else the design's handle path as it is
    plan_traj, stage1, s_pos = trajectory, None, None
    if tr is not None:
        every = max(1, int(round(1.0 / (float(settings["trajectory_rate_hz"]) * sim.dt))))
        follow = follow_mode(cfg, task, task_cfg)
        s_coords, w_coords = setpoint_series(tr, wrist, sim.dt, follow in ("filtered_setpoints", "clipped_setpoints"),
                                             tk.b.tool_qpos, clip=follow == "clipped_setpoints",
                                             force=follow == "drive_force", tool_qvel=tk.b.tool_qvel)
        if wrist is not None and follow != "tool_path":
            plan_traj = _path(sim, w_coords, every)
        s_pos = drive_poses(sim.m, s_coords)[0]
        stage1 = stage1_figures(sim, tr, s_pos, float(settings["force_window_s"]))
    base["stage1"] = stage1
    step = execution_timestep(cfg, task_cfg)
    try:
        plan = plan_trajectory(plan_traj, tool, base_pose=base_pose, base_z=base_z, cfg=cfg,
                               follow_timing=follow_timing, wrist=wrist, scene_hook=SceneMerge(task, tool, step),
                               ground=SCENE_PREFIX + "ground")
        merge = SceneMerge(task, tool, step)
        observer = TaskObserver(merge, tk, sim, plan, settings, record_interval_s=record_interval_s)
        report = execute_plan(plan, scene_hook=merge, observer=observer)
    except TrajectoryRefused as exc:
        return {**base, "success": False, "refused": True, "task_success": False, "milestones": 0, **exc.as_dict()}
    outcome = report.task
    clear = observer.clearance
    reasons = list(report.reasons)
    if clear["overlap_samples"]:
        reasons.append(f"the arm's body runs {-clear['min_distance_m'] * 1e3:.1f} mm into the scene "
                       f"({' / '.join(clear['worst_pair'])}); arm links are not simulated as colliding")
    # execute_plan's own reasons, less the task's verdict: tracking and limits only
    execution_ok = not [r for r in report.reasons if r != TASK_REASON]
    out = report.summary()     # every field of the plain execution report, as `hot execute` prints it
    out.update(base)
    dt = report.timestep_s
    # the peak also over the design's own path alone: after it the arm brakes what still
    # moves (timing.stop_past_end) and settles, which stage 1, cut at its horizon, never simulates
    path_end = report.duration_s - report.stop_duration_s
    under_arm = force_figures(observer.force or [0.0], observer.normal_force or [0.0], dt,
                              float(settings["force_window_s"]), until_step=int(round(path_end / dt)))
    under_arm.update(_tool_deviation(report, plan, trajectory, s_pos, sim))
    mount = mount_figures(cfg, report, under_arm)
    if mount.get("beyond_stroke"):
        reasons.append(f"the tool deflected {mount['deflection_max_m'] * 1e3:.1f} mm in its compliant mount, "
                       f"beyond the mount's {mount['stroke_m'] * 1e3:.0f} mm stroke (config/arm.yaml "
                       f"compliant_wrist.stroke_m)")
        execution_ok = False
    out.update({
        "mount": mount,
        "success": bool(execution_ok and outcome["success"] and not clear["overlap_samples"]),
        "refused": False,
        "task_success": bool(outcome["success"]),
        "execution_ok": bool(execution_ok),
        "milestones": outcome["milestones"],
        "progress": outcome["progress"],
        "outcome": outcome,
        "under_arm": under_arm,
        **{name: _ratio(under_arm, stage1, arm_key, s1_key) for name, arm_key, s1_key in (
            ("force_ratio", "peak_contact_force_n", "peak_contact_force_n"),
            ("force_ratio_in_path", "peak_contact_force_in_path_n", "peak_contact_force_n"),
            ("force_ratio_step", "peak_contact_force_step_n", "peak_contact_force_step_n"),
            ("normal_force_sum_ratio", "peak_normal_force_sum_n", "peak_normal_force_sum_n"))},
        "arm_scene_clearance": {**clear, "tolerance_m": float(settings["clearance_tolerance_m"]),
                                "interval_s": float(settings["clearance_interval_s"])},
        "reasons": reasons,
        "wall_seconds": time.perf_counter() - t0,
    })
    if keep:
        out["report"], out["observer"] = report, observer
    return out
