"""ScoopBalls: slide the scoop group under two balls floating in a pool
(approach), sweep so both balls are inside the group's box (sweep), and lift
them clear of the water while they stay inside (lift). Numbers are in
config/tasks/scoop_balls.yaml; the water is hot_core/sim/water.py."""
from __future__ import annotations

import numpy as np

from hot_core.rotations import quat_rotate, quat_rotate_inv
from hot_core.tasks.base import Task

BALLS = ("ball3", "ball4")


class ScoopBalls(Task):
    name = "scoop_balls"
    functions = ("scoop",)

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
        pen_ok = self.pen_ok(tr, j)
        m = self.marker(tr, "scoop")
        if s == 0:
            d = np.linalg.norm(m[:, j, :2] - self.approach_xy, axis=-1)
            bottoms = np.min([self.ball(tr, b)[:, j, 2] for b in BALLS], axis=0) - self.r
            under = self._lowest(tr)[:, j] <= bottoms
            moved = np.max([np.linalg.norm(self.ball(tr, b)[:, :j + 1, :2] - self.p0[b][:2], axis=-1).max(axis=1)
                            for b in BALLS], axis=0)
            ang_ok = np.abs(self._angle(tr)[:, j]) <= np.radians(self.thr("approach_angle_deg"))
            ok = (d <= self.thr("approach_distance")) & under & (moved <= self.thr("approach_ball_motion")) & ang_ok
            crit = [np.minimum(1.0, self.thr("approach_distance") / np.maximum(d, 1e-9)), under.astype(float),
                    np.minimum(1.0, self.thr("approach_ball_motion") / np.maximum(moved, 1e-9)), ang_ok.astype(float)]
            return ok & pen_ok, np.mean(crit, axis=0)
        inside = np.array([self._inside(tr, b)[:, j] <= 0.0 for b in BALLS])
        if s == 1:
            return inside.all(axis=0) & pen_ok, inside.mean(axis=0)
        goal = self.level + self.thr("lift_height")
        high = np.array([self.ball(tr, b)[:, j, 2] >= goal for b in BALLS])
        k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
        carried = np.min([np.mean(self._inside(tr, b)[:, max(k0, 0):j + 1] <= 0.0, axis=1) for b in BALLS], axis=0)
        # the reference's lift gates: the scoop raised, the payload clear of the pool's walls,
        # and the scoop pitched so the balls rest in it rather than balance on a flat plate
        raised = m[:, j, 2] >= self.support_z + self.thr("marker_lift_height")
        clear = np.array([self.ball(tr, b)[:, j, 2] - self.r >= self.wall_top + self.thr("payload_clearance")
                          for b in BALLS]).all(axis=0)
        pitched = np.abs(self._angle(tr)[:, j]) >= np.radians(self.thr("lift_pitch_deg"))
        ok = (high.all(axis=0) & inside.all(axis=0) & (carried >= self.thr("carry_fraction"))
              & raised & clear & pitched)
        frac = np.mean(np.vstack([high, inside, raised, clear, pitched]), axis=0)
        return ok & pen_ok, frac

    def final_details(self, tr):
        return {f"{b}_final": [round(float(v), 5) for v in self.ball(tr, b)[0, -1]] for b in BALLS}
