"""ScoopBalls: slide the scoop group under two balls floating in a pool
(approach), sweep so both balls are inside the group's box (sweep), and lift
them clear of the water while they stay inside (lift). Numbers are in
config/tasks/scoop_balls.yaml; the water is hot_core/sim/passive.py."""
from __future__ import annotations

import numpy as np

from hot_core.rotations import quat_rotate, quat_rotate_inv
from hot_core.tasks.base import Check, Rules, flag
from hot_core.tasks.boxes import X, Y, Z, PartialGeometry, TerminalGeometry, clip01, free

BALLS = ("ball3", "ball4")


class ScoopBalls(Rules):
    THRESHOLDS = ("approach_angle_deg", "approach_ball_motion", "approach_distance", "approach_offset",
                  "ball_radius", "capture_scale", "carry_fraction", "lift_height", "lift_pitch_deg",
                  "marker_lift_height", "payload_clearance", "pool_wall_top_z", "support_z",
                  "sweep_offset", "credit_share")
    CREDIT_BODIES = BALLS
    LOSS = ("angle", "carry_angle_deg", "geometry", "interaction", "outcome", "pose_scale",
            "regularization")

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        gi = [g.label for g in self.geometry.groups].index("scoop")
        bodies = [b for b in self.geometry.bodies if b.group == gi]
        self.box_lo = np.min([b.lo for b in bodies], axis=0)
        self.box_hi = np.max([b.hi for b in bodies], axis=0)
        corners = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
        self.corners = self.box_lo + corners * (self.box_hi - self.box_lo)
        s0 = self.sim.state0
        self.p0 = {b: s0[1 + self.b.scene_qpos[b]:4 + self.b.scene_qpos[b]].copy() for b in BALLS}
        cluster = np.mean([self.p0[b] for b in BALLS], axis=0)
        self.approach_xy = cluster[:2] + np.array([self.thr("approach_offset"), 0.0])
        self.sweep_xy = cluster[:2] + np.array([self.thr("sweep_offset"), 0.0])
        self.level = float(self.cfg["water"]["level_z"])
        self.r = self.thr("ball_radius")
        self.support_z = self.thr("support_z")
        self.wall_top = self.thr("pool_wall_top_z")

    def ball(self, tr, name):
        a = self.b.scene_qpos[name]
        return tr.qpos[:, :, a:a + 3]

    def _pose(self, tr):
        q = tr.sensor[:, :, self.b.handle_quat_sensor:self.b.handle_quat_sensor + 4]
        p = tr.sensor[:, :, self.b.handle_pos_sensor:self.b.handle_pos_sensor + 3]
        return q, p

    def _inside(self, tr, name):
        """(B, N) distance from the ball centre to the group's box (0 when inside)."""
        q, p = self._pose(tr)
        local = quat_rotate_inv(q, self.ball(tr, name) - p)
        return np.linalg.norm(np.maximum(self.box_lo - local, 0) + np.maximum(local - self.box_hi, 0), axis=-1)

    def _lowest(self, tr):
        q, p = self._pose(tr)
        z = [quat_rotate(q, np.broadcast_to(c, q.shape[:-1] + (3,)))[..., 2] for c in self.corners]
        return np.min(z, axis=0) + p[..., 2]

    def _angle(self, tr):
        return tr.qpos[:, :, self.b.tool_qpos[3]]


    def stage_target(self, s):
        # the marker keeps its start height (the reference mount already holds the scoop at
        # the floating balls' level); only its xy moves under/behind the balls
        a = self.b.marker_sensor["scoop"]
        z0 = float(self.sim.d.sensordata[a + 2])
        if s == 0:
            return ("scoop", np.array([*self.approach_xy, z0]))
        if s == 1:
            return ("scoop", np.array([*self.sweep_xy, z0]))
        return None

    def stage_loss(self, s, tr, action, step0):
        j = self.knot_index(self.stages[s].k1, step0)
        m = self.marker(tr, "scoop")
        ps = self.wt("pose_scale")
        pen = self.tool_penetration(tr)
        pen_cost = self.penetration_cost(pen)
        reg = self.wt("regularization") * self.smoothness(action) + self.wt("interaction") * self.effort(tr)
        bottoms = np.min([self.ball(tr, b)[..., 2] for b in BALLS], axis=0) - self.r
        below = np.maximum(self._lowest(tr) - bottoms, 0.0) / ps
        ang = self._angle(tr)
        if s == 0:
            d = np.linalg.norm(m[:, j, :2] - self.approach_xy, axis=-1) / ps
            moved = sum(np.linalg.norm(self.ball(tr, b)[:, j, :2] - self.p0[b][:2], axis=-1) for b in BALLS) / self.r
            return (self.wt("geometry") * (d ** 2 + below[:, j] ** 2 + 0.2 * np.mean(below ** 2, axis=1))
                    + self.wt("outcome") * 0.1 * moved ** 2 + self.wt("angle") * (ang[:, j] / 0.2) ** 2 + reg + pen_cost)
        inside = sum(self._inside(tr, b) for b in BALLS) / self.thr("capture_scale")
        if s == 1:
            d = np.linalg.norm(m[:, j, :2] - self.sweep_xy, axis=-1) / ps
            return (self.wt("outcome") * (inside[:, j] ** 2 + 0.2 * np.mean(inside ** 2, axis=1))
                    + self.wt("geometry") * (0.2 * d ** 2 + 0.2 * np.mean(below ** 2, axis=1))
                    + self.wt("angle") * np.mean((ang / 0.26) ** 2, axis=1) + reg + pen_cost)
        goal = self.level + self.thr("lift_height")
        short = sum(np.maximum(goal + 0.003 - self.ball(tr, b)[:, :, 2], 0.0) for b in BALLS) / 0.01
        carry = np.radians(self.wt("carry_angle_deg"))
        tilt = np.maximum(carry - np.abs(ang), 0.0) / carry
        return (self.wt("outcome") * (short[:, j] ** 2 + 0.1 * np.mean(short ** 2, axis=1)
                                      + inside[:, j] ** 2 + np.mean(inside ** 2, axis=1))
                + self.wt("angle") * np.mean(tilt ** 2, axis=1) + reg + pen_cost)

    def _gate(self, tr, step0, s):
        j = self.knot_index(self.stages[s].k1, step0)
        pen = self.pen_check(tr, j)
        m = self.marker(tr, "scoop")
        if s == 0:
            d = np.linalg.norm(m[:, j, :2] - self.approach_xy, axis=-1)
            bottoms = np.min([self.ball(tr, b)[:, j, 2] for b in BALLS], axis=0) - self.r
            under = self._lowest(tr)[:, j] <= bottoms
            moved = np.max([np.linalg.norm(self.ball(tr, b)[:, :j + 1, :2] - self.p0[b][:2], axis=-1).max(axis=1)
                            for b in BALLS], axis=0)
            angle = np.degrees(np.abs(self._angle(tr)[:, j]))
            checks = [Check("scoop marker to the approach point (horizontal)", d, "<=", self.thr("approach_distance"), "m"),
                      flag("the scoop's lowest part below both balls' bottoms", under),
                      Check("most a ball has drifted so far", moved, "<=", self.thr("approach_ball_motion"), "m"),
                      Check("scoop pitch", angle, "<=", self.thr("approach_angle_deg"), "deg"), pen]
            crit = [np.minimum(1.0, self.thr("approach_distance") / np.maximum(d, 1e-9)), under.astype(float),
                    np.minimum(1.0, self.thr("approach_ball_motion") / np.maximum(moved, 1e-9)),
                    (angle <= self.thr("approach_angle_deg")).astype(float)]
            return checks, np.mean(crit, axis=0)
        inside = np.array([self._inside(tr, b)[:, j] <= 0.0 for b in BALLS])
        if s == 1:
            return [Check("share of the balls inside the scoop", inside.mean(axis=0), ">=", 1.0), pen], inside.mean(axis=0)
        goal = self.level + self.thr("lift_height")
        high = np.array([self.ball(tr, b)[:, j, 2] >= goal for b in BALLS])
        k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
        carried = np.min([np.mean(self._inside(tr, b)[:, max(k0, 0):j + 1] <= 0.0, axis=1) for b in BALLS], axis=0)
        # the reference's lift gates: the scoop raised, the payload clear of the pool's walls,
        # and the scoop pitched so the balls rest in it rather than balance on a flat plate
        raised = m[:, j, 2] - self.support_z
        clear = np.min([self.ball(tr, b)[:, j, 2] - self.r - self.wall_top for b in BALLS], axis=0)
        pitch = np.degrees(np.abs(self._angle(tr)[:, j]))
        # the payload rises resting on the scoop group's parts, not on the handle
        group = self.credit(s)
        share = np.min([self.credited_share(tr, self.ball(tr, b)[..., 2], b, group, k0, j) for b in BALLS], axis=0)
        checks = [flag("both balls lifted to the goal height", high.all(axis=0)),
                  flag("both balls inside the scoop", inside.all(axis=0)),
                  Check("least share of the lift the balls rode inside the scoop", carried, ">=", self.thr("carry_fraction")),
                  Check("scoop marker above the pool's floor", raised, ">=", self.thr("marker_lift_height"), "m"),
                  Check("lowest ball bottom above the pool's walls", clear, ">=", self.thr("payload_clearance"), "m"),
                  Check("scoop pitch", pitch, ">=", self.thr("lift_pitch_deg"), "deg"),
                  Check(f"least share of a ball's rise made resting on the {group or 'tool'} group's parts", share,
                        ">=", self.thr("credit_share")), pen]
        frac = np.mean(np.vstack([high, inside, raised >= self.thr("marker_lift_height"),
                                  clear >= self.thr("payload_clearance"), pitch >= self.thr("lift_pitch_deg"),
                                  share >= self.thr("credit_share")]), axis=0)
        return checks, frac

    def final_details(self, tr):
        return {f"{b}_final": [round(float(v), 5) for v in self.ball(tr, b)[0, -1]] for b in BALLS}


