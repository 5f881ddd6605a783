"""The RM75-B as a MuJoCo model, built with MjSpec from its modified-DH table.

Frames: body `arm/link{i}` carries frame i of Craig's modified DH convention,
so joint i turns about that body's local Z through its origin. The flange is
frame 7 (site `arm/flange`). The gripper and the tool are rigid children of
link 7; the handle frame of the tool (hot_core.geometry) is the site
`arm/handle`, which is what the IK drives and what execution records.

Compliant wrist (config/arm.yaml compliant_wrist): between the gripper and
the tool sit three slides (along the handle frame's axes) and one hinge (about
the axis the task's drive turns the tool), each a servo at zero with the
stiffness, damping and force limit of hot_core/sim's tool drive (the slides'
force computed each step by hot_core.arm.execute.run_servo, so that their
per-axis limits may lie in the drive's frame and their sum is capped as a
magnitude, what the arm's wrist joints hold), and
its reflected mass (the drive's slide armature) as a mass that moves with the
tool, so that the tool meets the scene through the same compliance it met in
stage 1 instead of through the stiff arm. The site `arm/handle_ref` is the
undeflected handle (rigid on link 7): IK and the arm's tracking use it;
`arm/handle` rides on the tool. The unit's springs are preloaded for the
weight of the tool and of its moving mass (Wrist.gravity_compensated): a force
on the wrist's own joints, computed each step by hot_core.arm.execute.run_servo,
so the arm carries that weight. MuJoCo's body gravcomp, which stage 1's drive
uses, would lift it off every joint of the chain, the arm's too.

Collision: the arm's own geoms have no contacts (self-collision is not
modelled); the tool's heads carry contype 2, as in hot_core/sim, so a task
scene whose geoms set conaffinity bit 2 is touched by the tool only.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hot_core.arm.config import ArmConfig, load_arm_config
from hot_core.rotations import quat_mul, quat_to_mat
from hot_core.cage import add_solid, geometry_of, solids
from hot_core.cage import markers as tool_markers
from hot_core.geometry import ToolGeometry
from hot_core.library import load_library

PREFIX = "arm/"
TOOL_CONTYPE = 2          # matches hot_core/sim: heads collide with scene geoms that set bit 2
HANDLE_SITE = PREFIX + "handle"
HANDLE_REF_SITE = PREFIX + "handle_ref"
FLANGE_SITE = PREFIX + "flange"
WRIST_JOINTS = ("wrist_x", "wrist_y", "wrist_z", "wrist_rot")
WRIST_LIMIT_SITE = PREFIX + "wrist_limit_frame"
WRIST_SERVO_NUMERIC = PREFIX + "wrist_slide_servo"
WRIST_MASS_BODY = PREFIX + "wrist_moving_mass"
WRIST_PRELOAD_NUMERIC = PREFIX + "wrist_gravity_preload"


@dataclass(frozen=True)
class Wrist:
    """A compliant wrist: per-joint servo numbers (armature, kp, kv, force_limit) of
    its slides and its hinge, the hinge axis in the handle frame, and whether
    the wrist carries the tool's weight (gravity compensation, as the sim's drive)."""
    slide: dict
    hinge: dict
    hinge_axis: tuple
    gravity_compensated: bool = True
    # where the slides' per-axis force limits lie: None, along the slides themselves (they roll
    # with the flange); else a world quaternion, the frame of the task drive's slides, which do
    # not roll (the task's arm.wrist_limits: task_frame). The servo is then computed each step
    # (hot_core.arm.execute.run_servo): an actively controlled compliance unit
    limit_frame: tuple | None = None
    # the most the slides push with together, a magnitude (N; None: no cap beyond the
    # per-axis limits): compliant_wrist.force_limit_max, what the arm's wrist joints hold
    force_cap: float | None = None

    @classmethod
    def from_config(cls, cfg: ArmConfig, drive: dict | None = None, hinge_axis=None) -> "Wrist | None":
        """The configured wrist (None when disabled). drive: a task's drive section
        ({"slide": {...}, "hinge": {...}}), used instead of the arm's own numbers
        when compliant_wrist.match_task_drive is set; hinge_axis: the drive's hinge
        axis in the handle frame (default: compliant_wrist.hinge_axis_handle)."""
        w = cfg.raw.get("compliant_wrist") or {}
        if not w.get("enabled", False):
            return None
        src = drive if (drive is not None and w.get("match_task_drive", True)) else w
        keys = ("armature", "kp", "kv", "force_limit")
        slide = {k: float(src["slide"][k]) for k in keys}
        hinge = {k: float(src["hinge"][k]) for k in keys}
        # the unit never pushes harder than the arm behind it can hold (compliant_wrist.force_limit_max)
        from hot_core.arm.config import need
        cap = need(w, "force_limit_max", cfg, "compliant_wrist")
        slide["force_limit"] = min(slide["force_limit"], float(cap["slide"]))
        hinge["force_limit"] = min(hinge["force_limit"], float(cap["hinge"]))
        axis = np.asarray(hinge_axis if hinge_axis is not None else w["hinge_axis_handle"], float)
        axis = axis / np.linalg.norm(axis)
        return cls(slide, hinge, tuple(float(x) for x in axis), bool(w.get("gravity_compensated", True)),
                   force_cap=float(cap["slide"]))

    def as_dict(self) -> dict:
        return {"slide": dict(self.slide), "hinge": dict(self.hinge), "hinge_axis_handle": list(self.hinge_axis),
                "gravity_compensated": self.gravity_compensated,
                "limit_frame": None if self.limit_frame is None else list(self.limit_frame),
                "force_cap": self.force_cap}




@dataclass(frozen=True)
class ToolMount:
    """Rigid transform between the flange and the tool's handle frame.

    The gripper's grasp centre lies `gripper_length` along the flange's +Z; the
    handle is grasped there at `grip_inset` in from its +Y (grip) end, with the
    handle's +Y pointing back along the flange's -Z and handle +X = flange +X.
    """
    gripper_length: float
    grip_inset: float
    handle_half_length: float

    # handle axes in the flange frame: X -> X, Y -> -Z, Z -> Y (a -90 deg turn about X)
    QUAT_FLANGE_HANDLE = np.array([np.sqrt(0.5), -np.sqrt(0.5), 0.0, 0.0])

    @classmethod
    def from_config(cls, cfg: ArmConfig, tool: ToolGeometry | None = None) -> "ToolMount":
        half = (float(geometry_of(tool).bodies[0].half_extents[1]) if tool is not None
                else float(cfg.tool_mount["default_handle_half_length_m"]))
        return cls(float(cfg.gripper["length_m"]), float(cfg.tool_mount["grip_inset_m"]), half)

    @property
    def pos_flange_handle(self) -> np.ndarray:
        grip_y = self.handle_half_length - self.grip_inset
        return np.array([0.0, 0.0, self.gripper_length + grip_y])

    def handle_to_flange(self, pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World poses of the handle frame (N,3),(N,4) -> world poses of the flange."""
        q_hf = np.array([self.QUAT_FLANGE_HANDLE[0], *(-self.QUAT_FLANGE_HANDLE[1:])])
        q_wf = quat_mul(quat, q_hf)
        R_wf = quat_to_mat(q_wf)
        p_wf = pos - np.einsum("...ij,j->...i", R_wf, self.pos_flange_handle)
        return p_wf, q_wf


