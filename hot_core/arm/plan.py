"""Handle trajectory -> timed joint plan: validation, base placement, IK, ruckig."""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from hot_core.arm.clearance import Clearance, SceneHook
from hot_core.arm.config import ArmConfig, load_arm_config
from hot_core.arm.errors import CollisionError, LimitViolationError, UnreachableError
from hot_core.arm.ik import IKResult, PathIK
from hot_core.arm.model import ArmIndex, ToolMount, Wrist, build_arm_spec
from hot_core.arm.placement import BasePlacement, base_candidates
from hot_core.rotations import quat_angle, quat_to_mat, slerp
from hot_core.arm.timing import LimitCheck, Limits, TimedPlan, check_limits, parameterize
from hot_core.arm.validate import HandleTrajectory, validate_trajectory
from hot_core.geometry import ToolGeometry


@dataclass
class ArmPlan:
    """Everything execution needs, and what was decided on the way."""
    cfg: ArmConfig = field(repr=False)
    trajectory: HandleTrajectory = field(repr=False)
    tool: ToolGeometry | None = field(repr=False)
    mount: ToolMount
    base: BasePlacement
    path_t: np.ndarray            # (M,) nominal times of the IK path points (input points, decimated or densified)
    path_position: np.ndarray     # (M, 3)
    path_quaternion: np.ndarray   # (M, 4)
    ik: IKResult = field(repr=False)
    timed: TimedPlan = field(repr=False)
    point_times: np.ndarray       # (N,) planned time at which each *input* point is due
    limit_check: LimitCheck
    plan_seconds: float
    model: mujoco.MjModel = field(repr=False)   # arm and tool only, base placed: IK and feed-forward
    plan_breakdown: dict = field(default_factory=dict)   # seconds per planning stage
    plan_cpu_seconds: float = 0.0                        # CPU time of this process while planning
    wrist: Wrist | None = None                           # the compliant wrist execution holds the tool with
    clearance: dict = field(default_factory=dict)        # arm-scene / arm-tool clearance of the timed plan
    placements_tried: list = field(default_factory=list)  # why each base placement before the chosen one was not taken
    scene_hook: SceneHook | None = field(default=None, repr=False)

    @property
    def duration(self) -> float:
        return self.timed.duration


def _decimate(t: np.ndarray, h: float, p: np.ndarray | None = None, q: np.ndarray | None = None,
              gap_m: float = np.inf, gap_rad: float = np.inf, dev_m: float = np.inf,
              reach_m: float = 0.0) -> np.ndarray:
    """Indices of the points kept as IK path points, first and last included.

    From each kept point the next is the furthest one that is at most h
    seconds later, has moved less than gap_m and turned less than gap_rad,
    and whose skipped points stray at most dev_m from the straight
    interpolation in between (a kink in the design's path). The deviation is
    checked at the handle centre and at a probe reach_m out along the head
    end, so that turning counts too. Each step looks at one window of points
    at once (vectorized), which keeps long inputs cheap.
    """
    n = len(t)
    h = h * (1 + 1e-9)             # time stamps carry rounding
    cos_gap = np.cos(gap_rad / 2)
    probe = None
    if p is not None and np.isfinite(dev_m):
        head = quat_to_mat(q)[:, :, 1] * -reach_m       # the handle's -Y (head) end
        probe = np.concatenate([p, p + head], axis=1)   # (N, 6)
    ends = np.minimum(np.maximum(np.searchsorted(t, t + h, side="right") - 1, np.arange(n) + 1), n - 1)
    below = {}                     # window size -> mask of (skipped point, end) pairs that count
    keep = [0]
    j = 0
    while j < n - 1:
        a, b = j + 1, int(ends[j]) + 1
        w = b - a
        if p is None:
            j = b - 1
            keep.append(j)
            continue
        ok = (np.sum((p[a:b] - p[j]) ** 2, axis=1) < gap_m ** 2) & (np.abs(q[a:b] @ q[j]) > cos_gap)
        if probe is not None and w > 1:
            # rows: skipped point, columns: candidate end (a row counts only before its column)
            tc = t[a:b] - t[j]
            pc = probe[a:b] - probe[j]
            dev = pc[:, None, :] - (tc[:, None] / tc[None, :])[:, :, None] * pc[None, :, :]
            worst = (dev * dev).reshape(w, w, 2, 3).sum(-1).max(-1)
            if w not in below:
                below[w] = np.tri(w, w, -1, dtype=bool).T
            ok &= ~np.any(below[w] & (worst > dev_m ** 2), axis=0)
        bad = np.flatnonzero(~ok)
        # the furthest end with every earlier end acceptable too; at least one step
        j = a + (w if not bad.size else max(int(bad[0]), 1)) - 1
        keep.append(j)
    return np.asarray(keep)


