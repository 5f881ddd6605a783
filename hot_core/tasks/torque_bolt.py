"""TorqueBolt: bring the torque marker in front of the bolt head (align), onto it
(engage), then turn the bolt to 120 degrees (turn: >= 110 deg with the final
pose within tolerance). Numbers are in config/tasks/torque_bolt.yaml."""
from __future__ import annotations

import numpy as np

from hot_core.tasks.base import Outcome, Task


class TorqueBolt(Task):
    name = "torque_bolt"
    functions = ("torque",)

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

    def stage_guess(self, s, x, a, b):
        if s != 2 or self.geometry.rotation_mode != "roll":
            return None
        # a roll about the bolt axis, ramped to a little past the target; translations held
        n = b - a
        blk = np.repeat(x[a - 1:a], n, axis=0)
        overshoot = self.thr("guess_overshoot")
        blk[:, 3] = x[a - 1, 3] + np.linspace(1.0 / n, 1.0, n) * (self.target * overshoot)
        return blk

    def _split(self, p: np.ndarray, target: np.ndarray):
        d = p - target
        axial = d @ self.axis
        radial = np.linalg.norm(d - axial[..., None] * self.axis, axis=-1)
        return radial, axial

    def _pose_cost(self, p, target):
        radial, axial = self._split(p, target)
        return (radial / self.wt("radial_scale")) ** 2 + (axial / self.wt("axial_scale")) ** 2

    def _pen(self, tr):
        return np.maximum(self.penetration(tr, "bolt"), self.penetration(tr, "wall"))

    def stage_loss(self, s, tr, action, step0):
        m = self.marker(tr, "torque")
        j = self.knot_index(self.stages[s].k1, step0)
        pen = self._pen(tr)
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

    def _gates(self, tr, step0, s):
        m = self.marker(tr, "torque")
        j = self.knot_index(self.stages[s].k1, step0)
        pen_ok = self._pen(tr)[:, j] <= self.thr("max_penetration")
        if s == 0:
            d = np.linalg.norm(m[:, j] - self.pre, axis=-1)
            return (d <= self.thr("align_distance")) & pen_ok, d
        if s == 1:
            d = np.linalg.norm(m[:, j] - self.centre, axis=-1)
            return (d <= self.thr("engage_distance")) & pen_ok, d
        theta = self.scene_q(tr, "bolt")[:, j]
        d = np.linalg.norm(m[:, j] - self.centre, axis=-1)
        return (theta >= self.turn_ok) & (d <= self.thr("final_pose_error")) & pen_ok, theta

    def _gate(self, tr, step0, s):
        # Task.stage_gate (the optimizer's gate, with its margins) goes through here
        return self._gates(tr, step0, s)

    def outcome(self, tr):
        severe = float(self._pen(tr)[0].max())
        reached, progress, det = 0, 0.0, {"max_penetration_m": severe}
        for s in range(len(self.stages)):
            ok, val = self._gates(tr, 0, s)
            v = float(val[0])
            det[self.stages[s].name] = v
            if s == 2:
                j = self.knot_index(self.stages[s].k1, 0)
                det["final_pose_error_m"] = float(np.linalg.norm(self.marker(tr, "torque")[0, j] - self.centre))
                det["final_penetration_m"] = float(self._pen(tr)[0, j])
            if ok[0]:
                reached += 1
                continue
            if s == 0:
                progress = 1 - v / self.thr("align_progress_scale")
            elif s == 1:
                progress = 1 - v / self.thr("engage_progress_scale")
            else:
                progress = v / self.turn_ok
            break
        feasible = severe <= self.thr("severe_penetration")
        success = reached == len(self.stages) and feasible
        if not feasible:
            reached = min(reached, len(self.stages) - 1)
        return Outcome(reached, float(np.clip(progress, 0, 1)) if reached < len(self.stages) else 1.0, success,
                       feasible, "" if feasible else f"severe overlap: tool {severe * 1000:.1f} mm inside the bolt", det)
