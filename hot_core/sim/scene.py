"""Task scene + tool -> MuJoCo model, built with mujoco.MjSpec.

The tool is one rigid body (the handle and every head are geoms of it), carried
by a chain of 3 slides and 1 hinge in the task's root frame. The hinge axis is
the structure's rotation mode (roll x, pitch y, yaw z), as the reference mounts
its handle. Each joint has a position actuator whose set-point is the action.
Every part of the tool collides, the handle included (the reference removes the
handle's contacts; a printed handle is as solid as its heads). Tool geoms carry the
task's sim.tool_priority, so a tool-scene contact uses the tool's friction as the
config states it (MuJoCo otherwise takes the larger of the two geoms' values, and
scene geoms default to 1.0); a scene geom with a higher priority (a steel nail
shank) uses its own.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import yaml

from hot_core.errors import ConfigError
from hot_core.cage import add_solid, geometry_of, markers, solids
from hot_core.geometry import ToolGeometry

ROTATION_AXES = {"roll": (1.0, 0.0, 0.0), "pitch": (0.0, 1.0, 0.0), "yaw": (0.0, 0.0, 1.0)}
TOOL_DOF = ("x", "y", "z", "rot")
# collision bits: scene geoms that the tool may touch carry bit 2 in conaffinity
TOOL_CONTYPE, TOOL_CONAFFINITY = 2, 0


def need(cfg: dict, key: str, path):
    """cfg[key] with an error that names the task file and the key."""
    if key not in cfg:
        raise ConfigError(path, key, "missing")
    return cfg[key]


def _arm_yaml() -> dict:
    from hot_core import config_dir
    with open(config_dir() / "arm.yaml") as fh:
        return yaml.safe_load(fh)


def gripper_housing(handle_half_length: float) -> tuple[float, float, float]:
    """The RM75-B gripper's housing in the handle frame, from config/arm.yaml (gripper,
    tool_mount): (radius, y0, y1), a cylinder along the handle's +Y from y0 to y1. The arm
    holds the handle grip_inset in from its +Y end with the flange length_m further back
    (hot_core.arm.model.ToolMount); the housing spans housing_length_m from the flange."""
    arm = _arm_yaml()
    g, mount = arm["gripper"], arm["tool_mount"]
    flange = handle_half_length - float(mount["grip_inset_m"]) + float(g["length_m"])
    return float(g["radius_m"]), flange - float(g["housing_length_m"]), flange


# mount.gripper_housing: where stage 1 keeps the arm's gripper out of the scene. "tool": on the
# tool (it collides; the arm follows the tool's own path, compliant_wrist.follow tool_path);
# "setpoint": where the drive's set-point puts it (measured, not simulated: the arm carries the
# gripper along the set-points and the compliant wrist lets the tool lag behind it, so after a
# strike the gripper is where the set-point is, tens of mm below the tool). true means "tool".
GRIPPER_HOUSING = ("tool", "setpoint")


def gripper_housing_mode(mount: dict, path) -> str | None:
    v = mount.get("gripper_housing")
    if v is None or v is False:
        return None
    v = "tool" if v is True else v
    if v not in GRIPPER_HOUSING:
        raise ConfigError(path, "mount.gripper_housing",
                          f"must be false, true, {' or '.join(GRIPPER_HOUSING)}; got {v!r}")
    return v


def _housing_geom(body, handle, r: float, y0: float, y1: float):
    g = body.add_geom()
    g.name = "gripper_housing"
    g.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    g.size = [r, 0.5 * (y1 - y0), 0.0]
    g.pos = np.asarray(handle.center, dtype=float) + np.array([0.0, 0.5 * (y0 + y1), 0.0])
    g.quat = [0.70710678, 0.70710678, 0.0, 0.0]
    g.density = 0.0
    g.rgba = [0.3, 0.3, 0.3, 0.4]
    return g


def drive_filtered(s: np.ndarray, tau, dt) -> np.ndarray:
    """The drive's set-points s (..., N, 4) filtered by its time constants tau (4,) = kv / kp:
    w_0 = s_0, w_{k+1} = s_k + (w_k - s_k) exp(-dt_k / tau). A wrist moved along w exerts the
    drive's own force (hot_core.execution.task_scene.setpoint_series). dt: the step, or the
    N - 1 intervals between the set-points' times."""
    s = np.asarray(s, dtype=float)
    tau = np.maximum(np.asarray(tau, dtype=float), 1e-12)
    w = np.empty_like(s)
    w[..., 0, :] = s[..., 0, :]
    if np.ndim(dt) == 0:
        from scipy.signal import lfilter
        a = np.exp(-float(dt) / tau)
        for j in range(s.shape[-1]):
            w[..., 1:, j] = lfilter([1.0 - a[j]], [1.0, -a[j]], s[..., :-1, j], axis=-1,
                                    zi=a[j] * s[..., :1, j])[0]
        return w
    decay = np.exp(-np.asarray(dt, dtype=float)[:, None] / tau[None, :])
    for k in range(s.shape[-2] - 1):
        w[..., k + 1, :] = s[..., k, :] + (w[..., k, :] - s[..., k, :]) * decay[k]
    return w