# ---- the geometric oracle (`hot bench search --oracle geometric`): milestones read off the
# terminal's boxes; its numbers are the YAML's oracle section (hot_core/search/geometric.py) ----

def scoop_floors(lo, hi, c):
    """Indices of boxes that can be the scoop's floor: thin along y (it slides between a floating
    ball and the pool's floor), the lowest box of the tool, at least one ball wide both ways."""
    t = hi[:, Y] - lo[:, Y]
    d = 2.0 * float(c["ball_radius"])
    lowest = lo[:, Y] <= lo[:, Y].min() + 1e-9
    ok = (t <= float(c["floor_thickness_max"]) + 1e-9) & lowest
    return ok, ok & (hi[:, X] - lo[:, X] >= d - 1e-9) & (hi[:, Z] - lo[:, Z] >= d - 1e-9)

def geometric_outcome(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage). Handle frame: the tool hangs
    head down (world z = y + mount), the sweep runs toward -x, the balls lie side by side along z.
    approach: a floor (scoop_floors); sweep: a floor with a back wall on its +x side, standing
    wall_height proud of it, the two enclosing cavity_width along z and cavity_depth along x;
    lift: side walls on both z edges as well (the cavity [x0, x1] x [y0, ...] x [z0, z1]: floor
    top y0, back wall at x1, side walls' inner faces z0, z1, its front edge x0), its mouth (the
    cavity and everything in front of it, a ball diameter high) free of boxes and of the handle,
    a function leaf on one of the four boxes, pitch mode. Walls may stand wall_gap off the
    floor's edges (a 5 mm ball cannot pass a 2 mm gap)."""
    lo, hi = g.lo, g.hi
    r, gap = float(c["ball_radius"]), float(c["wall_gap"])
    W, D, h = float(c["cavity_width"]), float(c["cavity_depth"]), float(c["wall_height"])
    thin, floors = scoop_floors(lo, hi, c)
    if not floors.any():
        if not thin.any():
            t = float(np.min((hi[:, Y] - lo[:, Y])[lo[:, Y] <= lo[:, Y].min() + 1e-9]))
            return 0, clip01(0.5 * float(c["floor_thickness_max"]) / t)
        w = np.minimum(hi[:, X] - lo[:, X], hi[:, Z] - lo[:, Z])[thin]
        return 0, clip01(0.5 + 0.5 * float(w.max()) / (2 * r))
    n = len(lo)
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(n, bool)
    best2, best3 = 0.0, 0.0
    for f in np.flatnonzero(floors):
        y0 = hi[f, Y]
        rises = (lo[:, Y] <= y0 + gap + 1e-9) & (hi[:, Y] >= y0 + h - 1e-9)   # wall-like near this floor
        rises[f] = False
        for b in np.flatnonzero(rises):          # back wall: its -x face closes the cavity at x1
            x1 = lo[b, X]
            if hi[f, X] < x1 - gap - 1e-9:
                continue
            width = min(hi[b, Z], hi[f, Z] + gap) - max(lo[b, Z], lo[f, Z] - gap)
            depth = x1 - lo[f, X]
            if width < W - 1e-9 or depth < D - 1e-9:
                best2 = max(best2, 0.5 * clip01(width / W) + 0.5 * clip01(depth / D))
                continue
            best2 = 1.0
            for sm in np.flatnonzero(rises):     # side walls: the cavity's z edges
                for sp in np.flatnonzero(rises):
                    if len({f, b, sm, sp}) < 4:
                        continue
                    z0, z1 = hi[sm, Z], lo[sp, Z]
                    x0 = max(lo[f, X], lo[sm, X], lo[sp, X])
                    ok = [z1 - z0 >= W - 1e-9, x1 - x0 >= D - 1e-9,
                          lo[f, Z] <= z0 + gap + 1e-9, hi[f, Z] >= z1 - gap - 1e-9,
                          lo[b, Z] <= z0 + gap + 1e-9, hi[b, Z] >= z1 - gap - 1e-9,
                          hi[sm, X] >= x1 - gap - 1e-9, hi[sp, X] >= x1 - gap - 1e-9]
                    if not all(ok):
                        best3 = max(best3, 0.25 + 0.25 * sum(ok) / len(ok))
                        continue
                    mouth = free(lo, hi, np.array([-np.inf, y0, z0]), np.array([x1, y0 + 2 * r, z1]), c)
                    if mouth and leaf[[f, b, sm, sp]].any():
                        return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
                    best3 = max(best3, 0.75)
    if best2 < 1.0:
        return 1, min(best2, 0.999)
    return 2, min(best3, 0.999)

