"""The drive's motion envelope: what a task lets its designed motion do, so that
the RM75-B (hot_core.arm) can follow it at the design's own timing.

A task that declares one in its YAML (action.envelope) has its requested knots
turned into set-points in three causal steps, each depending only on what came
before it in time (so a stage's rollouts from the saved state at its start stay
exact, see hot_core.optimize.stage1):

1. limit_knots: each knot moves from the previous one at a slope of at most
   `speed`, and the slope changes from one knot interval to the next by at
   most ds = min(accel * tau, jerk * tau^2), easing off early enough not to
   overshoot the requested knot (a second-order rate limiter on the knots);
2. the knots are linearly interpolated (hot_core.sim.rollout);
3. smooth: two causal moving averages of width tau (smoothing_s) each. A
   slope change ds spread over tau is an acceleration of at most ds / tau
   (with tau no longer than a knot interval h, neighbouring knots' spreads do
   not add up), and spread again a jerk of at most ds / tau^2 -- or twice that
   where 2 tau > h, since then the second spreads of neighbouring knots
   overlap; ds is chosen for that. The set-point lags the knot path by tau.

Bounds are per DOF (x, y, z in metres, rot in radians): a box, not a ball, in
the slides' space. An envelope of `speed` alone is a rate limiter on the knots
(step 1 without the slope-change bound, no smoothing): it caps the speed the
design asks for and leaves acceleration to the drive's servo. Without an envelope the set-point is the plain linear
interpolation of the knots (the ideal drive of the paper's tasks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hot_core.errors import ConfigError

KEYS = ("speed", "accel", "jerk")


@dataclass(frozen=True)
class DriveEnvelope:
    speed: np.ndarray                   # (4,) m/s for x, y, z; rad/s for rot
    accel: np.ndarray | None = None     # (4,) m/s^2, rad/s^2 (None: speed only)
    jerk: np.ndarray | None = None      # (4,) m/s^3, rad/s^3
    smoothing_s: float = 0.0            # tau (0: no smoothing)

    @classmethod
    def from_config(cls, action: dict, path, knot_interval_s: float, dt: float) -> "DriveEnvelope | None":
        """The envelope of a task's action section, or None if it has none.
        A malformed entry raises ConfigError naming the key."""
        env = action.get("envelope")
        if env is None:
            return None
        if not isinstance(env, dict):
            raise ConfigError(path, "action.envelope", "must be a mapping with speed, accel, jerk and smoothing_s")
        vals = {}
        # speed alone, or speed with acceleration, jerk and the smoothing they need
        keys = KEYS if any(k in env for k in ("accel", "jerk", "smoothing_s")) else KEYS[:1]
        unknown = sorted(set(env) - set(KEYS) - {"smoothing_s"})
        if unknown:
            raise ConfigError(path, f"action.envelope.{unknown[0]}", "unknown key (speed, accel, jerk, smoothing_s)")
        for key in keys:
            v = env.get(key)
            if not (isinstance(v, (list, tuple)) and len(v) == 4
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool) and x > 0 for x in v)):
                raise ConfigError(path, f"action.envelope.{key}",
                                  f"must be 4 positive numbers (x, y, z, rot), got {v!r}")
            vals[key] = np.asarray(v, dtype=float)
        if len(keys) == 1:
            return cls(**vals)
        tau = env.get("smoothing_s")
        if not isinstance(tau, (int, float)) or isinstance(tau, bool) or not dt <= tau <= knot_interval_s + 1e-12:
            raise ConfigError(path, "action.envelope.smoothing_s",
                              f"must be a time between the timestep ({dt:g} s) and the knot interval "
                              f"({knot_interval_s:g} s), got {tau!r}")
        return cls(smoothing_s=float(tau), **vals)

    def as_dict(self) -> dict:
        """The envelope as written in a task's YAML (stored with every action it shaped)."""
        out = {"speed": self.speed.tolist()}
        if self.accel is not None:
            out.update(accel=self.accel.tolist(), jerk=self.jerk.tolist(), smoothing_s=self.smoothing_s)
        return out

    def slope_change(self, h_min: float) -> np.ndarray:
        """(4,) the largest change of the knot path's slope from one interval to the
        next, for knot intervals of at least h_min seconds."""
        if self.accel is None:
            return np.full(4, np.inf)
        tau = self.smoothing_s
        overlap = 2.0 if 2.0 * tau > h_min + 1e-12 else 1.0
        return np.minimum(self.accel * tau, self.jerk * tau * tau / overlap)

    def limit_knots(self, a: np.ndarray, h: np.ndarray) -> np.ndarray:
        """(B, K, 4) requested knot offsets, (K,) knot intervals in seconds -> the knots commanded."""
        ds, v = self.slope_change(float(np.min(h))), self.speed
        out = np.empty_like(a)
        p = np.zeros((a.shape[0], 4))
        s = np.zeros_like(p)
        for k in range(a.shape[1]):
            e = a[:, k] - p
            want = e / h[k]
            # the largest slope s with h s + s^2 h / (2 ds) <= |e|: after this interval, easing
            # off by ds per interval (at most s^2 h / (2 ds) further) still stops in time
            brake = np.sqrt(ds * ds + 2.0 * ds * np.abs(e) / h[k]) - ds if np.isfinite(ds).all() else np.inf
            want = np.sign(want) * np.minimum(np.abs(want), brake)
            s = np.clip(np.clip(want, s - ds, s + ds), -v, v)
            p = p + s * h[k]
            out[:, k] = p
        return out

    def smooth(self, sp: np.ndarray, rest: np.ndarray, dt: float) -> np.ndarray:
        """Two causal moving averages of width tau over (B, N, 4) set-points that
        start from `rest` (4,) (the set-point before the first step)."""
        if self.smoothing_s <= 0.0:
            return sp
        w = max(1, int(round(self.smoothing_s / dt)))
        x = sp
        for _ in range(2):
            pad = np.concatenate([np.broadcast_to(rest, (x.shape[0], w, 4)), x], axis=1)
            c = np.cumsum(pad, axis=1)
            x = (c[:, w:] - c[:, :-w]) / w
        return x
