"""Time parameterization of a joint path with ruckig, one segment at a time.

The community ruckig computes state-to-state motions offline; its
intermediate waypoints call a cloud service, so they are never used here.
Instead every path point gets a pass-through velocity and acceleration from
finite differences over a feasible timing, and each segment is one ruckig
state-to-state motion into the next point's state. Each segment's jerk,
acceleration and velocity stay inside the limits because ruckig guarantees
it per segment, and consecutive segments share their boundary state.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import CubicSpline
from ruckig import ControlInterface, InputParameter, Result, Ruckig, Trajectory

from hot_core.arm.config import ArmConfig
from hot_core.arm.errors import LimitViolationError

_OK = (Result.Working, Result.Finished)


@dataclass
class Limits:
    q_min: np.ndarray
    q_max: np.ndarray
    v: np.ndarray
    a: np.ndarray
    j: np.ndarray

    @classmethod
    def planning(cls, cfg: ArmConfig) -> "Limits":
        t = cfg.timing
        return cls(cfg.q_min.copy(), cfg.q_max.copy(), cfg.v_max * float(t["velocity_fraction"]),
                   cfg.a_max * float(t["acceleration_fraction"]), cfg.j_max * float(t["jerk_fraction"]))

    @classmethod
    def published(cls, cfg: ArmConfig) -> "Limits":
        return cls(cfg.q_min.copy(), cfg.q_max.copy(), cfg.v_max.copy(), cfg.a_max.copy(), cfg.j_max.copy())


@dataclass
class TimedPlan:
    """A timed joint trajectory: ruckig segments between path points."""
    times: np.ndarray        # (M,) s, arrival time at each path point
    q: np.ndarray            # (M, 7) rad
    qd: np.ndarray           # (M, 7) rad/s
    qdd: np.ndarray          # (M, 7) rad/s^2
    segments: list = field(repr=False, default_factory=list)
    nominal_duration: float = 0.0
    fallbacks: int = 0       # segments that needed a gentler pass-through state
    spline_pieces: int = 0   # segments taken from the feasible spline instead of a longer ruckig profile
    stop: object = field(repr=False, default=None)   # ruckig's braking to rest past the last point, or None

    @property
    def path_duration(self) -> float:
        """Until the path's last point (the design's end)."""
        return float(self.times[-1])

    @property
    def stop_duration(self) -> float:
        return float(self.stop.duration) if self.stop is not None else 0.0

    @property
    def duration(self) -> float:
        """Until the arm is at rest: the path, then the braking past its end."""
        return self.path_duration + self.stop_duration

    @property
    def time_stretch(self) -> float:
        """How much slower than the design the arm passes its path (the braking after it is not counted)."""
        return self.path_duration / self.nominal_duration if self.nominal_duration > 0 else 1.0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times t (held at the ends)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        seg = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.segments) - 1)
        out = np.empty((3, len(t), self.q.shape[1]))
        end = self.path_duration
        for k, (s, tk) in enumerate(zip(seg, t)):
            if self.stop is not None and tk > end:
                p, v, a = self.stop.at_time(float(tk - end))
            else:
                p, v, a = self.segments[s].at_time(float(tk - self.times[s]))
            out[0, k], out[1, k], out[2, k] = p, v, a
        return out[0], out[1], out[2]

    def waypoints(self, stop_step_s: float = 0.02):
        """(t, q, qd, qdd): the path points at their times, then the braking past the end
        sampled every stop_step_s up to rest (what a plan message lists)."""
        if self.stop is None:
            return self.times, self.q, self.qd, self.qdd
        ts = np.append(np.arange(stop_step_s, self.stop_duration, stop_step_s), self.stop_duration)
        q, qd, qdd = self.sample(self.path_duration + ts)
        return (np.concatenate([self.times, self.path_duration + ts]), np.vstack([self.q, q]),
                np.vstack([self.qd, qd]), np.vstack([self.qdd, qdd]))

    def as_dict(self) -> dict:
        return {"t": self.times.tolist(), "positions": self.q.tolist(), "velocities": self.qd.tolist(),
                "accelerations": self.qdd.tolist(), "duration_s": self.duration,
                "path_duration_s": self.path_duration, "stop_duration_s": self.stop_duration,
                "nominal_duration_s": self.nominal_duration}


class SplinePiece:
    """One piece of the feasible cubic spline, sampled like a ruckig Trajectory
    (at_time -> position, velocity, acceleration; duration)."""

    def __init__(self, spline: CubicSpline, t0: float, duration: float):
        self.spline, self.t0, self.duration = spline, float(t0), float(duration)

    def at_time(self, t: float):
        x = self.t0 + min(max(float(t), 0.0), self.duration)
        return self.spline(x), self.spline(x, 1), self.spline(x, 2)


def _segment_peaks(S, h: np.ndarray) -> np.ndarray:
    """Per segment and joint: the largest |velocity|, |acceleration| and
    |jerk| of a cubic spline (exact: velocity is quadratic, acceleration
    linear, jerk constant on each piece). Returns (3, M-1, dof)."""
    c3, c2, c1 = S.c[0], S.c[1], S.c[2]
    hh = h[:, None]
    v0, v1 = np.abs(c1), np.abs(3 * c3 * hh ** 2 + 2 * c2 * hh + c1)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = np.where(c3 != 0, -c2 / (3 * c3), -1.0)
    inside = (xs > 0) & (xs < hh)
    vx = np.where(inside, np.abs(3 * c3 * xs ** 2 + 2 * c2 * xs + c1), 0.0)
    vel = np.maximum(np.maximum(v0, v1), vx)
    acc = np.maximum(np.abs(2 * c2), np.abs(6 * c3 * hh + 2 * c2))
    jerk = np.abs(6 * c3)
    return np.stack([vel, acc, jerk])


def _end_conditions(dof: int, free_end: bool):
    """The spline starts at rest; it ends at rest, or (free_end) passes its last point
    with the speed and acceleration the path has there (not-a-knot: nothing imposed),
    and the arm brakes past it."""
    zero = np.zeros(dof)
    return ((1, zero), "not-a-knot" if free_end else (1, zero))


def _ratios(q: np.ndarray, dt: np.ndarray, lim: Limits, free_end: bool = False):
    t = np.concatenate([[0.0], np.cumsum(dt)])
    S = CubicSpline(t, q, bc_type=_end_conditions(q.shape[1], free_end))
    vel, acc, jerk = _segment_peaks(S, dt)
    return np.max(np.stack([vel / lim.v, np.sqrt(acc / lim.a), np.cbrt(jerk / lim.j)]), axis=(0, 2)), S


def uniform_scale(q: np.ndarray, dt: np.ndarray, lim: Limits, free_end: bool = False) -> float:
    """The time scale s that puts the spline of the path at timing s * dt exactly on its tightest limit."""
    ratio, _ = _ratios(q, dt, lim, free_end)
    # the clamped ends of the spline (at rest, but with a jump in acceleration)
    # are left to the local stretch that follows; they would set s for the whole path
    inner = ratio[2:-2] if len(ratio) > 6 else ratio
    return float(max(inner.max(), 1e-3))


def spline_timing(q: np.ndarray, dt: np.ndarray, lim: Limits, iterations: int = 12, free_end: bool = False):
    """Stretch segment durations until a C2 cubic spline through the path,
    at rest at the start and at rest or free at the end (see _end_conditions),
    is inside the speed, acceleration and jerk limits.

    A uniform stretch by s divides speed by s, acceleration by s^2 and jerk
    by s^3; stretching segment by segment (spread to neighbours so the
    spline stays smooth) keeps the design's timing wherever it is feasible.
    Returns (durations, spline of those durations, whether it is within the limits)."""
    dt0 = np.asarray(dt, float)
    dt = dt0.copy()
    ratio, S = _ratios(q, dt, lim, free_end)
    worst = float(ratio.max())
    for _ in range(iterations):
        if np.all(ratio <= 1.0):
            break
        stretch = np.maximum(1.0, ratio * 1.02)
        if len(stretch) > 2:
            padded = np.pad(stretch, 1, mode="edge")
            stretch = np.maximum(stretch, np.maximum(padded[:-2], padded[2:]) ** 0.5)
        dt *= stretch
        ratio, S = _ratios(q, dt, lim, free_end)
    if worst > 1.0:
        # A local stretch makes accelerations of its own (a moving joint slowed in one
        # segment and not the next), and these can grow it far beyond what the path needs:
        # the bolt task's turn, at most 1.2x over a limit at its own timing, came out 3-5x slower.
        # The whole path slowed by its worst ratio is exactly within the limits; take it
        # where it is the shorter one.
        uniform = dt0 * worst * 1.001
        if not np.all(ratio <= 1.0) or uniform.sum() < dt.sum():
            u_ratio, u_S = _ratios(q, uniform, lim, free_end)
            if np.all(u_ratio <= 1.0):
                dt, ratio, S = uniform, u_ratio, u_S
    return dt, S, bool(np.all(ratio <= 1.0))


def parameterize(q: np.ndarray, t_nominal: np.ndarray | None, cfg: ArmConfig, follow_timing: bool | None = None,
                 min_durations: np.ndarray | None = None, stop_past_end: bool | None = None) -> TimedPlan:
    """See _parameterize; a plan whose braking past the end would run a joint over its
    position limit stops on the path's last point instead."""
    try:
        return _parameterize(q, t_nominal, cfg, follow_timing, min_durations, stop_past_end)
    except _StopPastLimit:
        return _parameterize(q, t_nominal, cfg, follow_timing, min_durations, False)