def _mdh_child_frame(a: float, alpha: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    # Craig: T = RotX(alpha) TransX(a) RotZ(theta) TransZ(d); at theta = 0 the
    # RotZ commutes with TransZ(d), so the child frame sits at
    # (a, 0, 0) + RotX(alpha) (0, 0, d) and is turned by RotX(alpha).
    pos = np.array([a, -np.sin(alpha) * d, np.cos(alpha) * d])
    quat = np.array([np.cos(alpha / 2), np.sin(alpha / 2), 0.0, 0.0])
    return pos, quat


def _add_unit_mass(body, wrist: Wrist):
    # The unit's moving mass (the drive's slide armature, its reflected mass) is a mass that
    # moves with the tool, on the hinge axis. As armature of the wrist's slides it resisted
    # only the tool's motion relative to the flange: whenever the arm accelerated, it pushed
    # the tool with that mass times the arm's acceleration (3 N at 3 m/s^2; Hammer's tool ran 4 mm
    # ahead of stage 1's and met the nail 0.3 s early), a force stage 1's drive, whose slides stand in the world, never makes.
    body.add_body(name=WRIST_MASS_BODY, mass=wrist.slide["armature"], inertia=[1e-9] * 3, explicitinertial=True)


def add_tool(parent, tool: ToolGeometry | None, cfg: ArmConfig, mount: ToolMount,
             density: float | None = None, wrist: Wrist | None = None, spec: mujoco.MjSpec | None = None,
             wrist_rigid: bool = False):
    """Add the tool as a child body of `parent` (the flange body) at the mount:
    rigid, or behind a compliant `wrist` (its servos are added to `spec`). wrist_rigid:
    the wrist undeflected and locked, only its moving mass carried with the tool (the
    plan's model: what the arm holds, for feed-forward and the effort check)."""
    density = load_library().density if density is None else density
    parent.add_site(name=HANDLE_REF_SITE, pos=mount.pos_flange_handle, quat=ToolMount.QUAT_FLANGE_HANDLE,
                    size=[0.003, 0, 0])
    body = parent.add_body(name=PREFIX + "tool", pos=mount.pos_flange_handle,
                           quat=ToolMount.QUAT_FLANGE_HANDLE)
    if wrist is not None and wrist_rigid:
        _add_unit_mass(body, wrist)
    elif wrist is not None:
        if wrist.gravity_compensated:
            num = spec.add_numeric()
            num.name = WRIST_PRELOAD_NUMERIC
            num.data = [1.0]
        axes = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), wrist.hinge_axis]
        for name, ax in zip(WRIST_JOINTS, axes):
            d = wrist.hinge if name == "wrist_rot" else wrist.slide
            # the slides' armature is the unit's moving mass (below), not a rotor on them
            j = body.add_joint(name=PREFIX + name, axis=list(ax), armature=d["armature"] if name == "wrist_rot" else 0.0,
                               type=mujoco.mjtJoint.mjJNT_HINGE if name == "wrist_rot" else mujoco.mjtJoint.mjJNT_SLIDE)
            act = spec.add_actuator(name=PREFIX + name, target=j.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
            if name != "wrist_rot":
                act.set_to_motor()          # run_servo computes the slides' force (limits, cap)
            else:
                act.set_to_position(kp=d["kp"], kv=d["kv"])
            act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            # a limit box in another frame projects onto each slide with up to sqrt(3) x its limit
            bound = d["force_limit"] * (np.sqrt(3.0) if wrist.limit_frame is not None and name != "wrist_rot" else 1.0)
            act.forcerange = [-bound, bound]
        _add_unit_mass(body, wrist)
        if wrist.limit_frame is not None:
            # the limits' frame is fixed in the world (a site of it)
            spec.worldbody.add_site(name=WRIST_LIMIT_SITE, quat=list(wrist.limit_frame), size=[0.001, 0, 0])
        # the slides' servo numbers travel in the model: kp, kv, per-axis limit, magnitude cap (0: none)
        num = spec.add_numeric()
        num.name = WRIST_SERVO_NUMERIC
        num.data = [wrist.slide["kp"], wrist.slide["kv"], wrist.slide["force_limit"], wrist.force_cap or 0.0]
    if tool is None:
        radius = float(cfg.tool_mount["default_handle_radius_m"])
        half = mount.handle_half_length
        heads = []
        markers = {}
    else:
        geometry = geometry_of(tool)
        radius = float(geometry.handle_radius)
        half = float(geometry.bodies[0].half_extents[1])
        heads = solids(tool)                 # boxes, or stage 2's deformed heads as convex meshes
        markers = tool_markers(tool)
    # cylinders are built along local Z; this turn puts the axis on handle Y
    body.add_geom(name=PREFIX + "tool/handle", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[radius, half, 0], quat=[np.sqrt(0.5), -np.sqrt(0.5), 0, 0],
                  mass=density * np.pi * radius ** 2 * 2 * half,
                  contype=0, conaffinity=0, rgba=[0.9, 0.6, 0.2, 1])
    for k, part in enumerate(heads):
        g = add_solid(spec, body, part, f"{PREFIX}tool/head{k}")
        g.density = density                  # a deformed head's mass follows its volume
        g.contype, g.conaffinity, g.rgba = TOOL_CONTYPE, 0, [0.9, 0.5, 0.1, 1]
    body.add_site(name=HANDLE_SITE, size=[0.004, 0, 0])
    for label, m in markers.items():
        body.add_site(name=f"{PREFIX}marker/{label}", pos=m, size=[0.003, 0, 0])
    return body


def build_arm_spec(cfg: ArmConfig | None = None, tool: ToolGeometry | None = None,
                   base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0),
                   timestep: float | None = None, wrist: Wrist | None = None,
                   wrist_rigid: bool = False) -> mujoco.MjSpec:
    """An MjSpec of the RM75-B on a fixed base at (base_pos, base_quat) in the
    world, with the gripper and `tool` (a ToolGeometry or a ToolShape, its heads as
    hot_core.cage.solids builds them, or a bare default handle when None) at the flange. One actuator per joint: a position servo
    whose set-point also carries velocity and torque feed-forward (see
    hot_core.arm.execute). wrist: a compliant Wrist between gripper and tool
    (None: the tool is rigid in the gripper, as planning assumes; with wrist_rigid the
    wrist is locked and only its moving mass rides with the tool, planning's model of
    what the arm carries)."""
    cfg = cfg or load_arm_config()
    spec = mujoco.MjSpec()
    spec.modelname = "rm75b"
    spec.compiler.degree = False          # every angle here is in radians
    spec.option.timestep = float(timestep or cfg.execution["timestep_s"])
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    links = cfg.links
    base = spec.worldbody.add_body(name=PREFIX + "base", pos=np.asarray(base_pos, float),
                                   quat=np.asarray(base_quat, float))
    bh = float(links["base_height_m"])
    base.add_geom(name=PREFIX + "base_geom", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                  size=[float(links["base_radius_m"]), bh / 2, 0], pos=[0, 0, bh / 2],
                  mass=float(links["base_mass_kg"]), contype=0, conaffinity=0,
                  rgba=[0.7, 0.7, 0.75, 1])
    parent = base
    kp = np.asarray(cfg.execution["kp_n_m_rad"], float)
    kd = np.asarray(cfg.execution["kd_n_m_s_rad"], float)
    for i in range(7):
        a, alpha, d = cfg.mdh[i]
        pos, quat = _mdh_child_frame(a, alpha, d)
        body = parent.add_body(name=f"{PREFIX}link{i + 1}", pos=pos, quat=quat)
        name = PREFIX + cfg.joint_names[i]
        body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                       range=[cfg.q_min[i], cfg.q_max[i]], limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                       armature=cfg.armature[i], damping=cfg.damping[i])
        # Mass geometry: a link whose d_i > 0 is the column along its own Z
        # back to the previous joint; a d_i = 0 link (a joint housing) reaches
        # half-way towards the next frame. The flange link is a short disc.
        if i == 6:
            fromto = [0, 0, -0.02, 0, 0, 0]
        elif d > 0:
            fromto = [0, 0, -d, 0, 0, 0]
        else:
            nxt, _ = _mdh_child_frame(*cfg.mdh[i + 1])
            fromto = [0, 0, 0, *(0.5 * nxt)]
        body.add_geom(name=f"{PREFIX}link{i + 1}_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      fromto=fromto, size=[cfg.link_radius[i], 0, 0], mass=cfg.link_mass[i],
                      contype=0, conaffinity=0, rgba=[0.85, 0.85, 0.88, 1])
        act = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=float(kp[i]), kv=float(kd[i]))
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-cfg.effort[i], cfg.effort[i]]
        parent = body
    parent.add_site(name=FLANGE_SITE, size=[0.006, 0, 0])
    hl = float(cfg.gripper["housing_length_m"])
    parent.add_geom(name=PREFIX + "gripper", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                    size=[float(cfg.gripper["radius_m"]), 0.5 * hl, 0], pos=[0, 0, 0.5 * hl],
                    mass=float(cfg.gripper["mass_kg"]), contype=0, conaffinity=0,
                    rgba=[0.3, 0.3, 0.3, 1])
    add_tool(parent, tool, cfg, ToolMount.from_config(cfg, tool), wrist=wrist, spec=spec, wrist_rigid=wrist_rigid)
    return spec


