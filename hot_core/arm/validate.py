"""Checks on an input handle trajectory before anything is planned."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hot_core.arm.config import ArmConfig
from hot_core.arm.errors import InvalidTrajectoryError, LimitViolationError
from hot_core.rotations import make_continuous

KEYS = ("t", "position", "quaternion")


@dataclass
class HandleTrajectory:
    """A validated handle trajectory in the task world: times start at 0,
    quaternions are unit and sign-continuous."""
    t: np.ndarray          # (N,) s
    position: np.ndarray   # (N, 3) m
    quaternion: np.ndarray  # (N, 4) w, x, y, z
    t0: float = 0.0        # the input's own first time stamp

    def as_dict(self) -> dict:
        return {"t": (self.t + self.t0).tolist(), "position": self.position.tolist(),
                "quaternion": self.quaternion.tolist()}


def _array(traj: dict, key: str, width: int | None, n_max: int) -> np.ndarray:
    if key not in traj:
        raise InvalidTrajectoryError(f"trajectory has no {key!r} (needs keys {', '.join(KEYS)})")
    raw = traj[key]
    try:
        n = len(raw)
    except TypeError:
        raise InvalidTrajectoryError(f"trajectory {key!r} is not a list") from None
    if n == 0:
        raise InvalidTrajectoryError(f"trajectory {key!r} is empty (0 points); a trajectory needs at least 2")
    if n > n_max:
        raise InvalidTrajectoryError(f"trajectory has {n} points; at most {n_max} are accepted",
                                     points=n, max_points=n_max)
    try:
        a = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTrajectoryError(f"trajectory {key!r} is not numeric or is ragged") from None
    want = (n,) if width is None else (n, width)
    if a.shape != want:
        raise InvalidTrajectoryError(f"trajectory {key!r} has shape {a.shape}, expected {want}")
    bad = ~np.isfinite(a)
    if bad.any():
        idx = int(np.argwhere(bad)[0][0])
        raise InvalidTrajectoryError(f"trajectory {key!r} has a NaN or infinite value at point {idx}", index=idx)
    return a


def validate_trajectory(traj, cfg: ArmConfig) -> HandleTrajectory:
    """Raise InvalidTrajectoryError (or LimitViolationError for a handle more
    than max_time_stretch times faster than the arm's published TCP speed)
    unless `traj` is a usable trajectory."""
    v = cfg.validation
    if not isinstance(traj, dict):
        raise InvalidTrajectoryError(f"trajectory must be a mapping with keys {', '.join(KEYS)}, "
                                     f"got {type(traj).__name__}")
    n_max = int(v["max_points"])
    t = _array(traj, "t", None, n_max)
    p = _array(traj, "position", 3, n_max)
    q = _array(traj, "quaternion", 4, n_max)
    n = len(t)
    if not (len(p) == len(q) == n):
        raise InvalidTrajectoryError(f"trajectory lengths differ: t {n}, position {len(p)}, quaternion {len(q)}")
    if n < 2:
        raise InvalidTrajectoryError(f"trajectory needs at least 2 points, has {n}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise InvalidTrajectoryError(f"times must increase strictly: t[{i + 1}] = {t[i + 1]:.6g} s "
                                     f"after t[{i}] = {t[i]:.6g} s", index=i + 1)
    if np.any(dt < float(v["min_dt_s"])):
        i = int(np.argmax(dt < float(v["min_dt_s"])))
        raise InvalidTrajectoryError(f"time step {dt[i]:.3g} s at point {i + 1} is below "
                                     f"{float(v['min_dt_s']):.3g} s", index=i + 1)
    span = float(t[-1] - t[0])
    if span > float(v["max_duration_s"]):
        raise InvalidTrajectoryError(f"trajectory lasts {span:.1f} s; at most {float(v['max_duration_s']):.0f} s "
                                     "are accepted", duration_s=span)
    pmax = float(v["max_abs_position_m"])
    if np.any(np.abs(p) > pmax):
        i = int(np.argmax(np.any(np.abs(p) > pmax, axis=1)))
        raise InvalidTrajectoryError(f"position at point {i} is more than {pmax} m from the world origin", index=i)
    norms = np.linalg.norm(q, axis=1)
    lo, hi = (float(x) for x in v["quaternion_norm_range"])
    if np.any((norms < lo) | (norms > hi)):
        i = int(np.argmax((norms < lo) | (norms > hi)))
        raise InvalidTrajectoryError(f"quaternion at point {i} has norm {norms[i]:.3g}, not a rotation", index=i)
    q = make_continuous(q / norms[:, None])
    speed = np.linalg.norm(np.diff(p, axis=0), axis=1) / dt
    # Faster than the arm's TCP speed is slowed down by the timing; only a
    # design that would need more than the allowed time stretch is refused.
    vmax = float(cfg.kinematics["tcp_speed_max_m_s"])
    stretch = float(cfg.timing["max_time_stretch"])
    if np.any(speed > vmax * stretch):
        i = int(np.argmax(speed > vmax * stretch))
        raise LimitViolationError(f"handle moves at {speed[i]:.2f} m/s between points {i} and {i + 1}: more than "
                                  f"{stretch:g}x the RM75-B's TCP speed limit of {vmax} m/s", index=i,
                                  speed_m_s=float(speed[i]))
    return HandleTrajectory(t=t - t[0], position=p, quaternion=q, t0=float(t[0]))