class GripperProbe:
    """The arm's gripper housing at the drive's set-points, against the scene: a copy of the
    task model with a second, never-simulated tool chain carrying only the housing. Its pose
    is the set-point's (the same slides and hinge), the scene bodies' the rollout's; MuJoCo's
    collision finds how deep the housing would run into any geom the tool may touch, as the
    arm's own plan check (hot_core.arm.clearance) will."""

    def __init__(self, spec: mujoco.MjSpec, geometry: ToolGeometry, cfg: dict, path, nq: int):
        mount, drive = cfg["mount"], cfg["drive"]
        rot_axis = ROTATION_AXES[geometry.rotation_mode]
        # the path the arm carries the gripper along (config/arm.yaml compliant_wrist.follow, or
        # the task's arm.follow): the set-points themselves, or filtered by the drive's time
        # constant kv / kp (hot_core.execution.task_scene.setpoint_series)
        follow = (cfg.get("arm") or {}).get("follow") or _arm_yaml()["compliant_wrist"]["follow"]
        if follow not in ("setpoints", "filtered_setpoints"):
            raise ConfigError(path, "mount.gripper_housing",
                              f"setpoint needs the arm to follow the set-points (arm.follow setpoints or "
                              f"filtered_setpoints), not {follow!r}")
        self.tau = None if follow == "setpoints" else np.array(
            [float(drive["slide"]["kv"]) / float(drive["slide"]["kp"])] * 3
            + [float(drive["hinge"]["kv"]) / float(drive["hinge"]["kp"])])
        spec = spec.copy()
        root = spec.worldbody.add_body()
        root.name = "gripper_probe_root"
        root.pos = mount["root_pos"]
        root.quat = _quat(mount.get("root_quat", [1.0, 0.0, 0.0, 0.0]))
        for name, ax in zip(TOOL_DOF, [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), rot_axis]):
            jn = root.add_joint()
            jn.name = f"gripper_probe_{name}"
            jn.type = mujoco.mjtJoint.mjJNT_HINGE if name == "rot" else mujoco.mjtJoint.mjJNT_SLIDE
            jn.axis = ax
        body = root.add_body()
        body.name = "gripper_probe"
        body.quat = _quat(mount["handle_quat"])
        body.mass, body.inertia, body.explicitinertial = 1e-3, [1e-6, 1e-6, 1e-6], True
        h = geometry.bodies[0]
        g = _housing_geom(body, h, *gripper_housing(float(h.half_extents[1])))
        g.contype, g.conaffinity = TOOL_CONTYPE, TOOL_CONAFFINITY
        self.m = spec.compile()
        m = self.m
        tool = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
        off = m.geom_bodyid == tool          # the tool itself is not the arm's business here
        m.geom_contype[off], m.geom_conaffinity[off] = 0, 0
        self.geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "gripper_housing")
        j0 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "gripper_probe_x")
        self.q_probe = int(m.jnt_qposadr[j0])
        if self.q_probe != nq:
            raise RuntimeError("the gripper probe's joints must follow the task model's")
        self.nq = nq
        self.d = mujoco.MjData(m)
        self.every = max(1, int(round(float(_arm_yaml()["safety"]["check_interval_s"]) / m.opt.timestep)))

    def followed(self, ctrl: np.ndarray, dt: float) -> np.ndarray:
        """(B, N, 4) set-points applied from step 0 -> where the arm holds the gripper after each
        step (drive_filtered, as the arm is commanded)."""
        if self.tau is None:
            return ctrl
        return drive_filtered(np.concatenate([ctrl, ctrl[:, -1:]], axis=1), self.tau, dt)[:, 1:]

    def depth(self, qpos: np.ndarray, setpoint: np.ndarray) -> tuple[np.ndarray, list]:
        """(N,) penetration of the housing (metres, >= 0) with the scene at qpos (N, nq) and the
        drive at setpoint (N, 4), and the geom each deepest one is into (None where clear)."""
        m, d = self.m, self.d
        out, into = np.zeros(len(qpos)), [None] * len(qpos)
        for i in range(len(qpos)):
            d.qpos[:self.nq] = qpos[i]
            d.qpos[self.q_probe:self.q_probe + 4] = setpoint[i]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            if not d.ncon:
                continue
            c = d.contact
            mine = (c.geom[:, 0] == self.geom) | (c.geom[:, 1] == self.geom)
            if mine.any():
                k = int(np.flatnonzero(mine)[np.argmin(c.dist[mine])])
                if c.dist[k] < 0:
                    out[i] = -float(c.dist[k])
                    other = int(c.geom[k, 0] if c.geom[k, 1] == self.geom else c.geom[k, 1])
                    into[i] = m.geom(other).name or "the scene's static geometry"
        return out, into

    def penetration(self, qpos: np.ndarray, setpoint: np.ndarray) -> np.ndarray:
        """(B, N) from (B, N, nq) and (B, N, 4): depth at every `every`-th step (the arm's plan
        check spacing, config/arm.yaml safety.check_interval_s), held until the next."""
        B, N = qpos.shape[:2]
        idx = np.arange(self.every - 1, N, self.every) if N >= self.every else np.array([N - 1])
        out = np.zeros((B, N))
        for b in range(B):
            dep = self.depth(qpos[b, idx], setpoint[b, idx])[0]
            out[b] = np.repeat(dep, self.every)[:N] if N >= self.every else dep[-1]
        return out


