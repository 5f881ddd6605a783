"""TorqueBolt: bring the torque marker in front of the bolt head (align), onto it
(engage), then turn the bolt to 120 degrees (turn: >= 110 deg with the final
pose within tolerance). Numbers are in config/tasks/torque_bolt.yaml."""
from __future__ import annotations

import numpy as np

from hot_core.tasks.base import Check, Rules
from hot_core.tasks.boxes import Y, TerminalGeometry, box_distance, clip01, overlap_len, overlaps


class TorqueBolt(Rules):
    THRESHOLDS = ("align_distance", "align_progress_scale", "engage_distance", "engage_progress_scale",
                  "final_pose_error", "guess_overshoot", "pre_engage_offset", "target_angle_deg",
                  "turn_angle_deg", "credit_share")
    CREDIT_BODIES = ("bolt",)
    LOSS = ("axial_scale", "geometry", "interaction", "outcome", "radial_scale", "regularization", "sync")

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        bolt = self.cfg["scene"]["bodies"][[b["name"] for b in self.cfg["scene"]["bodies"]].index("bolt")]
        self.centre = np.asarray(bolt["pos"], dtype=float)
        self.axis = np.asarray(bolt["joint"]["axis"], dtype=float)
        self.pre = self.centre - self.axis * self.thr("pre_engage_offset")
        self.target = np.radians(self.thr("target_angle_deg"))

    @property
    def turn_ok(self):
        # read at every gate: the optimizer's gate margin raises it
        return np.radians(self.thr("turn_angle_deg"))

    def stage_target(self, s):
        return ("torque", self.pre) if s == 0 else ("torque", self.centre) if s == 1 else None

    def stage_guess(self, s, x, a, b, start):
        if s != 2 or self.geometry.rotation_mode != "roll":
            return None
        # a roll about the bolt axis, ramped to a little past the target; translations held
        n = b - a
        blk = np.repeat(np.asarray(start, float)[None], n, axis=0)
        overshoot = self.thr("guess_overshoot")
        blk[:, 3] = start[3] + np.linspace(1.0 / n, 1.0, n) * (self.target * overshoot)
        return blk

    def _split(self, p: np.ndarray, target: np.ndarray):
        d = p - target
        axial = d @ self.axis
        radial = np.linalg.norm(d - axial[..., None] * self.axis, axis=-1)
        return radial, axial

    def _pose_cost(self, p, target):
        radial, axial = self._split(p, target)
        return (radial / self.wt("radial_scale")) ** 2 + (axial / self.wt("axial_scale")) ** 2


    def stage_loss(self, s, tr, action, step0):
        m = self.marker(tr, "torque")
        j = self.knot_index(self.stages[s].k1, step0)
        pen = self.tool_penetration(tr)
        pen_cost = self.penetration_cost(pen)
        reg = self.wt("regularization") * self.smoothness(action) + self.wt("interaction") * self.effort(tr)
        theta = self.scene_q(tr, "bolt")
        if s == 0:
            geo = self._pose_cost(m[:, j], self.pre)
            return self.wt("geometry") * geo + reg + pen_cost + self.wt("outcome") * theta[:, j] ** 2
        if s == 1:
            geo = self._pose_cost(m[:, j], self.centre)
            # the approach should stay on the axis while closing in, so it slides over the head
            radial, _ = self._split(m, self.centre)
            run = np.mean((radial / self.wt("radial_scale")) ** 2, axis=1)
            return self.wt("geometry") * (geo + 0.2 * run) + reg + pen_cost
        out = ((theta[:, j] - self.target) / self.target) ** 2
        out_run = np.mean(np.minimum(theta - self.target, 0.0) ** 2, axis=1) / self.target ** 2
        # the final gate is a 3-D distance: a terminal term at its own scale, as the prototype needed
        final = np.sum((m[:, j] - self.centre) ** 2, axis=-1) / self.thr("final_pose_error") ** 2
        geo = self._pose_cost(m[:, j], self.centre) + 0.2 * np.mean(self._pose_cost(m, self.centre), axis=1) + final
        loss = self.wt("outcome") * (3 * out + out_run) + self.wt("geometry") * geo + reg + pen_cost
        if self.geometry.rotation_mode == "roll":
            rot = tr.qpos[:, :, self.b.tool_qpos[3]]
            loss = loss + self.wt("sync") * self.wt("outcome") * np.mean((rot - theta) ** 2, axis=1) / self.target ** 2
        return loss

    def _gate(self, tr, step0, s):
        m = self.marker(tr, "torque")
        j = self.knot_index(self.stages[s].k1, step0)
        pen = self.pen_check(tr, j)
        if s == 0:
            d = np.linalg.norm(m[:, j] - self.pre, axis=-1)
            return ([Check("torque marker to the pre-engage point", d, "<=", self.thr("align_distance"), "m"), pen],
                    1 - d / self.thr("align_progress_scale"))
        if s == 1:
            d = np.linalg.norm(m[:, j] - self.centre, axis=-1)
            return ([Check("torque marker to the bolt head's centre", d, "<=", self.thr("engage_distance"), "m"), pen],
                    1 - d / self.thr("engage_progress_scale"))
        turn = self.scene_q(tr, "bolt")
        theta = turn[:, j]
        d = np.linalg.norm(m[:, j] - self.centre, axis=-1)
        k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
        group = self.credit(s)
        share = self.credited_share(tr, turn, "bolt", group, k0, j)
        return ([Check("bolt angle", np.degrees(theta), ">=", np.degrees(self.turn_ok), "deg"),
                 Check("torque marker to the bolt head's centre", d, "<=", self.thr("final_pose_error"), "m"),
                 Check(f"share of the turn made by the {group or 'tool'} group's parts", share, ">=",
                       self.thr("credit_share")), pen],
                np.minimum(theta / self.turn_ok, np.where(share >= self.thr("credit_share"), 1.0, 0.99)))

    def final_details(self, tr):
        j = self.knot_index(self.stages[-1].k1, 0)
        return {"bolt_angle_deg": float(np.degrees(self.scene_q(tr, "bolt")[0, j])),
                "final_pose_error_m": float(np.linalg.norm(self.marker(tr, "torque")[0, j] - self.centre))}