def _densify(t, p, q, step_m: float, step_rad: float):
    """Insert interpolated poses (linear position, slerp orientation) where
    consecutive points are far apart, so joint-space interpolation between
    path points stays close to the Cartesian path."""
    dp = np.linalg.norm(np.diff(p, axis=0), axis=1)
    da = quat_angle(q[1:], q[:-1])
    n_sub = np.maximum(np.ceil(dp / step_m), np.ceil(da / step_rad)).astype(int)
    if np.all(n_sub <= 1):
        return t, p, q
    T, P, Q = [t[:1]], [p[:1]], [q[:1]]
    for i, k in enumerate(n_sub):
        k = max(int(k), 1)
        u = np.arange(1, k + 1) / k
        T.append(t[i] + u * (t[i + 1] - t[i]))
        P.append(p[i] + u[:, None] * (p[i + 1] - p[i]))
        Q.append(np.array([slerp(q[i], q[i + 1], x) for x in u]))
    return np.concatenate(T), np.concatenate(P), np.concatenate(Q)


def plan_trajectory(trajectory, tool_geometry: ToolGeometry | None = None, *, base_pose=None,
                    base_z: float | None = None, cfg: ArmConfig | None = None,
                    follow_timing: bool | None = None, wrist="config", scene_hook: SceneHook | None = None,
                    ground: str | None = None) -> ArmPlan:
    """Validate a handle trajectory {"t", "position", "quaternion"} in the task
    world and plan it for the RM75-B holding `tool_geometry`.

    base_pose: None for automatic placement, or (position (3,), yaw rad).
    base_z: with automatic placement, the height of the surface the arm
    stands on (e.g. the task scene's ground); None: free (config default).
    follow_timing: keep the design's timing where feasible (default, config);
    False: the fastest uniform time scaling within the limits.
    wrist: the compliant Wrist execution will hold the tool with ("config":
    config/arm.yaml compliant_wrist; None: rigid).
    scene_hook(spec): adds the scene the arm works in (task world frame) for
    the clearance checks; ground: the name of its ground geom, which the
    arm's base stands on.
    Raises a TrajectoryRefused subclass (InvalidTrajectoryError,
    UnreachableError, LimitViolationError, CollisionError) instead of
    returning a plan the arm could not follow within its limits or that runs
    the arm into the scene or the tool: every check passes before a plan is
    returned, and nothing may be commanded without one.
    """
    cfg = cfg or load_arm_config()
    if isinstance(wrist, str) and wrist == "config":
        wrist = Wrist.from_config(cfg)
    clock = _Stopwatch()
    traj = validate_trajectory(trajectory, cfg)
    mount = ToolMount.from_config(cfg, tool_geometry)
    bases = base_candidates(traj.position, traj.quaternion, mount, cfg, base_pose, base_z)
    tc = cfg.timing
    keep = _decimate(traj.t, float(tc["min_segment_s"]), traj.position, traj.quaternion,
                     float(tc["max_gap_m"]), float(tc["max_gap_rad"]), float(tc["max_deviation_m"]),
                     float(tc["deviation_probe_m"]))
    pt, pp, pq = _densify(traj.t[keep], traj.position[keep], traj.quaternion[keep],
                          float(tc["max_gap_m"]), float(tc["max_gap_rad"]))
    clock.lap("validate_place")
    # Try the placements in turn; one whose path stays clear of limits and
    # singularities (and of the scene) ends the search, else the clearest of
    # those that worked. A placement whose path runs the arm into the scene
    # or the tool is not taken.
    first_error, best, tried = None, None, []
    for base in bases:
        # rigid, carrying the wrist's moving mass: the model feed-forward and the effort check use
        model = build_arm_spec(cfg, tool_geometry, base.pos, base.quat, wrist=wrist, wrist_rigid=True).compile()
        index = ArmIndex.of(model, cfg)
        clock.lap("model")
        solver = PathIK(model, index, cfg)
        ik = solver.solve_path(pp, pq, pt)
        clock.lap("ik")
        try:
            _check_reach(ik, cfg, pt)
        except (UnreachableError, LimitViolationError) as exc:
            first_error = first_error or exc
            tried.append({"base": base.as_dict(), **exc.as_dict()})
            continue
        collide = Clearance(cfg, tool_geometry, base, scene_hook, ground)
        clock.lap("model")
        try:
            collide.check(ik.q, pt, what="path")
        except CollisionError as exc:
            first_error = first_error if isinstance(first_error, CollisionError) else exc
            tried.append({"base": base.as_dict(), **exc.as_dict()})
            clock.lap("clearance")
            continue
        clock.lap("clearance")
        clear = solver.clearance(ik.q)
        if best is None or clear > best[0]:
            best = (clear, base, model, index, ik, collide)
        if clear >= float(cfg.ik["clear_enough"]):
            break
    if best is None:
        raise first_error
    _, base, model, index, ik, collide = best
    # the handle is the tool centre point: keep it under the TCP speed limit
    tcp = float(cfg.kinematics["tcp_speed_max_m_s"]) * float(tc["velocity_fraction"])
    timed = parameterize(ik.q, pt, cfg, follow_timing,
                         min_durations=np.linalg.norm(np.diff(pp, axis=0), axis=1) / tcp)
    # each input point is due when the plan passes its nominal time
    point_times = np.interp(traj.t, pt, timed.times)
    clock.lap("ruckig")
    dt = float(tc["check_dt_s"])
    grid = np.arange(0.0, timed.duration + 0.5 * dt, dt)
    q, qd, qdd = timed.sample(grid)
    lc = check_limits(q, qd, qdd, dt, Limits.published(cfg))
    if lc.violations:
        raise LimitViolationError(f"the timed plan would exceed the arm's limits ({lc.by_kind}); not commanded",
                                  by_kind=lc.by_kind)
    clock.lap("check")
    # the whole timed motion, not only the path points, clear of the scene and the tool
    from hot_core.arm.clearance import settings as safety
    every = max(1, int(round(float(safety(cfg)["check_interval_s"]) / dt)))
    clearance = collide.check(q[::every], grid[::every], what="timed plan")
    clock.lap("clearance")
    plan_seconds = clock.total()
    plan_cpu_seconds = clock.cpu()
    return ArmPlan(cfg, traj, tool_geometry, mount, base, pt, pp, pq, ik, timed, point_times, lc,
                   plan_seconds, model, clock.laps, plan_cpu_seconds, wrist, clearance, tried, scene_hook)