def geometric_viable(p: PartialGeometry, c: dict) -> bool:
    """Can this state still become a scoop_balls success? Its four roles (floor F, back wall B,
    side walls Sm, Sp) need four distinct boxes, and the grammar allows four heads: every box
    must take a role. Each box's role needs the extents the success conditions imply, and boxes
    in roles must stand as they imply towards each other (the floor lowest, every wall rising
    from its top, the back wall at least cavity_depth behind the floor's and walls' fronts, the
    side walls cavity_width apart)."""
    lo, hi = p.lo, p.hi
    n = len(lo)
    if n > 4:
        return False
    gap, W, D, h = float(c["wall_gap"]), float(c["cavity_width"]), float(c["cavity_depth"]), float(c["wall_height"])
    d, tmax, e = 2.0 * float(c["ball_radius"]), float(c["floor_thickness_max"]), 1e-9
    ext = hi - lo
    capF = (ext[:, Y] <= tmax + e) & (ext[:, X] >= max(D - gap, d) - e) & (ext[:, Z] >= max(W - 2 * gap, d) - e)
    rise = ext[:, Y] >= h - gap - e
    capB = rise & (ext[:, Z] >= W - 2 * gap - e)
    capS = rise & (ext[:, X] >= D - gap - e)
    cap = {"F": capF, "B": capB, "Sm": capS, "Sp": capS}
    import itertools
    for roles in itertools.permutations(("F", "B", "Sm", "Sp"), n):
        if not all(cap[r][i] for i, r in enumerate(roles)):
            continue
        at = {r: i for i, r in enumerate(roles)}
        ok = True
        f = at.get("F")
        if f is not None:
            for i in range(n):
                if i != f and not (lo[i, Y] >= lo[f, Y] - e and lo[i, Y] <= hi[f, Y] + gap + e
                                   and hi[i, Y] >= hi[f, Y] + h - e):
                    ok = False
        b = at.get("B")
        if ok and f is not None and b is not None:
            ok = hi[f, X] >= lo[b, X] - gap - e and lo[b, X] - lo[f, X] >= D - e
        if ok and b is not None:
            for s in ("Sm", "Sp"):
                i = at.get(s)
                if i is not None and not (lo[i, X] <= lo[b, X] - D + e and hi[i, X] >= lo[b, X] - gap - e):
                    ok = False
        if ok and "Sm" in at and "Sp" in at:
            ok = lo[at["Sp"], Z] - hi[at["Sm"], Z] >= W - e
        if ok:
            return True
    return False