def material_density() -> float:
    from hot_core.library import load_library
    return load_library().density


@dataclass
class BuiltModel:
    model: mujoco.MjModel
    task: str
    tool_body: int           # body id of the rigid tool
    tool_qpos: np.ndarray    # qpos addresses of x, y, z, rot
    tool_qvel: np.ndarray
    markers: dict            # group label -> site id
    marker_sensor: dict      # group label -> sensordata address (3 values)
    contact_sensor: dict     # scene body name -> sensordata address (found, dist)
    touch_sensor: dict       # (tool geom, scene body or geom) -> sensordata address (found, net force xyz on the tool geom)
    handle_quat_sensor: int  # sensordata address of the tool frame quaternion (4)
    handle_pos_sensor: int   # sensordata address of the handle centre (3)
    scene_qpos: dict         # scene joint name -> qpos address
    scene_qvel: dict
    scene_bodies: dict       # scene body name -> body id
    head_geoms: list         # geom ids of the tool heads
    rot_axis: np.ndarray
    gripper_probe: GripperProbe | None = None   # mount.gripper_housing: setpoint


def _quat(v) -> np.ndarray:
    q = np.asarray(v, dtype=float)
    return q / np.linalg.norm(q)


def _add_scene_geom(body, g: dict, path, defaults: dict):
    kind = g.get("type", "box")
    types = {"box": mujoco.mjtGeom.mjGEOM_BOX, "sphere": mujoco.mjtGeom.mjGEOM_SPHERE,
             "cylinder": mujoco.mjtGeom.mjGEOM_CYLINDER, "plane": mujoco.mjtGeom.mjGEOM_PLANE,
             "capsule": mujoco.mjtGeom.mjGEOM_CAPSULE}
    if kind not in types:
        raise ConfigError(path, f"scene.geoms.{g.get('name')}.type", f"unknown geom type {kind!r}")
    geom = body.add_geom()
    geom.name = g.get("name", "")
    geom.type = types[kind]
    size = list(g["size"]) + [0.0] * (3 - len(g["size"]))
    geom.size = size
    if "pos" in g:
        geom.pos = g["pos"]
    if "quat" in g:
        geom.quat = _quat(g["quat"])
    if "rgba" in g:
        geom.rgba = g["rgba"]
    geom.contype = int(g.get("contype", 1))
    geom.conaffinity = int(g.get("conaffinity", 3))
    if "friction" in g:
        geom.friction = g["friction"]
    if "mass" in g:
        geom.mass = float(g["mass"])
    elif "density" in g:
        geom.density = float(g["density"])
    if "priority" in g:
        geom.priority = int(g["priority"])
    geom.solref = defaults["solref"]
    geom.solimp = defaults["solimp"]
    if "condim" in g:
        geom.condim = int(g["condim"])
    return geom