# ---- the geometric oracle (`hot bench search --oracle geometric`): milestones read off the
# terminal's boxes; its numbers are the YAML's oracle section (hot_core/search/geometric.py) ----

def geometric_outcome(g: TerminalGeometry, c: dict):
    """(stages passed of 3, progress in the first unpassed stage)."""
    centre, h = np.asarray(c["bolt_centre"], float), float(c["bolt_half"])
    hlo, hhi = centre - h, centre + h
    lo, hi = g.lo, g.hi
    scale = float(c["progress_scale"])
    if overlaps(lo, hi, hlo, hhi).any() or (lo[:, Y] < float(c["wall_y"])).any():
        return 0, 0.0                              # the tool hits the bolt head or the wall
    dist = float(box_distance(lo, hi, hlo, hhi).min())
    if dist > float(c["align_distance"]):
        return 0, clip01(1.0 - (dist - float(c["align_distance"])) / scale)
    depth = overlap_len(lo[:, Y], hi[:, Y], hlo[Y], hhi[Y])
    clr = float(c["jaw_clearance"])
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    best_face, best_other, both = np.inf, None, False
    for a, b in ((0, 2), (2, 0)):
        cover = (lo[:, b] <= hlo[b]) & (hi[:, b] >= hhi[b]) & (depth >= float(c["jaw_depth"]))
        gap_m = np.where(cover & (hi[:, a] <= hlo[a]), hlo[a] - hi[:, a], np.inf)   # jaw on the - side
        gap_p = np.where(cover & (lo[:, a] >= hhi[a]), lo[:, a] - hhi[a], np.inf)   # jaw on the + side
        jm, jp = gap_m <= clr, gap_p <= clr
        best_face = min(best_face, float(gap_m.min()), float(gap_p.min()))
        if jm.any() and jp.any() and (leaf[jm].any() or leaf[jp].any()):
            both = True
        elif jm.any() or jp.any():
            other = float((gap_p if jm.any() else gap_m).min())
            best_other = other if best_other is None else min(best_other, other)
    if both:
        return (3, 1.0) if g.mode == c["mode"] else (2, 0.999)
    if best_other is not None:                     # engaged on one side
        return 2, (clip01(1.0 - (best_other - clr) / scale) if np.isfinite(best_other) else 0.0)
    return 1, (clip01(1.0 - (best_face - clr) / scale) if np.isfinite(best_face) else 0.0)
