"""Arm-scene and arm-tool clearance of joint motions, measured before anything is commanded.

The arm's links and gripper do not collide in the MuJoCo model (self-collision
and link contacts are not modelled); instead every arm geom is measured
against every colliding geom of the scene (mj_geomDistance), and the arm's
links against the tool it holds. A penetration deeper than
safety.clearance_tolerance_m refuses the plan (CollisionError). Numbers and
the geoms exempted from a check (the ones that hold the tool, the ones that
stand on the ground) are in config/arm.yaml, section safety.
"""
from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np

from hot_core.arm.config import ArmConfig
from hot_core.arm.errors import CollisionError
from hot_core.arm.model import PREFIX, ArmIndex, build_arm_spec

SceneHook = Callable[[mujoco.MjSpec], None]


def settings(cfg: ArmConfig) -> dict:
    s = cfg.raw.get("safety") or {}
    for key in ("check_interval_s", "clearance_tolerance_m", "clearance_distmax_m", "holds_tool", "stands_on_ground"):
        if key not in s:
            from hot_core.errors import ConfigError
            raise ConfigError(cfg.path, f"safety.{key}", "missing")
    return s


def clearance_pairs(model: mujoco.MjModel, cfg: ArmConfig, ground: str | None = None) -> tuple[list, list]:
    """(arm-scene pairs, arm-tool pairs) of geom ids in a model built by build_arm_spec
    (plus a scene whose geoms are not prefixed with the arm's prefix)."""
    s = settings(cfg)
    holds = {PREFIX + n for n in s["holds_tool"]}
    standing = {PREFIX + n for n in s["stands_on_ground"]}
    tool_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PREFIX + "tool")
    arm, tool, scene = [], [], []
    for g in range(model.ngeom):
        name = model.geom(g).name
        if name.startswith(PREFIX):
            (tool if int(model.geom_bodyid[g]) == tool_body else arm).append(g)
        elif model.geom_contype[g] or model.geom_conaffinity[g]:
            scene.append(g)
    gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, ground) if ground else -1
    scene_pairs = [(a, b) for a in arm for b in scene if not (b == gid and model.geom(a).name in standing)]
    tool_pairs = [(a, b) for a in arm for b in tool if model.geom(a).name not in holds]
    return scene_pairs, tool_pairs


class Clearance:
    """Measures joint configurations of the arm (at its placed base, holding its tool)
    against a scene added by scene_hook(spec) (None: free space, arm-tool only)."""

    def __init__(self, cfg: ArmConfig, tool, base, scene_hook: SceneHook | None = None, ground: str | None = None):
        self.cfg = cfg
        s = settings(cfg)
        self.tol = float(s["clearance_tolerance_m"])
        self.dmax = float(s["clearance_distmax_m"])
        spec = build_arm_spec(cfg, tool, base.pos, base.quat)
        if scene_hook is not None:
            scene_hook(spec)
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self.ix = ArmIndex.of(self.model, cfg)
        self.scene_pairs, self.tool_pairs = clearance_pairs(self.model, cfg, ground)

    def _worst(self, pairs):
        m, d, worst, pair = self.model, self.data, np.inf, None
        for a, b in pairs:
            dist = mujoco.mj_geomDistance(m, d, a, b, self.dmax, None)
            if dist < worst:
                worst, pair = dist, (a, b)
        return worst, pair

    def measure(self, q: np.ndarray, times: np.ndarray | None = None) -> dict:
        """Clearance along joint configurations q (N, 7): for arm-scene and arm-tool,
        the smallest distance (m; negative: penetration), the pair and the sample."""
        q = np.atleast_2d(q)
        out = {}
        best = {"scene": [np.inf, None, -1], "tool": [np.inf, None, -1]}
        for k in range(len(q)):
            self.data.qpos[self.ix.qpos] = q[k]
            mujoco.mj_kinematics(self.model, self.data)
            for key, pairs in (("scene", self.scene_pairs), ("tool", self.tool_pairs)):
                w, p = self._worst(pairs)
                if w < best[key][0]:
                    best[key] = [w, p, k]
        for key, (w, p, k) in best.items():
            out[key] = {"min_distance_m": float(min(w, self.dmax)),
                        "pair": [self.model.geom(p[0]).name, self.model.geom(p[1]).name] if p and w < self.dmax else None,
                        "index": int(k), "t": None if times is None or k < 0 else float(times[k]),
                        "pairs_checked": len(self.scene_pairs if key == "scene" else self.tool_pairs)}
        return out

    def check(self, q: np.ndarray, times: np.ndarray | None = None, what: str = "plan") -> dict:
        """measure(), raising CollisionError on a penetration deeper than the tolerance."""
        res = self.measure(q, times)
        for key, label in (("scene", "the scene"), ("tool", "the tool it holds")):
            r = res[key]
            if r["min_distance_m"] < -self.tol:
                when = f" at t = {r['t']:.2f} s" if r["t"] is not None else ""
                raise CollisionError(f"the {what} runs the arm {-r['min_distance_m'] * 1e3:.1f} mm into {label} "
                                     f"({' / '.join(r['pair'])}){when}; not commanded", index=r["index"],
                                     kind=f"arm_{key}", pair=r["pair"], depth_m=-r["min_distance_m"])
        return res