@dataclass
class ArmIndex:
    """Addresses of the arm inside a compiled model that may hold more (a task scene)."""
    qpos: np.ndarray
    qvel: np.ndarray
    actuators: np.ndarray
    joints: np.ndarray
    handle_site: int
    flange_site: int
    tool_body: int
    handle_ref_site: int = -1
    wrist_actuators: np.ndarray | None = None   # the compliant wrist's servos (empty when rigid)
    wrist_qpos: np.ndarray | None = None
    wrist_qvel: np.ndarray | None = None
    wrist_joints: np.ndarray | None = None
    wrist_limit_site: int = -1                   # Wrist.limit_frame's site (-1: the slides' own axes)
    wrist_servo: np.ndarray | None = None        # the slides' servo, computed by run_servo: kp, kv, per-axis limit, magnitude cap
    wrist_preload: bool = False                  # the wrist's joints carry the tool's weight (run_servo)

    @classmethod
    def of(cls, model: mujoco.MjModel, cfg: ArmConfig) -> "ArmIndex":
        wj = np.array([j for j in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + n)
                                   for n in WRIST_JOINTS) if j >= 0], int)
        jid = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, PREFIX + n) for n in cfg.joint_names])
        aid = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, PREFIX + n) for n in cfg.joint_names])
        if np.any(jid < 0) or np.any(aid < 0):
            raise ValueError("model has no RM75-B joints/actuators (was it built by build_arm_spec?)")
        return cls(qpos=model.jnt_qposadr[jid].copy(), qvel=model.jnt_dofadr[jid].copy(),
                   actuators=aid, joints=jid,
                   handle_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HANDLE_SITE),
                   flange_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, FLANGE_SITE),
                   tool_body=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PREFIX + "tool"),
                   handle_ref_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, HANDLE_REF_SITE),
                   wrist_actuators=np.array([a for a in (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                                                                           PREFIX + n) for n in WRIST_JOINTS)
                                             if a >= 0], int),
                   wrist_qpos=model.jnt_qposadr[wj].copy(), wrist_qvel=model.jnt_dofadr[wj].copy(), wrist_joints=wj,
                   wrist_limit_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, WRIST_LIMIT_SITE),
                   wrist_servo=_numeric(model, WRIST_SERVO_NUMERIC),
                   wrist_preload=len(wj) > 0 and _numeric(model, WRIST_PRELOAD_NUMERIC) is not None)


def _numeric(model: mujoco.MjModel, name: str) -> np.ndarray | None:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, name)
    if i < 0:
        return None
    a = int(model.numeric_adr[i])
    return model.numeric_data[a:a + int(model.numeric_size[i])].copy()
