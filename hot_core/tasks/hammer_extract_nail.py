"""Hammer&ExtractNail: strike the down-nail's cap with the hammer group
(hammer_contact), drive it down by impact (nail_down), carry the extract group
beside the second nail (transfer), hook under its cap (engage) and pull it out
(extract). Numbers are in config/tasks/hammer_extract_nail.yaml."""
from __future__ import annotations

import numpy as np

from hot_core.rotations import quat_to_mat
from hot_core.tasks.base import Task


class HammerExtractNail(Task):
    name = "hammer_extract_nail"
    functions = ("hammer", "extract")

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.cap = np.asarray(self.th["cap_top_down"], dtype=float)
        # the hook zone: where a claw's marker sits when something of it is under the up-nail's
        # cap (beside the shaft axis by up to the cap's half-width, from below the cap to its middle)
        self.zone_lo = np.asarray(self.th["hook_zone_lo"], dtype=float)
        self.zone_hi = np.asarray(self.th["hook_zone_hi"], dtype=float)
        self.offset = np.asarray(self.th["pre_engage_offset"], dtype=float)
        self.engage = np.asarray(self.th["engage_point"], dtype=float)
        self.pre = self.engage + self.offset

    def _zone_dist(self, p, shift=None):
        lo, hi = (self.zone_lo, self.zone_hi) if shift is None else (self.zone_lo + shift, self.zone_hi + shift)
        return np.linalg.norm(np.maximum(lo - p, 0.0) + np.maximum(p - hi, 0.0), axis=-1)

    def stage_guess(self, s, x, a, b, start):
        """The extract stage starts from a straight pull: the engaged claw raised along world +z
        by the lift the milestone needs (plus its margin), from `start` (this task ramps from
        the tool, optimizer.ramp_from: an engage that presses the claw against the shaft leaves
        the set-point millimetres away, and pulling from there drags the slot off the shaft)."""
        if s != len(self.stages) - 1:
            return None
        R = quat_to_mat(np.asarray(self.cfg["mount"]["root_quat"], dtype=float))
        up_in_root = R.T @ np.array([0.0, 0.0, 1.0])   # the drive's x, y, z are root-frame
        n = b - a
        blk = np.repeat(np.asarray(start, float)[None], n, axis=0)
        lift = self.thr("up_target") + self.thr("guess_extra_lift")
        blk[:, :3] += np.linspace(1.0 / n, 1.0, n)[:, None] * lift * up_in_root[None]
        return np.clip(blk, -self.sim.bounds, self.sim.bounds)

    def stage_target(self, s):
        return {0: ("hammer", self.cap + np.array([0.0, 0.0, 0.004])), 2: ("extract", self.pre),
                3: ("extract", self.engage)}.get(s)


    CAP_PARTS = ("left", "right", "near", "mid", "far")

    def cap_lift_force(self, tr, part):
        """(B, N) upward force of the tool on one part of the up-nail's cap (N, >= 0). The contact
        sensor's net force is the one its second object (the tool) receives, in the world frame:
        the force on the cap is its negative (measured: a block pushing a cap up reads -z)."""
        a = self.b.force_sensor[f"nail_up_cap_{part}"]
        found, fz = tr.sensor[:, :, a], tr.sensor[:, :, a + 3]
        return np.where(found > 0, np.maximum(-fz, 0.0), 0.0)

    def pry_grip(self, tr) -> np.ndarray:
        """(B, N) the claw's grip at each step: the smaller of the upward forces on the cap left
        and right of the shaft, less whatever pushes up under the cap's middle column (in front
        of, over or behind the shaft). Positive only for a slot that straddles the shaft."""
        f = {p: self.cap_lift_force(tr, p) for p in self.CAP_PARTS}
        return np.minimum(f["left"], f["right"]) - (f["near"] + f["mid"] + f["far"])

    def pried_share(self, tr, k0, j) -> np.ndarray:
        """(B,) the share of the up-nail's rise in steps [k0, j] made while every quarter of
        its cap was gripped (pry_grip >= pry_force): a pry by a slot straddling the shaft, not a
        push under one side, a wedge at its rim or a squeeze of the shank."""
        up = self.scene_q(tr, "nail_up")[:, max(k0, 0):j + 1]
        grip = self.pry_grip(tr)[:, max(k0, 0):j + 1] >= self.thr("pry_force")
        rise = np.maximum(np.diff(up, axis=1), 0.0)
        # the force sampled at the start of a step is the one that acts during it
        return np.sum(rise * grip[:, 1:], axis=1) / np.maximum(np.sum(rise, axis=1), 1e-9)

    def _touch(self, tr):
        a = self.b.contact_sensor["nail_down"]
        return tr.sensor[:, :, a] > 0

    def _contact_ok(self, tr):
        """(B, N) hammer touching the cap top with its marker near it and shallow penetration."""
        h = self.marker(tr, "hammer")
        near = np.linalg.norm(h - self.cap, axis=-1) <= self.thr("contact_distance")
        return self._touch(tr) & near & (self.penetration(tr, "nail_down") <= self.thr("max_penetration"))

    def stage_loss(self, s, tr, action, step0):
        j = self.knot_index(self.stages[s].k1, step0)
        h, e = self.marker(tr, "hammer"), self.marker(tr, "extract")
        down, up = self.scene_q(tr, "nail_down"), self.scene_q(tr, "nail_up")
        ps = self.wt("pose_scale")
        pen = self.tool_penetration(tr)
        pen_cost = self.penetration_cost(pen)
        reg = self.wt("regularization") * self.smoothness(action)
        eff = self.wt("interaction") * self.effort(tr)
        premature = np.maximum(up[:, j] - self.thr("premature_lift"), 0.0) / 0.01
        if s == 0:
            above = self.cap + np.array([0.0, 0.0, 0.004])
            d = np.linalg.norm(h - above, axis=-1) / ps
            geo = d[:, j] ** 2 + np.min(d, axis=1) ** 2
            return self.wt("geometry") * geo + eff + reg + pen_cost
        if s == 1:
            out = ((self.thr("down_target") - down[:, j]) / 0.01) ** 2
            lat = np.linalg.norm((h - self.cap)[..., :2], axis=-1) / ps
            vz = -np.diff(h[..., 2], axis=1) / self.sim.dt
            close = np.linalg.norm(h[:, 1:] - self.cap, axis=-1) < 0.02
            impact = np.maximum(self.wt("impact_speed") - np.max(np.where(close, vz, 0.0), axis=1), 0.0) / self.wt("impact_speed")
            return (self.wt("outcome") * out + self.wt("geometry") * np.mean(lat ** 2, axis=1)
                    + self.wt("impact") * impact ** 2 + 0.2 * eff + reg + pen_cost)
        keep = (np.maximum(self.thr("down_depth") - down[:, j], 0.0) / 0.01) ** 2
        if s == 2:
            d = (self._zone_dist(e, self.offset) + 0.2 * np.linalg.norm(e - self.pre, axis=-1)) / ps
            geo = d[:, j] ** 2 + 0.5 * np.min(d, axis=1) ** 2
            return self.wt("geometry") * geo + self.wt("outcome") * (keep + premature ** 2) + eff + reg + pen_cost
        if s == 3:
            d = (self._zone_dist(e) + 0.2 * np.linalg.norm(e - self.engage, axis=-1)) / ps
            # slide in along the line from the transfer pose, so the claw closes around the shaft
            u = (self.engage - self.pre) / np.linalg.norm(self.engage - self.pre)
            rel = e - self.engage
            off = np.linalg.norm(rel - (rel @ u)[..., None] * u, axis=-1) / ps
            return (self.wt("geometry") * (d[:, j] ** 2 + np.mean(off ** 2, axis=1))
                    + self.wt("outcome") * (keep + premature ** 2) + eff + reg + pen_cost)
        # only the rise made while the claw grips the cap on both sides of the shaft counts
        # (softly: weighted by the grip over the force it needs), so a one-sided lift earns nothing
        need = self.thr("pry_force")
        rise = np.maximum(np.diff(up[:, :j + 1], axis=1), 0.0)
        held_by = np.clip(self.pry_grip(tr)[:, 1:j + 1] / need, 0.0, 1.0)
        pried = up[:, 0] + np.sum(rise * held_by, axis=1)
        out = ((self.thr("up_target") + 0.002 - pried) / 0.01) ** 2
        grip = np.maximum(need - self.pry_grip(tr).max(axis=1), 0.0) / need
        follow = self._zone_dist(e - np.array([0.0, 0.0, 1.0]) * up[..., None]) / ps
        return (self.wt("outcome") * (out + keep + grip ** 2) + self.wt("geometry") * np.mean(follow ** 2, axis=1)
                + eff + reg + pen_cost)

    def _gate(self, tr, step0, s):
        j = self.knot_index(self.stages[s].k1, step0)
        pen_ok = self.pen_ok(tr, j)
        down, up = self.scene_q(tr, "nail_down"), self.scene_q(tr, "nail_up")
        e = self.marker(tr, "extract")
        if s == 0:
            ok = self._contact_ok(tr)[:, :j + 1].any(axis=1) & pen_ok
            d = np.min(np.linalg.norm(self.marker(tr, "hammer")[:, :j + 1] - self.cap, axis=-1), axis=1)
            return ok, 1 - d / self.thr("approach_scale")
        if s == 1:
            return (down[:, j] >= self.thr("down_depth")) & pen_ok, down[:, j] / self.thr("down_depth")
        held = down[:, j] >= self.thr("down_depth")
        if s == 2:
            d = self._zone_dist(e[:, j], self.offset)
            return ((d <= self.thr("transfer_distance")) & held & pen_ok & (up[:, j] <= self.thr("premature_lift")),
                    1 - d / self.thr("transfer_scale"))
        if s == 3:
            d = self._zone_dist(e[:, j])
            ok = (d <= self.thr("engage_distance")) & held & pen_ok & (up[:, j] <= self.thr("premature_lift"))
            return ok, 1 - d / self.thr("engage_progress_scale")
        k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
        pried = self.pried_share(tr, k0, j) >= self.thr("pried_share")
        lift = up[:, j] / self.thr("up_target")
        return (up[:, j] >= self.thr("up_lift")) & held & pen_ok & pried, np.where(pried, lift, 0.5 * lift)

    def final_details(self, tr):
        k0 = self.knot_index(self.stages[-1].k0 - 1, 0) + 1
        return {"pry_grip_max_n": float(self.pry_grip(tr)[0].max()),
                "pried_share": float(self.pried_share(tr, k0, tr.qpos.shape[1] - 1)[0]),
                "down_final_m": float(self.scene_q(tr, "nail_down")[0, -1]),
                "up_final_m": float(self.scene_q(tr, "nail_up")[0, -1])}