def build_spec(task, tool, timestep: float | None = None,
               overrides: dict | None = None) -> tuple[mujoco.MjSpec, dict]:
    """The MjSpec of a task's scene holding `tool` (a ToolGeometry, or a ToolShape: stage 2's
    deformed heads; Design.tool() gives either) (task: a loaded hot_core.tasks.Task; its
    rules' CREDIT_BODIES get per-tool-part contact sensors)."""
    geometry, head_solids, head_markers = geometry_of(tool), solids(tool), markers(tool)
    credit_bodies = getattr(task.rules, "CREDIT_BODIES", ()) if task.simulated else ()
    cfg = task.config(overrides)
    path = task.path
    sim, scene, mount, drive = cfg["sim"], cfg["scene"], cfg["mount"], cfg["drive"]
    if geometry.rotation_mode not in ROTATION_AXES:
        raise ValueError(f"rotation_mode must be one of {sorted(ROTATION_AXES)}, got {geometry.rotation_mode!r}")

    spec = mujoco.MjSpec()
    spec.modelname = task.name
    opt = spec.option
    opt.timestep = float(timestep or need(sim, "timestep", path))
    integrators = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
                   "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT, "rk4": mujoco.mjtIntegrator.mjINT_RK4}
    opt.integrator = integrators[sim.get("integrator", "implicitfast")]
    opt.gravity = sim.get("gravity", [0.0, 0.0, -9.81])
    if sim.get("cone", "pyramidal") == "elliptic":
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = float(sim.get("impratio", 1.0))
    if "noslip_iterations" in sim:
        opt.noslip_iterations = int(sim["noslip_iterations"])
    # a diverging step must surface as NaN, not be silently reset to the initial state
    opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    if "density" in sim:
        opt.density = float(sim["density"])
    if "viscosity" in sim:
        opt.viscosity = float(sim["viscosity"])
    defaults = {"solref": list(need(sim, "contact_solref", path)), "solimp": list(need(sim, "contact_solimp", path))}
    # Dry joint friction that stays dry in motion: MuJoCo's frictionloss is a soft constraint
    # whose default time constant (20 ms) brakes a moving nail like a ~10 ms exponential damper
    # (at 1 m/s: 8.4-9.2 mm where 45 N of Coulomb friction stops it in 2.2 mm) and lets the
    # constraint push along the motion; at 2 steps (the stiffest MuJoCo allows) it is a
    # threshold at rest and a constant force against the motion, at every step size
    dry = [2.0 * opt.timestep, 1.0] if sim.get("dry_friction", True) else None
    if sim.get("disable_refsafe"):
        opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_REFSAFE)

    wb = spec.worldbody
    light = wb.add_light()
    light.pos = [0.1, 0.0, 0.6]
    light.dir = [0.0, 0.0, -1.0]
    ground = wb.add_geom()
    ground.name = "ground"
    ground.type = mujoco.mjtGeom.mjGEOM_PLANE
    ground.size = [2.0, 2.0, 0.01]
    ground.pos = [0.0, 0.0, float(need(scene, "ground_z", path))]
    ground.rgba = [0.85, 0.85, 0.8, 1.0]
    ground.contype, ground.conaffinity = 1, 3
    ground.solref, ground.solimp = defaults["solref"], defaults["solimp"]
    if "ground_friction" in scene:
        ground.friction = scene["ground_friction"]

    info = {"scene_joints": [], "scene_bodies": []}
    for b in scene.get("bodies", []):
        if "name" not in b:
            raise ConfigError(path, "scene.bodies[].name", "every scene body needs a name")
        body = wb.add_body()
        body.name = b["name"]
        body.pos = b.get("pos", [0.0, 0.0, 0.0])
        if "quat" in b:
            body.quat = _quat(b["quat"])
        j = b.get("joint")
        if j:
            jt = j.get("type", "hinge")
            if jt == "free":
                jn = body.add_freejoint()
                jn.name = j.get("name", b["name"])
                if "damping" in j:
                    jn.damping = [float(j["damping"]), 0.0, 0.0]
            else:
                jn = body.add_joint()
                jn.name = j.get("name", b["name"])
                jn.type = {"hinge": mujoco.mjtJoint.mjJNT_HINGE, "slide": mujoco.mjtJoint.mjJNT_SLIDE}[jt]
                jn.axis = j.get("axis", [0.0, 0.0, 1.0])
                jn.damping = [float(j.get("damping", 0.0)), 0.0, 0.0]
                jn.armature = float(j.get("armature", 0.0))
                jn.frictionloss = float(j.get("frictionloss", 0.0))
                if dry is not None and jn.frictionloss > 0:
                    jn.solref_friction = dry
                if "range" in j:
                    jn.limited = mujoco.mjtLimited.mjLIMITED_TRUE
                    jn.range = j["range"]
                    jn.solref_limit = j.get("solref_limit", defaults["solref"])
                if "stiffness" in j:
                    jn.stiffness = [float(j["stiffness"]), 0.0, 0.0]
                if "springref" in j:
                    jn.springref = float(j["springref"])
            info["scene_joints"].append(jn.name)
        for g in b.get("geoms", []):
            _add_scene_geom(body, g, path, defaults)
        info["scene_bodies"].append(b["name"])
        for s in b.get("sites", []):
            site = body.add_site()
            site.name = s["name"]
            site.pos = s.get("pos", [0.0, 0.0, 0.0])
            site.size = [0.001, 0.001, 0.001]
    for g in scene.get("static_geoms", []):
        _add_scene_geom(wb, g, path, defaults)

    # ---- the tool ----
    root = wb.add_body()
    root.name = "tool_root"
    root.pos = need(mount, "root_pos", path)
    root.quat = _quat(mount.get("root_quat", [1.0, 0.0, 0.0, 0.0]))
    root.gravcomp = 1.0
    axes = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), ROTATION_AXES[geometry.rotation_mode]]
    for name, ax in zip(TOOL_DOF, axes):
        jn = root.add_joint()
        jn.name = f"tool_{name}"
        kind = "hinge" if name == "rot" else "slide"
        jn.type = mujoco.mjtJoint.mjJNT_HINGE if kind == "hinge" else mujoco.mjtJoint.mjJNT_SLIDE
        jn.axis = ax
        d = need(drive, kind, path)
        jn.armature = float(d["armature"])
        act = spec.add_actuator()
        act.name = f"drive_{name}"
        act.target = jn.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        act.set_to_position(kp=float(d["kp"]), kv=float(d["kv"]))
        if "force_limit" in d:
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.forcerange = [-float(d["force_limit"]), float(d["force_limit"])]
    tool = root.add_body()
    tool.name = "tool"
    tool.quat = _quat(need(mount, "handle_quat", path))
    tool.gravcomp = 1.0
    rho = material_density()
    hg = tool.add_geom()
    hg.name = "handle"
    hg.type = mujoco.mjtGeom.mjGEOM_CYLINDER
    h = geometry.bodies[0]
    hg.size = [geometry.handle_radius, float(h.half_extents[1]), 0.0]
    hg.pos = h.center
    hg.quat = [0.70710678, 0.70710678, 0.0, 0.0]   # cylinder axis (local z) onto the handle's Y
    hg.density = rho
    hg.rgba = [0.3, 0.3, 0.35, 1.0]
    fr = need(sim, "tool_friction", path)
    priority = int(sim.get("tool_priority", 1))

    def solid(g):
        g.contype, g.conaffinity = TOOL_CONTYPE, TOOL_CONAFFINITY
        g.friction = fr
        g.priority = priority
        g.solref, g.solimp = defaults["solref"], defaults["solimp"]

    solid(hg)
    for part in head_solids:
        # a deformed head is a convex mesh of the same density: its mass follows its volume
        g = add_solid(spec, tool, part, f"head_{part.body}")
        g.density = rho
        solid(g)
        g.rgba = [0.2, 0.5, 0.9, 1.0] if geometry.bodies[part.body].group is None else [0.95, 0.45, 0.15, 1.0]
    info["gripper_housing"] = gripper_housing_mode(mount, path)
    if info["gripper_housing"] == "tool":
        # the arm's gripper housing moves with the tool: stage 1 keeps it out of the scene too
        # (its contacts count as the tool's: penetration and the severe limit), massless
        solid(_housing_geom(tool, h, *gripper_housing(float(h.half_extents[1]))))
    for label, pos in head_markers.items():
        s = tool.add_site()
        s.name = f"marker_{label}"
        s.pos = pos
        s.size = [0.0015, 0.0015, 0.0015]
        s.rgba = [1.0, 0.0, 0.0, 1.0]
    hs = tool.add_site()
    hs.name = "handle_centre"
    hs.size = [0.001, 0.001, 0.001]

    # sensors read by the loss inside batched rollouts (rollout returns state and sensordata only)
    for grp in geometry.groups:
        se = spec.add_sensor()
        se.name = f"marker_pos_{grp.label}"
        se.type = mujoco.mjtSensor.mjSENS_FRAMEPOS
        se.objtype = mujoco.mjtObj.mjOBJ_SITE
        se.objname = f"marker_{grp.label}"
    se = spec.add_sensor()
    se.name = "handle_quat"
    se.type = mujoco.mjtSensor.mjSENS_FRAMEQUAT
    se.objtype = mujoco.mjtObj.mjOBJ_XBODY   # the body frame (mjOBJ_BODY would be its inertial frame)
    se.objname = "tool"
    se = spec.add_sensor()
    se.name = "handle_pos"
    se.type = mujoco.mjtSensor.mjSENS_FRAMEPOS
    se.objtype = mujoco.mjtObj.mjOBJ_SITE
    se.objname = "handle_centre"
    # deepest tool contact with each touchable scene body: (found, signed distance)
    # every scene body, and the world's static geoms, is watched: penetration anywhere counts
    info["contact_bodies"] = [b["name"] for b in scene.get("bodies", [])]
    for name in info["contact_bodies"] + ["world"]:
        se = spec.add_sensor()
        se.name = f"contact_{name}"
        se.type = mujoco.mjtSensor.mjSENS_CONTACT
        se.objtype = mujoco.mjtObj.mjOBJ_BODY
        se.objname = "tool"
        se.reftype = mujoco.mjtObj.mjOBJ_BODY
        se.refname = name
        se.intprm = [1 | 8, 1, 1]   # data = found | dist, reduce = mindist, num = 1
    # Which part of the tool touches what: for every tool geom (the handle, each head) its
    # contact with each scene body a milestone credits (found, net force xyz in the world frame,
    # on the tool geom) and with each named scene geom (a nail cap's parts), so that a milestone
    # credits only the work of the function group the task assigns it (hot_core.tasks.base.Rules)
    info["credit_bodies"] = list(credit_bodies or [])
    info["force_geoms"] = list(cfg.get("contact_force_geoms", []))
    tool_geoms = ["handle"] + [f"head_{i}" for i in range(1, len(geometry.bodies))]
    for part in tool_geoms:
        for kind, names in ((mujoco.mjtObj.mjOBJ_BODY, info["credit_bodies"]), (mujoco.mjtObj.mjOBJ_GEOM, info["force_geoms"])):
            for name in names:
                se = spec.add_sensor()
                se.name = f"touch_{part}_{name}"
                se.type = mujoco.mjtSensor.mjSENS_CONTACT
                se.objtype = mujoco.mjtObj.mjOBJ_GEOM
                se.objname = part
                se.reftype = kind
                se.refname = name
                se.intprm = [1 | 2, 3, 1]   # data = found | force, reduce = netforce, num = 1
    cap = drive.get("force_cap")
    if cap is not None:
        # the slides' forces together capped as a magnitude (hot_core/sim/passive.py), as the
        # arm's compliant wrist caps its force (config/arm.yaml compliant_wrist.force_limit_max)
        num = spec.add_numeric()
        num.name = "hot_drive_cap"
        num.data = [0.0] * 9
    water = cfg.get("water")
    if water:
        for key in ("level_z", "density", "drag_coefficient", "rot_damping", "bodies", "region"):
            if key not in water:
                raise ConfigError(path, f"water.{key}", "missing")
        num = spec.add_numeric()
        num.name = "hot_water"
        num.data = [0.0] * (5 + 2 * len(water["bodies"]))
        lo, hi = np.asarray(water["region"][0], float), np.asarray(water["region"][1], float)
        top = float(water["level_z"])
        vis = wb.add_geom()
        vis.name = "water_surface"
        vis.type = mujoco.mjtGeom.mjGEOM_BOX
        vis.pos = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + top) / 2]
        vis.size = [(hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, (top - lo[2]) / 2]
        vis.rgba = [0.3, 0.5, 0.9, 0.25]
        vis.contype, vis.conaffinity = 0, 0
        vis.mass = 0.0
        vis.group = 3
    info["cfg"] = cfg
    return spec, info


def build_model(task, tool, timestep: float | None = None, overrides: dict | None = None) -> BuiltModel:
    """The compiled task scene holding `tool` (ToolGeometry or ToolShape, see build_spec)."""
    geometry = geometry_of(tool)
    spec, info = build_spec(task, tool, timestep, overrides)
    m = spec.compile()
    if info["gripper_housing"] == "setpoint":
        info["gripper_probe"] = GripperProbe(spec, geometry, info["cfg"], task.path, m.nq)
    cap = info["cfg"]["drive"].get("force_cap")
    if cap is not None:
        from hot_core.sim import passive
        passive.install()
        slide = info["cfg"]["drive"]["slide"]
        names = [f"tool_{n}" for n in TOOL_DOF[:3]]
        dofs = [int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]) for n in names]
        acts = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"drive_{n}") for n in TOOL_DOF[:3]]
        passive.configure_drive_cap(m, float(cap), float(slide["kp"]), float(slide["kv"]), dofs, acts)
    water = info["cfg"].get("water")
    if water:
        from hot_core.sim import passive as water_mod
        water_mod.install()
        balls = []
        for name in water["bodies"]:
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            if bid < 0:
                raise ConfigError(task.path, "water.bodies", f"no scene body {name!r}")
            gid = int(m.body_geomadr[bid])
            balls.append((bid, float(m.geom_size[gid][0])))
        water_mod.configure(m, float(water["level_z"]), float(water["density"]), float(water["drag_coefficient"]),
                            float(water["rot_damping"]), balls)
    return index_model(m, task.name, geometry, info)


