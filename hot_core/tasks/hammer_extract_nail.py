"""Hammer&ExtractNail: strike the down-nail's cap with the hammer group
(hammer_contact), drive it down by impact (nail_down), carry the extract group
beside the second nail (transfer), hook under its cap (engage) and pull it out
(extract). Numbers are in config/tasks/hammer_extract_nail.yaml."""
from __future__ import annotations

import numpy as np

from hot_core.rotations import quat_to_mat
from hot_core.tasks.base import Check, Rules, flag
from hot_core.tasks.boxes import X, Y, Z, PartialGeometry, TerminalGeometry, clip01, direction, free, touches_handle


class HammerExtractNail(Rules):
    THRESHOLDS = ("approach_scale", "cap_top_down", "contact_distance", "down_depth", "down_target",
                  "engage_distance", "engage_point", "engage_progress_scale", "guess_extra_lift",
                  "hook_zone_hi", "hook_zone_lo", "pre_engage_offset", "premature_lift", "pried_share",
                  "pry_force", "transfer_distance", "transfer_scale", "up_lift", "up_target", "credit_share", "strike_lift", "strike_press",
                  "strike_period")
    LOSS = ("geometry", "impact", "impact_speed", "interaction", "outcome", "pose_scale", "regularization")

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
        """The hammering stage starts from repeated blows (the strike_* thresholds); the extract
        stage from a straight pull: the engaged claw raised along world +z
        by the lift the milestone needs (plus its margin), from `start` (this task ramps from
        the tool, optimizer.ramp_from: an engage that presses the claw against the shaft leaves
        the set-point millimetres away, and pulling from there drags the slot off the shaft)."""
        R = quat_to_mat(np.asarray(self.cfg["mount"]["root_quat"], dtype=float))
        up_in_root = R.T @ np.array([0.0, 0.0, 1.0])   # the drive's x, y, z are root-frame
        n = b - a
        blk = np.repeat(np.asarray(start, float)[None], n, axis=0)
        if s == 1:
            # blows: every strike_period knots the set-point rises strike_lift above where the
            # tool rests on the cap, then drops strike_press below it (the drive, capped, pushes);
            # the envelope shapes each into what the arm can move
            period = max(2, int(self.thr("strike_period")))
            phase = np.arange(n) % period
            rise = np.where(phase < period // 2, self.thr("strike_lift"), -self.thr("strike_press"))
            blk[:, :3] += rise[:, None] * up_in_root[None]
            return np.clip(blk, -self.sim.bounds, self.sim.bounds)
        if s != len(self.stages) - 1:
            return None
        lift = self.thr("up_target") + self.thr("guess_extra_lift")
        blk[:, :3] += np.linspace(1.0 / n, 1.0, n)[:, None] * lift * up_in_root[None]
        return np.clip(blk, -self.sim.bounds, self.sim.bounds)

    def stage_target(self, s):
        return {0: ("hammer", self.cap + np.array([0.0, 0.0, 0.004])), 2: ("extract", self.pre),
                3: ("extract", self.engage)}.get(s)


    CAP_PARTS = ("left", "right", "near", "mid", "far")
    CREDIT_BODIES = ("nail_down",)

    def cap_lift(self, tr, part, cap):
        """(B, N) upward force of one tool part on one part of the up-nail's cap (N, >= 0)."""
        return np.maximum(self.touch_force(tr, part, f"nail_up_cap_{cap}")[..., 2], 0.0)

    def pry_grip(self, tr) -> np.ndarray:
        """(B, N) the claw's grip at each step: the smaller of the upward forces on the cap left
        and right of the shaft by the extract group's parts, each side by parts that touch that
        side only (a slot: two prongs; one block across the cap's front lifts both sides and is
        no claw), less whatever else pushes the cap up: any part under its middle column (in
        front of, over or behind the shaft) and any other part of the tool under its sides."""
        claw = set(self.parts("extract"))
        left = right = against = 0.0
        for part in self.parts():
            f = {c: self.cap_lift(tr, part, c) for c in self.CAP_PARTS}
            against = against + f["near"] + f["mid"] + f["far"]
            if part not in claw:
                against = against + f["left"] + f["right"]
                continue
            alone_l = f["right"] <= 0.01
            alone_r = f["left"] <= 0.01
            left = left + np.where(alone_l, f["left"], 0.0)
            right = right + np.where(alone_r, f["right"], 0.0)
        return np.minimum(left, right) - against

    def pried_share(self, tr, k0, j) -> np.ndarray:
        """(B,) the share of the up-nail's rise in steps [k0, j] made while the claw gripped its
        cap on both sides of the shaft at once (pry_grip >= pry_force): a pry by a slot
        straddling the shaft, not a push under one side, a wedge at its rim or a squeeze of the
        shank."""
        up = self.scene_q(tr, "nail_up")[:, max(k0, 0):j + 1]
        grip = self.pry_grip(tr)[:, max(k0, 0):j + 1] >= self.thr("pry_force")
        rise = np.maximum(np.diff(up, axis=1), 0.0)
        # the force sampled at the start of a step is the one that acts during it
        return np.sum(rise * grip[:, 1:], axis=1) / np.maximum(np.sum(rise, axis=1), 1e-9)

    def _strikes(self, tr):
        """(B, N) a part of the hammer group touches the down-nail."""
        hit = np.zeros(tr.sensor.shape[:2], bool)
        for part in self.parts(self.credit(0) or "hammer"):
            hit |= self.touching(tr, part, "nail_down")
        return hit

    def _contact_ok(self, tr):
        """(B, N) the hammer group on the cap with its marker near the cap top."""
        h = self.marker(tr, "hammer")
        near = np.linalg.norm(h - self.cap, axis=-1) <= self.thr("contact_distance")
        return self._strikes(tr) & near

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
        pen = self.pen_check(tr, j)
        down, up = self.scene_q(tr, "nail_down"), self.scene_q(tr, "nail_up")
        e = self.marker(tr, "extract")
        if s == 0:
            d = np.min(np.linalg.norm(self.marker(tr, "hammer")[:, :j + 1] - self.cap, axis=-1), axis=1)
            return ([flag("a hammer-group part on the down-nail's cap, its marker at the cap top",
                          self._contact_ok(tr)[:, :j + 1].any(axis=1)), pen], 1 - d / self.thr("approach_scale"))
        if s == 1:
            k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
            group = self.credit(s)
            share = self.credited_share(tr, down, "nail_down", group, k0, j)
            return ([Check("down-nail depth", down[:, j], ">=", self.thr("down_depth"), "m"),
                     Check(f"share of the descent the {group or 'tool'} group's blows made", share, ">=",
                           self.thr("credit_share")), pen],
                    np.minimum(down[:, j] / self.thr("down_depth"), np.where(share >= self.thr("credit_share"), 1.0, 0.5)))
        held = Check("down-nail depth (it stays down)", down[:, j], ">=", self.thr("down_depth"), "m")
        early = Check("up-nail lifted before the pry", up[:, j], "<=", self.thr("premature_lift"), "m")
        if s == 2:
            d = self._zone_dist(e[:, j], self.offset)
            return ([Check("extract marker to the transfer zone", d, "<=", self.thr("transfer_distance"), "m"),
                     held, early, pen], 1 - d / self.thr("transfer_scale"))
        if s == 3:
            d = self._zone_dist(e[:, j])
            return ([Check("extract marker to the hook zone under the up-nail's cap", d, "<=",
                           self.thr("engage_distance"), "m"), held, early, pen],
                    1 - d / self.thr("engage_progress_scale"))
        k0 = self.knot_index(self.stages[s].k0 - 1, step0) + 1
        share = self.pried_share(tr, k0, j)
        lift = up[:, j] / self.thr("up_target")
        return ([Check("up-nail lift", up[:, j], ">=", self.thr("up_lift"), "m"),
                 Check("share of the rise the extract group's claw pried", share, ">=", self.thr("pried_share")),
                 held, pen], np.where(share >= self.thr("pried_share"), lift, 0.5 * lift))

    def final_details(self, tr):
        k0 = self.knot_index(self.stages[-1].k0 - 1, 0) + 1
        return {"pry_grip_max_n": float(self.pry_grip(tr)[0].max()),
                "pried_share": float(self.pried_share(tr, k0, tr.qpos.shape[1] - 1)[0]),
                "down_final_m": float(self.scene_q(tr, "nail_down")[0, -1]),
                "up_final_m": float(self.scene_q(tr, "nail_up")[0, -1])}


# ---- the geometric oracle (`hot bench search --oracle geometric`): milestones read off the
# terminal's boxes; its numbers are the YAML's oracle section (hot_core/search/geometric.py) ----

def hammer_face(g: TerminalGeometry, c: dict) -> float:
    """Width of the hammer's striking face, 0 when it has none: the hammer group has one leaf (a
    single leaf's marker sits on its face opposite its mount), mounted on a side of the handle
    (x or z: a roll turns the opposite face down; on the end cap it would face along the
    handle; strike_normals: the directions a roll within the task's bound turns down), and
    nothing of the tool within strike_clearance in front of that face."""
    lo, hi = g.lo, g.hi
    leaf = g.leaves[0] if len(g.leaves) else np.zeros(len(lo), bool)
    if leaf.sum() != 1:
        return 0.0
    i = int(np.flatnonzero(leaf)[0])
    mount = touches_handle(lo, hi, i, c)
    if mount is None:
        return 0.0
    a, sign = mount                              # the striking face: opposite the mount, facing `sign`
    if (a, sign) not in [direction(d) for d in c["strike_normals"]]:
        return 0.0                               # no roll within the bound turns it down
    rlo, rhi = lo[i].copy(), hi[i].copy()
    clear = float(c["strike_clearance"])
    rlo[a], rhi[a] = (hi[i, a], hi[i, a] + clear) if sign > 0 else (lo[i, a] - clear, lo[i, a])
    if not free(lo, hi, rlo, rhi, c):
        return 0.0
    t1, t2 = [k for k in range(3) if k != a]
    return float(min(hi[i, t1] - lo[i, t1], hi[i, t2] - lo[i, t2]))

def claw(g: TerminalGeometry, c: dict):
    """The extract group's leaves as a claw: (0 none, 1 a slot (transfer), 2 a claw (engage)),
    progress. transfer: exactly two leaves (the marker, the mean of their centres, is the slot's
    centre) facing each other across a gap gap_min..gap_max along a shank width at least, on an
    axis s. engage, for some shank direction n across the handle (x or z: a roll stands it up)
    and slot direction e (the third axis), s being claw_across (the roll axis: world x, across
    the cap's left and right parts): the prongs' cap-side ends flush within flush_tolerance,
    that side one of cap_sides (a roll within the bound turns it up) and the slot open toward
    the direction cap_sides names for it (world -y there, the transfer's motion), each at most 2 hook_depth thick
    along n (the marker within hook_depth under the cap: the task's hook zone); the shank's axis
    p, just inside the slot's open end (shank_width / 2) and at most hook_reach beyond the
    marker along e (the hook zone), with cap_half of free slot behind it; nothing between the
    prongs nor beyond the open end, and the cap's room over the prongs' ends free."""
    lo, hi = g.lo, g.hi
    leaf = g.leaves[1] if len(g.leaves) > 1 else np.zeros(len(lo), bool)
    idx = np.flatnonzero(leaf)
    if len(idx) != 2:
        return 0, (0.5 if len(idx) > 2 else 0.0)
    a, b = int(idx[0]), int(idx[1])
    shank, gmin, gmax = float(c["shank_width"]), float(c["gap_min"]), float(c["gap_max"])
    flush, cap_half, cap_t = float(c["flush_tolerance"]), float(c["cap_half"]), float(c["cap_thickness"])
    hd, reach = float(c["hook_depth"]), float(c["hook_reach"])
    e_ = 1e-9
    best, stage = 0.0, 0
    across = "xyz".index(c["claw_across"])
    sides = {direction(k): direction(v) for k, v in c["cap_sides"].items()}
    for s in range(3):
        A, B = (a, b) if lo[b, s] >= hi[a, s] else (b, a)
        gap = lo[B, s] - hi[A, s]
        if gap < -e_:
            continue
        if gap < gmin - e_ or gap > gmax + e_:
            best = max(best, clip01(1.0 - min(abs(gap - gmin), abs(gap - gmax)) / gmax))
            continue
        for n in range(3):
            if n == s:
                continue
            e = 3 - s - n
            e0, e1 = max(lo[A, e], lo[B, e]), min(hi[A, e], hi[B, e])
            n0, n1 = max(lo[A, n], lo[B, n]), min(hi[A, n], hi[B, n])
            if e1 - e0 < shank - e_ or n1 - n0 <= e_:
                continue
            stage = 1                                 # a slot: transfer
            if s != across or n == Y:
                best = max(best, 0.25)                # across the wrong axis: no roll brings it round
                continue
            sl, sh = np.zeros(3), np.zeros(3)
            sl[s], sh[s], sl[n], sh[n], sl[e], sh[e] = hi[A, s], lo[B, s], n0, n1, e0, e1
            checks = [max(hi[A, n] - lo[A, n], hi[B, n] - lo[B, n]) <= 2 * hd + e_,
                      free(lo, hi, sl, sh, c)]
            emid = 0.25 * (lo[A, e] + hi[A, e] + lo[B, e] + hi[B, e])
            mid = 0.5 * (hi[A, s] + lo[B, s])
            fits = False
            for cap_side in (1.0, -1.0):
                ends = (hi[A, n], hi[B, n]) if cap_side > 0 else (lo[A, n], lo[B, n])
                if abs(ends[0] - ends[1]) > flush + e_ or (n, cap_side) not in sides:
                    continue
                t = max(ends) if cap_side > 0 else min(ends)
                e_axis, out = sides[(n, cap_side)]    # the open end, toward the transfer's motion
                if e_axis == e:
                    tip = e1 if out > 0 else e0
                    p = out * min(out * (tip - out * shank / 2), out * emid + reach)
                    if out * (p - (e0 if out > 0 else e1)) < cap_half - e_:
                        continue                      # material between the prongs under the cap
                    ol, oh = sl.copy(), sh.copy()
                    ol[e], oh[e] = (tip, p + cap_half) if out > 0 else (p - cap_half, tip)
                    cl, ch = np.zeros(3), np.zeros(3)
                    cl[s], ch[s] = mid - cap_half, mid + cap_half
                    cl[e], ch[e] = p - cap_half, p + cap_half
                    cl[n], ch[n] = (t, t + cap_t) if cap_side > 0 else (t - cap_t, t)
                    if free(lo, hi, ol, oh, c) and free(lo, hi, cl, ch, c):
                        fits = True
            checks.append(fits)
            if all(checks):
                return 2, 1.0
            best = max(best, 0.25 + 0.75 * sum(checks) / (len(checks) + 1))
    return stage, min(best, 0.999)

def geometric_outcome(g: TerminalGeometry, c: dict):
    """(stages passed of 5, progress). hammer_contact: a striking face (hammer_face) at least
    strike_width_min wide; nail_down: it covers the down-nail's cap (cap_width); transfer and
    engage: the extract group's claw (claw); extract: roll mode."""
    w = hammer_face(g, c)
    if w < float(c["strike_width_min"]) - 1e-9:
        return 0, clip01(w / float(c["strike_width_min"]))
    if w < float(c["cap_width"]) - 1e-9:
        return 1, clip01(w / float(c["cap_width"]))
    st, prog = claw(g, c)
    if st < 2:
        return 2 + st, min(prog, 0.999)
    return (5, 1.0) if g.mode == c["mode"] else (4, 0.999)

def geometric_viable(p: PartialGeometry, c: dict) -> bool:
    """Can this state still become a hammer_extract_nail success? A success has one leaf in the
    hammer group (its striking block) and two in the extract group (the prongs). Two leaves of a
    group hang from a group root that is no leaf, so the extract group has three bodies or more,
    the hammer group one or more, and with four heads at most: exactly one hammer body, exactly
    three extract bodies (a root and two prongs) and no body outside the groups. The hammer body
    is mounted on a side of the handle (hammer_face) and its face covers the cap: two extents
    (y and x or z) at least cap_width. A prong is at most 2 hook_depth thick along x or z."""
    lo, hi, grp = p.lo, p.hi, p.group
    if (grp < 0).any() or (grp == 0).sum() > 1 or (grp == 1).sum() > 3:
        return False
    cw, hd, e = float(c["cap_width"]), float(c["hook_depth"]), 1e-9
    ext = hi - lo
    for i in np.flatnonzero(grp == 0):
        mount = touches_handle(lo, hi, i, c)
        if not (ext[i, Y] >= cw - e and max(ext[i, X], ext[i, Z]) >= cw - e) or mount is None \
                or mount not in [direction(d) for d in c["strike_normals"]]:
            return False
    if len(p.roots) > 1:
        root = np.r_[p.roots[1][0], p.roots[1][1]]
        for i in np.flatnonzero(grp == 1):
            if np.allclose(np.r_[lo[i], hi[i]], root):
                continue
            if min(ext[i, X], ext[i, Z]) > 2 * hd + e:
                return False
    return True
