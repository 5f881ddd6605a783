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
from ruckig import InputParameter, Result, Ruckig, Trajectory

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

    @property
    def duration(self) -> float:
        return float(self.times[-1])

    @property
    def time_stretch(self) -> float:
        return self.duration / self.nominal_duration if self.nominal_duration > 0 else 1.0

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities and accelerations at times t (held at the ends)."""
        t = np.clip(np.asarray(t, float), 0.0, self.duration)
        seg = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, len(self.segments) - 1)
        out = np.empty((3, len(t), self.q.shape[1]))
        for k, (s, tk) in enumerate(zip(seg, t)):
            p, v, a = self.segments[s].at_time(float(tk - self.times[s]))
            out[0, k], out[1, k], out[2, k] = p, v, a
        return out[0], out[1], out[2]

    def as_dict(self) -> dict:
        return {"t": self.times.tolist(), "positions": self.q.tolist(), "velocities": self.qd.tolist(),
                "accelerations": self.qdd.tolist(), "duration_s": self.duration,
                "nominal_duration_s": self.nominal_duration}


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


def _ratios(q: np.ndarray, dt: np.ndarray, lim: Limits):
    t = np.concatenate([[0.0], np.cumsum(dt)])
    S = CubicSpline(t, q, bc_type="clamped")
    vel, acc, jerk = _segment_peaks(S, dt)
    return np.max(np.stack([vel / lim.v, np.sqrt(acc / lim.a), np.cbrt(jerk / lim.j)]), axis=(0, 2)), S


def uniform_scale(q: np.ndarray, dt: np.ndarray, lim: Limits) -> float:
    """The time scale s that puts the spline of the path at timing s * dt exactly on its tightest limit."""
    ratio, _ = _ratios(q, dt, lim)
    # the clamped ends of the spline (at rest, but with a jump in acceleration)
    # are left to the local stretch that follows; they would set s for the whole path
    inner = ratio[2:-2] if len(ratio) > 6 else ratio
    return float(max(inner.max(), 1e-3))


def spline_timing(q: np.ndarray, dt: np.ndarray, lim: Limits, iterations: int = 12):
    """Stretch segment durations until a C2 cubic spline through the path,
    at rest at both ends, is inside the speed, acceleration and jerk limits.

    A uniform stretch by s divides speed by s, acceleration by s^2 and jerk
    by s^3; stretching segment by segment (spread to neighbours so the
    spline stays smooth) keeps the design's timing wherever it is feasible.
    Returns (durations, spline)."""
    dt = np.asarray(dt, float).copy()
    for _ in range(iterations):
        ratio, S = _ratios(q, dt, lim)
        if np.all(ratio <= 1.0):
            break
        stretch = np.maximum(1.0, ratio * 1.02)
        if len(stretch) > 2:
            padded = np.pad(stretch, 1, mode="edge")
            stretch = np.maximum(stretch, np.maximum(padded[:-2], padded[2:]) ** 0.5)
        dt *= stretch
    return dt, S


def parameterize(q: np.ndarray, t_nominal: np.ndarray | None, cfg: ArmConfig, follow_timing: bool | None = None,
                 min_durations: np.ndarray | None = None) -> TimedPlan:
    """Time a joint path (M, 7) with ruckig under the planning limits.

    With `follow_timing` (default from config), no segment is faster than the
    input's own timing: the design's motion is kept where the arm can do it,
    and slowed only where its limits demand. Without it, the input's timing
    is scaled uniformly (faster or slower) until its tightest instant meets a
    limit: the fastest run of the design's own time profile, not a
    time-optimal path parameterization. Pass-through states come from a cubic spline
    timed within the limits (spline_timing), so each ruckig segment is a
    small correction of a feasible motion, not a detour.
    min_durations (M-1,): lower bounds per segment from outside the joint
    space (the handle's TCP speed limit).
    Raises LimitViolationError if following the design would make the arm
    more than `max_time_stretch` slower than the design overall.
    """
    tc = cfg.timing
    follow = bool(tc["follow_input_timing"]) if follow_timing is None else bool(follow_timing)
    lim = Limits.planning(cfg)
    n, dof = q.shape
    if t_nominal is not None:
        dt0 = np.diff(t_nominal)
    else:
        # no timing given: pace the path by joint distance at the speed limit
        dt0 = np.maximum(np.max(np.abs(np.diff(q, axis=0)) / lim.v, axis=1), 1e-3)
    if not follow or t_nominal is None:
        # the fastest *uniform* scaling of that timing: speed scales with 1/s,
        # acceleration 1/s^2, jerk 1/s^3, so the tightest segment sets s exactly
        dt0 = dt0 * uniform_scale(q, dt0, lim)
    if min_durations is not None:
        dt0 = np.maximum(dt0, min_durations)
    dt, S = spline_timing(q, dt0, lim)
    t_knots = np.concatenate([[0.0], np.cumsum(dt)])
    v = np.clip(S(t_knots, 1), -0.98 * lim.v, 0.98 * lim.v)
    a = np.clip(S(t_knots, 2), -0.98 * lim.a, 0.98 * lim.a)
    v[0] = v[-1] = 0.0
    a[0] = a[-1] = 0.0
    otg = Ruckig(dof)
    inp = InputParameter(dof)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = lim.v.tolist(), lim.a.tolist(), lim.j.tolist()
    inp.max_position, inp.min_position = lim.q_max.tolist(), lim.q_min.tolist()
    segments = []
    times = np.zeros(n)
    fallbacks = 0
    state = (q[0], v[0], a[0])
    for i in range(n - 1):
        inp.current_position, inp.current_velocity, inp.current_acceleration = (x.tolist() for x in state)
        # never shorter than the feasible spline's segment: that keeps the
        # design's timing (or the time-optimal estimate) and consistent states
        inp.minimum_duration = float(dt[i])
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
        segments.append(traj)
        times[i + 1] = times[i] + traj.duration
        state = (q[i + 1], v[i + 1], a[i + 1])
    nominal_duration = float(t_nominal[-1] - t_nominal[0]) if t_nominal is not None else float(times[-1])
    plan = TimedPlan(times, q.copy(), v, a, segments, nominal_duration, fallbacks)
    max_stretch = float(tc["max_time_stretch"])
    if follow and t_nominal is not None and plan.time_stretch > max_stretch:
        raise LimitViolationError(f"the arm needs {plan.duration:.2f} s for a {nominal_duration:.2f} s design "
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