def index_model(m: mujoco.MjModel, task: str, geometry: ToolGeometry, info: dict) -> BuiltModel:
    def sadr(name):
        return int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)])
    jids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"tool_{n}") for n in TOOL_DOF]
    scene_qpos = {}
    scene_qvel = {}
    for jn in info["scene_joints"]:
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, jn)
        scene_qpos[jn] = int(m.jnt_qposadr[j])
        scene_qvel[jn] = int(m.jnt_dofadr[j])
    tool_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "tool")
    heads = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"head_{i}") for i in range(1, len(geometry.bodies))]
    return BuiltModel(
        model=m, task=task, tool_body=tool_body,
        tool_qpos=np.array([m.jnt_qposadr[j] for j in jids]),
        tool_qvel=np.array([m.jnt_dofadr[j] for j in jids]),
        markers={g.label: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"marker_{g.label}") for g in geometry.groups},
        marker_sensor={g.label: sadr(f"marker_pos_{g.label}") for g in geometry.groups},
        contact_sensor={n: sadr(f"contact_{n}") for n in info["contact_bodies"] + ["world"]},
        touch_sensor={(part, n): sadr(f"touch_{part}_{n}")
                      for part in ["handle"] + [f"head_{i}" for i in range(1, len(geometry.bodies))]
                      for n in info.get("credit_bodies", []) + info.get("force_geoms", [])},
        handle_quat_sensor=sadr("handle_quat"),
        handle_pos_sensor=sadr("handle_pos"),
        scene_qpos=scene_qpos, scene_qvel=scene_qvel,
        scene_bodies={n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in info["scene_bodies"]},
        head_geoms=heads,
        rot_axis=np.array(ROTATION_AXES[geometry.rotation_mode]),
        gripper_probe=info.get("gripper_probe"),
    )