class _StopPastLimit(Exception):
    pass


def _parameterize(q: np.ndarray, t_nominal: np.ndarray | None, cfg: ArmConfig, follow_timing: bool | None = None,
                  min_durations: np.ndarray | None = None, stop_past_end: bool | None = None) -> TimedPlan:
    """Time a joint path (M, 7) with ruckig under the planning limits.

    With `follow_timing` (default from config), no segment is faster than the
    input's own timing: the design's motion is kept where the arm can do it,
    and slowed only where its limits demand. Without it, the input's timing
    is scaled uniformly (faster or slower) until its tightest instant meets a
    limit: the fastest run of the design's own time profile, not a
    time-optimal path parameterization. Pass-through states come from a cubic spline
    timed within the limits (spline_timing); each segment is ruckig's motion into the
    next state, or the spline's own piece where ruckig's would be longer.
    min_durations (M-1,): lower bounds per segment from outside the joint
    space (the handle's TCP speed limit).
    stop_past_end (default from config, timing.stop_past_end): the path's last point is
    passed at the path's own speed and the arm brakes after it (ruckig, to rest), as the
    design's motion, cut by its horizon, would go on; otherwise the arm stops on it.
    Raises LimitViolationError if following the design would make the arm
    more than `max_time_stretch` slower than the design overall.
    """
    tc = cfg.timing
    follow = bool(tc["follow_input_timing"]) if follow_timing is None else bool(follow_timing)
    free_end = bool(tc["stop_past_end"]) if stop_past_end is None else bool(stop_past_end)
    lim = Limits.planning(cfg)
    n, dof = q.shape
    if t_nominal is not None:
        dt0 = np.diff(t_nominal)
    else:
        # no timing given: pace the path by joint distance at the speed limit
        dt0 = np.maximum(np.max(np.abs(np.diff(q, axis=0)) / lim.v, axis=1), 1e-3)
        free_end = False
    if not follow or t_nominal is None:
        # the fastest *uniform* scaling of that timing: speed scales with 1/s,
        # acceleration 1/s^2, jerk 1/s^3, so the tightest segment sets s exactly
        dt0 = dt0 * uniform_scale(q, dt0, lim, free_end)
    if min_durations is not None:
        dt0 = np.maximum(dt0, min_durations)
    # the spline is timed within a hair of the limits, so its states need no clipping and
    # each of its pieces is itself a motion within them
    margin = float(tc["spline_limit_fraction"])
    dt, S, feasible = spline_timing(q, dt0, Limits(lim.q_min, lim.q_max, margin * lim.v, margin * lim.a,
                                                   margin * lim.j), free_end=free_end)
    t_knots = np.concatenate([[0.0], np.cumsum(dt)])
    v, a = S(t_knots, 1), S(t_knots, 2)
    if not feasible:
        v, a = np.clip(v, -0.98 * lim.v, 0.98 * lim.v), np.clip(a, -0.98 * lim.a, 0.98 * lim.a)
    # the spline starts at rest but with an acceleration: the first segment is ruckig's
    # alone, from rest (and so is the last, to rest, unless the arm brakes past the end)
    v[0] = a[0] = 0.0
    if not free_end:
        v[-1] = a[-1] = 0.0
    slack = float(tc["segment_slack"])
    otg = Ruckig(dof)
    inp = InputParameter(dof)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = lim.v.tolist(), lim.a.tolist(), lim.j.tolist()
    inp.max_position, inp.min_position = lim.q_max.tolist(), lim.q_min.tolist()
    segments = []
    times = np.zeros(n)
    fallbacks, fallbacks_at, spline_pieces = 0, -1, 0
    state = (q[0], v[0], a[0])
    last_exact = n - 1 if free_end else n - 2
    for i in range(n - 1):
        inp.current_position, inp.current_velocity, inp.current_acceleration = (x.tolist() for x in state)
        # never shorter than the feasible spline's segment: that keeps the
        # design's timing (or the time-optimal estimate) and consistent states
        inp.minimum_duration = float(dt[i])
        if feasible and 0 < i < last_exact and fallbacks_at != i:
            # Ruckig's time-synchronized profiles cannot take every duration into a moving
            # target state (blocked intervals): where its segment would be longer than the
            # spline's own piece, which already meets every limit, the piece is the segment.
            inp.target_position, inp.target_velocity, inp.target_acceleration = (q[i + 1].tolist(), v[i + 1].tolist(),
                                                                                 a[i + 1].tolist())
            traj = Trajectory(dof)
            res = otg.calculate(inp, traj)
            if res not in _OK or traj.duration > dt[i] * (1.0 + slack):
                traj = SplinePiece(S, t_knots[i], dt[i])
                spline_pieces += 1
            segments.append(traj)
            times[i + 1] = times[i] + traj.duration
            state = (q[i + 1], v[i + 1], a[i + 1])
            continue
        # ever gentler pass-through states; stopping at the point always works
        tries = ((v[i + 1], a[i + 1]), (v[i + 1], 0 * a[i + 1]), (0.5 * v[i + 1], 0 * a[i + 1]),
                 (0 * v[i + 1], 0 * a[i + 1]))
        for k, (vt, at) in enumerate(tries):
            inp.target_position, inp.target_velocity, inp.target_acceleration = q[i + 1].tolist(), vt.tolist(), at.tolist()
            traj = Trajectory(dof)
            res = otg.calculate(inp, traj)
            if res in _OK:
                break
        else:
            raise LimitViolationError(f"no motion within the joint limits reaches path point {i + 1} "
                                      f"(ruckig: {res})", index=i + 1)
        if k:
            fallbacks += 1
            v[i + 1], a[i + 1] = vt, at
            # the next segment starts off the spline's state: ruckig takes it too
            fallbacks_at = i + 1
        segments.append(traj)
        times[i + 1] = times[i] + traj.duration
        state = (q[i + 1], v[i + 1], a[i + 1])
    stop = None
    if np.any(np.abs(v[-1]) > 1e-9) or np.any(np.abs(a[-1]) > 1e-9):
        # braking to rest past the last point: ruckig's velocity interface, time-optimal
        inp.control_interface = ControlInterface.Velocity
        inp.current_position, inp.current_velocity, inp.current_acceleration = (x.tolist() for x in state)
        inp.target_velocity, inp.target_acceleration = [0.0] * dof, [0.0] * dof
        inp.minimum_duration = None
        stop = Trajectory(dof)
        res = otg.calculate(inp, stop)
        lo = np.array([e.min for e in stop.position_extrema]) if res in _OK else None
        hi = np.array([e.max for e in stop.position_extrema]) if res in _OK else None
        if res not in _OK or np.any(lo < lim.q_min) or np.any(hi > lim.q_max):
            raise _StopPastLimit
    nominal_duration = float(t_nominal[-1] - t_nominal[0]) if t_nominal is not None else float(times[-1])
    plan = TimedPlan(times, q.copy(), v, a, segments, nominal_duration, fallbacks, spline_pieces, stop)
    max_stretch = float(tc["max_time_stretch"])
    if follow and t_nominal is not None and plan.time_stretch > max_stretch:
        raise LimitViolationError(f"the arm needs {plan.path_duration:.2f} s for a {nominal_duration:.2f} s design "
                                  f"({plan.time_stretch:.1f}x, more than the {max_stretch}x allowed): the "
                                  "motion is beyond its speed, acceleration or jerk limits",
                                  time_stretch=plan.time_stretch)
    return plan


