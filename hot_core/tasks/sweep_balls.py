"""SweepBalls: push two balls along -X into a dustpan (sweep), have both inside
it (contain), and still inside and at rest at the end (hold). Numbers are in
config/tasks/sweep_balls.yaml."""
from __future__ import annotations

import numpy as np

from hot_core.tasks.base import Check, Rules, flag
from hot_core.tasks.boxes import Y, TerminalGeometry, clip01

BALLS = ("ball1", "ball2")


class SweepBalls(Rules):
    THRESHOLDS = ("ball_radius", "depth_max", "depth_min", "lateral_max", "mouth_x", "rest_speed", "top_z",
                  "credit_share")
    CREDIT_BODIES = BALLS
    LOSS = ("depth_scale", "geometry", "interaction", "lateral_slack", "outcome", "regularization",
            "swing")

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.x0 = {b: float(self.sim.state0[1 + self.b.scene_qpos[b]]) for b in BALLS}

    @property
    def x_goal(self):
        # read at every gate: the optimizer's gate margin moves it
        return self.thr("mouth_x") - self.thr("depth_min")

    def ball(self, tr, name):
        a = self.b.scene_qpos[name]
        return tr.qpos[:, :, a:a + 3]

    def ball_vel(self, tr, name):
        a = self.b.scene_qvel[name]
        return tr.qvel[:, :, a:a + 3]

    def _depth(self, p):
        return self.thr("mouth_x") - p[..., 0]

    def _safe(self, p):
        d = self._depth(p)
        return ((d >= self.thr("depth_min")) & (d <= self.thr("depth_max")) & (np.abs(p[..., 1]) <= self.thr("lateral_max"))
                & (p[..., 2] <= self.thr("top_z")))


    def _goal_cost(self, p):
        d = self._depth(p)
        lo, hi = self.thr("depth_min") + 0.002, self.thr("depth_max") - 0.002
        band = (np.maximum(lo - d, 0.0) + np.maximum(d - hi, 0.0)) / self.wt("depth_scale")
        lat = np.maximum(np.abs(p[..., 1]) - self.wt("lateral_slack"), 0.0) / self.wt("lateral_slack")
        return band ** 2 + 0.1 * lat ** 2

    def stage_loss(self, s, tr, action, step0):
        j = self.knot_index(self.stages[s].k1, step0)
        m = self.marker(tr, "sweep")
        r = self.thr("ball_radius")
        ground = float(self.cfg["scene"]["ground_z"])
        out = np.zeros(tr.qpos.shape[0])
        geo = np.zeros_like(out)
        for b in BALLS:
            p = self.ball(tr, b)
            out += self._goal_cost(p[:, j]) + 0.25 * np.mean(self._goal_cost(p), axis=1)
            if s == 0:
                # stay behind the ball (on its +X side) and low, so the push goes along -X
                behind = np.maximum(m[..., 0] - (p[..., 0] + r + 0.01), 0.0) / 0.02
                lat = np.maximum(np.abs(m[..., 1] - p[..., 1]) - 0.01, 0.0) / 0.01
                active = (self._depth(p) < self.thr("depth_min")).astype(float)
                geo += np.mean(active * (behind ** 2 + lat ** 2), axis=1)
            if s == 2:
                out += np.sum(self.ball_vel(tr, b)[:, j] ** 2, axis=-1) / self.thr("rest_speed") ** 2 * 1e-3
        height = np.maximum(m[..., 2] - (ground + r), 0.0) / r
        geo += 0.1 * np.mean(height ** 2, axis=1) if s == 0 else 0.0
        rot = tr.qpos[:, :, self.b.tool_qpos[3]]
        swing = np.mean(np.maximum(np.abs(rot) - np.radians(5), 0.0) ** 2, axis=1) / np.radians(25) ** 2
        pen = self.tool_penetration(tr)
        pen_cost = self.penetration_cost(pen)
        return (self.wt("outcome") * out + self.wt("geometry") * geo + self.wt("swing") * swing + pen_cost
                + self.wt("interaction") * self.effort(tr) + self.wt("regularization") * self.smoothness(action))

    def _gate(self, tr, step0, s):
        j = self.knot_index(self.stages[s].k1, step0)
        pen = self.pen_check(tr, j)
        ps = [self.ball(tr, b)[:, j] for b in BALLS]
        if s == 0:
            ratio = np.mean([np.clip((self.x0[b] - p[:, 0]) / (self.x0[b] - self.x_goal), 0, 1) for b, p in zip(BALLS, ps)], axis=0)
            safe_all = np.all([self._safe(p) for p in ps], axis=0)
            # a ball knocked over the back wall has passed the goal line too: it does not count
            kept = np.all([self._depth(p) <= self.thr("depth_max") + self.thr("ball_radius") for p in ps], axis=0)
            # the balls' travel toward the pan is the sweep group's work, not the handle's
            group = self.credit(s)
            k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
            share = np.min([self.credited_share(tr, -self.ball(tr, b)[..., 0], b, group, k0, j) for b in BALLS], axis=0)
            checks = [flag("both balls over the goal line, or both in the pan", (ratio >= 1.0) | safe_all),
                      flag("no ball knocked past the pan's back wall", kept),
                      Check(f"least share of a ball's travel made by the {group or 'tool'} group's parts", share,
                            ">=", self.thr("credit_share")), pen]
            return checks, ratio * kept * np.where(share >= self.thr("credit_share"), 1.0, 0.5)
        safe = np.mean([self._safe(p) for p in ps], axis=0)
        checks = [Check("share of the balls inside the pan", safe, ">=", 1.0), pen]
        if s == 2:
            speed = np.max([np.linalg.norm(self.ball_vel(tr, b)[:, j], axis=-1) for b in BALLS], axis=0)
            checks.insert(1, Check("fastest ball's speed", speed, "<=", self.thr("rest_speed"), "m/s"))
            safe = safe * np.where(speed <= self.thr("rest_speed"), 1.0, 0.5)
        return checks, safe

    def final_details(self, tr):
        return {f"{b}_final": [round(float(v), 5) for v in self.ball(tr, b)[0, -1]] for b in BALLS}