class _Stopwatch:
    def __init__(self):
        self.t0 = self.t = time.perf_counter()
        self.cpu0 = time.process_time()
        self.laps = {}

    def lap(self, name):
        now = time.perf_counter()
        self.laps[name] = self.laps.get(name, 0.0) + now - self.t
        self.t = now

    def total(self):
        return time.perf_counter() - self.t0

    def cpu(self):
        # this process's CPU time: on a shared, loaded machine the wall time
        # also counts the time other processes held the cores
        return time.process_time() - self.cpu0


def _check_reach(ik: IKResult, cfg: ArmConfig, t: np.ndarray) -> None:
    c = cfg.ik
    bad = (ik.position_error > float(c["unreachable_position_m"])) | \
          (ik.orientation_error > float(c["unreachable_orientation_rad"]))
    if bad.any():
        i = int(np.argmax(bad))
        msg = (f"handle pose at t = {t[i]:.3f} s is off by {ik.position_error[i] * 1e3:.2f} mm and "
               f"{np.degrees(ik.orientation_error[i]):.2f} deg after IK")
        stuck = np.flatnonzero(ik.at_limit[i])
        if stuck.size:
            names = ", ".join(cfg.joint_names[j] for j in stuck)
            raise LimitViolationError(f"{msg}: {names} would have to go beyond its limit", index=i,
                                      joints=[cfg.joint_names[j] for j in stuck])
        raise UnreachableError(f"{msg}: out of the arm's reach or dexterity from its base", index=i)
    jump = np.abs(np.diff(ik.q, axis=0)).max(axis=1) if len(ik.q) > 1 else np.zeros(0)
    lim = float(c["max_joint_step_rad"])
    if np.any(jump > lim):
        i = int(np.argmax(jump > lim))
        raise UnreachableError(f"IK jumps {jump[i]:.2f} rad between t = {t[i]:.3f} s and {t[i + 1]:.3f} s "
                               "(a singularity or a flip of the arm's configuration); not continuous",
                               index=i + 1)