@dataclass
class LimitCheck:
    violations: int
    by_kind: dict
    position_margin: np.ndarray   # (7,) rad, smallest distance to a position limit
    velocity_margin: np.ndarray   # (7,) fraction of the limit left at the fastest instant
    acceleration_margin: np.ndarray
    jerk_margin: np.ndarray

    def as_dict(self) -> dict:
        return {"violations": self.violations, "by_kind": self.by_kind,
                "position_margin_rad": self.position_margin.tolist(),
                "velocity_margin": self.velocity_margin.tolist(),
                "acceleration_margin": self.acceleration_margin.tolist(),
                "jerk_margin": self.jerk_margin.tolist()}


def check_limits(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray | None, dt: float, lim: Limits,
                 tol: float = 1e-6) -> LimitCheck:
    """Count samples beyond the (published) limits; margins per joint.
    Jerk comes from differences of the sampled accelerations."""
    pos_margin = np.minimum(q - lim.q_min, lim.q_max - q).min(axis=0)
    vm = 1.0 - np.abs(qd).max(axis=0) / lim.v
    kinds = {"position": int(np.sum(np.any((q < lim.q_min - tol) | (q > lim.q_max + tol), axis=1))),
             "velocity": int(np.sum(np.any(np.abs(qd) > lim.v * (1 + tol), axis=1)))}
    if qdd is not None:
        am = 1.0 - np.abs(qdd).max(axis=0) / lim.a
        kinds["acceleration"] = int(np.sum(np.any(np.abs(qdd) > lim.a * (1 + tol), axis=1)))
        jerk = np.abs(np.diff(qdd, axis=0)) / dt if len(qdd) > 1 else np.zeros((1, q.shape[1]))
        jm = 1.0 - jerk.max(axis=0) / lim.j
        kinds["jerk"] = int(np.sum(np.any(jerk > lim.j * (1 + tol) + 1e-9, axis=1)))
    else:
        am = jm = np.full(q.shape[1], np.nan)
    # A margin inside the tolerance the violations are counted with is rounding noise, not a
    # violation (a jerk margin of -6.8e-14 read as one): it is reported as 0.
    vm, am, jm = (np.where(np.abs(m) < tol, 0.0, m) for m in (vm, am, jm))
    return LimitCheck(sum(kinds.values()), kinds, pos_margin, vm, am, jm)