# ---- the geometric oracle (`hot bench search --oracle geometric`): milestones read off the
# terminal's boxes; its numbers are the YAML's oracle section (hot_core/search/geometric.py) ----

def geometric_outcome(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage)."""
    lo, hi = g.lo, g.hi
    scale, yb = float(c["progress_scale"]), float(c["ball_height_y"])
    if (lo[:, Y] < float(c["ground_y"])).any():
        return 0, 0.0                              # the tool digs into the table
    at_height = (lo[:, Y] <= yb) & (hi[:, Y] >= yb)
    if not at_height.any():
        gap = float(np.min(lo[:, Y] - yb))
        return 0, clip01(1.0 - gap / scale)
    a, b = 0, 2                                    # push along x, the balls side by side along z
    width = np.where(at_height, hi[:, b] - lo[:, b], 0.0)
    if width.max() < float(c["face_width_min"]):
        return 0, clip01(width.max() / float(c["face_width_min"]))
    half = 0.5 * float(c["face_width"])
    covers = at_height & (lo[:, b] <= -half) & (hi[:, b] >= half)
    if not covers.any():
        reach = np.where(at_height, np.minimum(hi[:, b], half) - np.maximum(lo[:, b], -half), 0.0)
        return 1, clip01(float(reach.max()) / (2 * half))
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    lip, tol = float(c["lip_depth"]), float(c["lip_tolerance"])
    best = 0.0
    for f in np.flatnonzero(covers):
        for sign in (-1.0, 1.0):                   # the face pushing toward -x or +x
            face = lo[f, a] if sign < 0 else hi[f, a]
            proud = (face - lo[:, a]) if sign < 0 else (hi[:, a] - face)
            ok = at_height & (proud >= lip)
            lip_p = ok & (lo[:, b] >= half - tol) & (lo[:, b] <= hi[f, b])
            lip_m = ok & (hi[:, b] <= -half + tol) & (hi[:, b] >= lo[f, b])
            if lip_p.any() and lip_m.any() and (leaf[lip_p].any() or leaf[lip_m].any()):
                return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
            best = max(best, 0.5 * float(lip_p.any()) + 0.5 * float(lip_m.any()),
                       clip01(float(proud[at_height].max()) / lip) * 0.5)
    return 2, min(best, 0.999)
