"""The rules every task module provides to the optimizer and the evaluator (`Rules`).

A task's rules are a Rules subclass in its module (hot_core.tasks finds it): the
thresholds and loss terms it reads from the task YAML (THRESHOLDS, LOSS: checked
at load), its milestone gates (`_gate`) and its loss (`stage_loss`). A task owns
an ordered list of stages. Stage s owns knots [k0, k1] of the action
(hot_core.sim.rollout) and ends with a gate: its milestone, checked at the
stage's last knot time. The optimizer calls `stage_loss` and `stage_gate` on
batched rollouts that start at the previous stage's end; the evaluator calls
`outcome` on the full certified rollout.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hot_core.errors import ConfigError
from hot_core.sim.rollout import Simulator, Trace
from hot_core.sim.scene import BuiltModel


@dataclass
class Stage:
    name: str
    k0: int      # first knot owned (1-based; knot 0 is the initial pose)
    k1: int      # last knot owned; the gate is checked at its time


@dataclass
class Outcome:
    milestones: int                 # reached, in order
    progress: float                 # in [0, 1] within the first unmet milestone
    success: bool
    feasible: bool = True
    reason: str = ""
    details: dict = field(default_factory=dict)


@dataclass
class Check:
    """One condition of a milestone: a named quantity (B,) and the limit it must stay on the
    right side of (op "<=" or ">="), in SI units (`unit`: "m" is shown in mm), read at trace
    index `step` (default: the milestone's knot). A yes/no condition is a 0/1 value >= 1."""
    label: str
    value: np.ndarray
    op: str
    limit: float
    unit: str = ""
    step: object = None

    @property
    def ok(self) -> np.ndarray:
        v = np.asarray(self.value, float)
        return v <= self.limit if self.op == "<=" else v >= self.limit

    @property
    def display_unit(self) -> str:
        return {"m": "mm", "m/s": "mm/s"}.get(self.unit, self.unit)

    def show(self, v: float) -> float:
        return round(v * 1000.0, 4) if self.unit in ("m", "m/s") else round(v, 4)


def flag(label: str, value: np.ndarray, step=None) -> Check:
    """A yes/no condition as a Check."""
    return Check(label, np.asarray(value, float), ">=", 1.0, "", step)


class Rules:
    """A task's rules over the rollouts of one tool. `task` is the loaded hot_core.tasks.Task,
    `cfg` its configuration for this model (overrides applied)."""
    # thresholds.<key> and loss.<key> the rules read: checked when the task loads (a subclass
    # lists its own; these, read by the shared penetration verdict, are checked for every task)
    THRESHOLDS: tuple = ("max_penetration", "severe_penetration")
    LOSS: tuple = ("penetration",)

    def __init__(self, task, cfg: dict, built: BuiltModel, sim: Simulator, geometry):
        self.task, self.name = task, task.name
        self.functions = task.functions
        self.cfg, self.b, self.sim, self.geometry = cfg, built, sim, geometry
        self.th = cfg["thresholds"]
        self.w = cfg["loss"]
        # optimizer.gate_margin: threshold -> offset the optimizer's gates add to it (a distance
        # gate made tighter), so the action it stops at keeps a margin for the arm's execution;
        # outcome() judges with the thresholds themselves
        self.gate_margin = dict(cfg.get("optimizer", {}).get("gate_margin") or {})
        for key, v in self.gate_margin.items():
            if key not in self.th:
                raise ConfigError(self.task.path, f"optimizer.gate_margin.{key}", "names no threshold")
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ConfigError(self.task.path, f"optimizer.gate_margin.{key}", f"must be a number, got {v!r}")
        self._margin_on = False
        # optimizer.gate_hold_s: milestone name -> seconds its optimizer gate must already hold
        # before the stage's end (a margin in time: a jaw still sliding onto the bolt head at the
        # knot passes at the ideal drive's timing and fails a few ms of lag later)
        self.gate_hold_s = dict(cfg.get("optimizer", {}).get("gate_hold_s") or {})
        names = [ms.get("name") for ms in cfg["milestones"]]
        for key, v in self.gate_hold_s.items():
            if key not in names:
                raise ConfigError(self.task.path, f"optimizer.gate_hold_s.{key}", "names no milestone")
            if not isinstance(v, (int, float)) or isinstance(v, bool) or v < 0:
                raise ConfigError(self.task.path, f"optimizer.gate_hold_s.{key}",
                                  f"must be a number of seconds >= 0, got {v!r}")
        self._hold_shift = 0
        for f in self.functions:
            if f not in built.marker_sensor:
                raise ValueError(f"tool has no functional group {f!r} (task {self.name} needs {list(self.functions)})")
        self.stages = []
        prev = 0
        for i, ms in enumerate(cfg["milestones"]):
            if "name" not in ms or "end_knot" not in ms:
                raise ConfigError(self.task.path, f"milestones[{i}]", "needs name and end_knot")
            k1 = int(ms["end_knot"])
            if not prev < k1 <= sim.K:
                raise ConfigError(self.task.path, f"milestones[{i}].end_knot", f"must be in ({prev}, {sim.K}]")
            self.stages.append(Stage(ms["name"], prev + 1, k1))
            prev = k1
        self.milestones_total = len(self.stages)

    def thr(self, key: str) -> float:
        if key not in self.th:
            raise ConfigError(self.task.path, f"thresholds.{key}", "missing")
        v = float(self.th[key])
        return v + float(self.gate_margin.get(key, 0.0)) if self._margin_on else v

    def wt(self, key: str) -> float:
        if key not in self.w:
            raise ConfigError(self.task.path, f"loss.{key}", "missing")
        return float(self.w[key])

    # ---- helpers over a Trace ----
    def marker(self, tr: Trace, label: str) -> np.ndarray:
        a = self.b.marker_sensor[label]
        return tr.sensor[:, :, a:a + 3]

    def penetration(self, tr: Trace, body: str) -> np.ndarray:
        """(B, N) deepest tool penetration into a scene body (metres, >= 0)."""
        a = self.b.contact_sensor[body]
        found, dist = tr.sensor[:, :, a], tr.sensor[:, :, a + 1]
        return np.where(found > 0, np.maximum(-dist, 0.0), 0.0)

    def tool_penetration(self, tr: Trace) -> np.ndarray:
        """(B, N) deepest penetration of any part of the tool, handle included, into any
        scene body or static geom (the ground, a board, a wall), at every step; with the arm's
        gripper at the set-points (mount.gripper_housing: setpoint), the gripper's too."""
        pen = np.maximum.reduce([self.penetration(tr, name) for name in self.b.contact_sensor])
        grip = self.gripper_penetration(tr)
        return pen if grip is None else np.maximum(pen, grip)

    def gripper_penetration(self, tr: Trace) -> np.ndarray | None:
        """(B, N) how deep the arm's gripper housing, carried along the drive's set-points, runs
        into the scene (hot_core.sim.scene.GripperProbe), or None where the task does not place
        it there. Computed once per trace. A trace may carry its own (`gripper_pen`: the arm's
        execution, whose gripper the arm's clearance check measures)."""
        probe = self.b.gripper_probe
        if probe is None:
            return None
        pen = tr.gripper_pen
        if pen is None:
            pen = probe.penetration(tr.qpos, tr.followed if tr.followed is not None else tr.ctrl)
            tr.gripper_pen = pen
        return pen

    def pen_check(self, tr: Trace, j: int) -> "Check":
        """The tool stayed within max_penetration at every step of the window up to j."""
        pen = self.tool_penetration(tr)[:, :j + 1]
        return Check("deepest tool penetration into the scene", pen.max(axis=1), "<=", self.thr("max_penetration"),
                     "m", pen.argmax(axis=1))

    def deepest_overlap(self, tr: Trace) -> tuple[float, str, int]:
        """The deepest penetration of the whole rollout (row 0), the scene body it was into and
        the step it happened at."""
        names = list(self.b.contact_sensor)
        pens = [self.penetration(tr, n)[0] for n in names]
        grip = self.gripper_penetration(tr)
        if grip is not None:
            names.append("gripper")
            pens.append(grip[0])
        depth = np.array([p.max() for p in pens])
        i = int(np.argmax(depth))
        step = int(np.argmax(pens[i]))
        if names[i] == "gripper":
            return float(depth[i]), "the scene (the arm's gripper at the drive's set-point)", step
        return float(depth[i]), ("the scene's static geometry" if names[i] == "world" else names[i]), step

    def penetration_verdict(self, tr: Trace) -> tuple[bool, bool, str, dict]:
        """(feasible, within the limit at every step, reason, details) for the whole rollout:
        deeper than severe_penetration anywhere is infeasible; a success needs at most
        max_penetration anywhere, at every step (no holding window: a strike must be slow
        enough, or the contact stiff enough, that the tool never sinks deeper)."""
        depth, where, step = self.deepest_overlap(tr)
        t = float(tr.t[min(step, len(tr.t) - 1)])
        det = {"max_penetration_m": depth, "max_penetration_into": where, "max_penetration_t_s": t}
        if depth > self.thr("severe_penetration"):
            return False, False, f"severe overlap: tool {depth * 1000:.1f} mm into {where} at t = {t:.3f} s", det
        if depth > self.thr("max_penetration"):
            return True, False, (f"penetration: tool {depth * 1000:.2f} mm into {where} at t = {t:.3f} s "
                                 f"(limit {self.thr('max_penetration') * 1000:.1f} mm)"), det
        return True, True, "", det

    def scene_q(self, tr: Trace, joint: str) -> np.ndarray:
        return tr.qpos[:, :, self.b.scene_qpos[joint]]

    # ---- which part of the tool did the work (milestones[].credit) ----
    # A milestone that names a function group credits only motion that group's parts caused:
    # the rules list the scene bodies they credit (CREDIT_BODIES), every tool part (the
    # handle, each head) has a contact sensor against each (hot_core.sim.scene), and a scene
    # body's motion at a step is the work of the last part that touched it (a pushed ball
    # rolls on, a struck nail slides on for a few steps under its dry friction).
    CREDIT_BODIES: tuple = ()

    def parts(self, label: str | None = None) -> list[str]:
        """Tool geoms of a function group (its root's subtree: Body.group), or every part."""
        if label is None:
            return ["handle"] + [f"head_{i}" for i in range(1, len(self.geometry.bodies))]
        k = [g.label for g in self.geometry.groups].index(label)
        return [f"head_{i}" for i, b in enumerate(self.geometry.bodies) if i > 0 and b.group == k]

    def touching(self, tr: Trace, part: str, target: str) -> np.ndarray:
        """(B, N) whether a tool part touches a scene body or geom at each step."""
        return tr.sensor[:, :, self.b.touch_sensor[(part, target)]] > 0

    def touch_force(self, tr: Trace, part: str, target: str) -> np.ndarray:
        """(B, N, 3) the net contact force of a tool part on a scene body or geom (world frame)."""
        a = self.b.touch_sensor[(part, target)]
        found = tr.sensor[:, :, a] > 0
        return np.where(found[..., None], tr.sensor[:, :, a + 1:a + 4], 0.0)

    def credit(self, s: int) -> str | None:
        """The function group milestone s credits (its YAML's milestones[s].credit), or None."""
        return self.cfg["milestones"][s].get("credit")

    def owned(self, tr: Trace, target: str, label: str) -> np.ndarray:
        """(B, N) 1.0 where the last tool part to touch `target` (up to that step) belongs to
        group `label` and no other part touches it then; 0.0 where another part was the last,
        or none yet."""
        mine = set(self.parts(label))
        own = np.zeros(tr.sensor.shape[:2], bool)
        other = np.zeros_like(own)
        for part in self.parts():
            t = self.touching(tr, part, target)
            if part in mine:
                own |= t
            else:
                other |= t
        state = np.where(other, 0, np.where(own, 1, -1))
        n = state.shape[1]
        idx = np.where(state >= 0, np.arange(n)[None, :], 0)
        np.maximum.accumulate(idx, axis=1, out=idx)
        filled = np.take_along_axis(state, idx, axis=1)
        return (filled > 0).astype(float)

    def credited_share(self, tr: Trace, motion: np.ndarray, target: str, label: str | None, k0: int = 0,
                       j: int | None = None) -> np.ndarray:
        """(B,) the share of `motion` ((B, N) a scene quantity that grows as the milestone's work
        is done) over steps k0..j made while `label`'s group owned `target` (owned); 1 where
        nothing moved or no group is credited. The force sampled at the start of a step is
        the one that acts during it (Trace)."""
        if label is None:
            return np.ones(motion.shape[0])
        j = motion.shape[1] - 1 if j is None else j
        k0 = max(k0, 0)
        if j <= k0:
            return np.ones(motion.shape[0])
        rise = np.maximum(np.diff(motion[:, k0:j + 1], axis=1), 0.0)
        own = self.owned(tr, target, label)[:, k0 + 1:j + 1]
        total = rise.sum(axis=1)
        return np.where(total > 1e-12, (rise * own).sum(axis=1) / np.maximum(total, 1e-12), 1.0)

    def effort(self, tr: Trace) -> np.ndarray:
        """(B,) mean squared drive error over the bounds: large when the tool is jammed."""
        q = tr.qpos[:, :, self.b.tool_qpos]
        e = (tr.ctrl - q) / self.sim.bounds
        return np.mean(e ** 2, axis=(1, 2))

    def penetration_cost(self, pen: np.ndarray) -> np.ndarray:
        """(B,) from (B, N) penetration: a running term past half the check limit, and a
        term on the deepest instant that grows before the severe (infeasible) depth."""
        lim, severe = self.thr("max_penetration"), self.thr("severe_penetration")
        run = np.mean(np.maximum(pen - 0.5 * lim, 0.0), axis=1) * self.wt("penetration")
        deep = (np.maximum(pen.max(axis=1) - 0.5 * severe, 0.0) / lim) ** 2
        return run + float(self.w.get("severe", 0.0)) * deep

    def smoothness(self, action: np.ndarray) -> np.ndarray:
        full = np.concatenate([np.zeros((action.shape[0], 1, 4)), action], axis=1)
        return np.mean((np.diff(full, axis=1) / self.sim.bounds) ** 2, axis=(1, 2))

    def local(self, step: int, step0: int) -> int:
        """Index into a trace that starts at step0 of the sample recorded after global step `step`."""
        return step - step0 - 1

    def knot_index(self, k: int, step0: int) -> int:
        i = self.local(int(self.sim.knot_steps[k]), step0)
        # _hold_shift: stage_gate asking whether its gate held that many steps before the knot
        # (-1, a stage's starting knot, is left alone: callers add 1 to it)
        return max(i - self._hold_shift, 0) if self._hold_shift else i

    def stage_target(self, s: int):
        """(marker label, world point) the stage wants the marker at by its end, or None."""
        return None

    def stage_guess(self, s: int, x: np.ndarray, a: int, b: int, start: np.ndarray):
        """An initial (b - a, 4) block of knots for stage s (x: the current action; start: the
        drive coordinates the stage ramps from, optimizer.ramp_from), or None."""
        return None

    # ---- to implement ----
    def stage_loss(self, s: int, tr: Trace, action: np.ndarray, step0: int) -> np.ndarray:
        raise NotImplementedError

    # A task's `_gate(tr, step0, s)` returns (checks, progress): the milestone's checks (Check:
    # a named quantity, its limit, where it is read), all of which must hold, and the progress
    # within the stage. The gate, the ordered milestone walk and the explanation of the first
    # failed milestone are shared; every penetration is the whole tool's into the whole scene
    # (tool_penetration, pen_check). A task adds `final_details`.

    def _gate(self, tr: Trace, step0: int, s: int):
        raise NotImplementedError

    def gate(self, tr: Trace, step0: int, s: int):
        """(passed (B,), progress (B,), checks) of milestone s."""
        checks, progress = self._gate(tr, step0, s)
        ok = np.ones(tr.qpos.shape[0], bool)
        for c in checks:
            ok &= c.ok
        return ok, progress, checks

    def final_details(self, tr: Trace) -> dict:
        return {}

    def stage_gate(self, s: int, tr: Trace, step0: int) -> np.ndarray:
        """The optimizer's gate: the milestone with optimizer.gate_margin applied, and held over
        the last optimizer.gate_hold_s of the stage where that names it."""
        self._margin_on = True
        try:
            ok = self.gate(tr, step0, s)[0] & tr.valid
            hold = int(round(float(self.gate_hold_s.get(self.stages[s].name, 0.0)) / self.sim.dt))
            for shift in range(1, hold + 1):
                self._hold_shift = shift
                ok = ok & self.gate(tr, step0, s)[0]
            return ok
        finally:
            self._margin_on = False
            self._hold_shift = 0

    def explain(self, tr: Trace, s: int, checks) -> dict:
        """Why milestone s failed on row 0: each failed check with its quantity, limit, value and
        instant, and a sentence that says it."""
        failed = []
        j = self.knot_index(self.stages[s].k1, 0)
        for c in checks:
            if bool(c.ok[0]):
                continue
            step = j if c.step is None else int(np.asarray(c.step).reshape(-1)[0] if np.ndim(c.step) else c.step)
            t = float(tr.t[min(max(step, 0), len(tr.t) - 1)])
            failed.append({"check": c.label, "value": c.show(float(c.value[0])), "limit": c.show(c.limit),
                           "op": c.op, "unit": c.display_unit, "t_s": round(t, 4)})
        text = "; ".join(f"{f['check']} {f['value']:g} {f['unit']} (needs {f['op']} {f['limit']:g}) at t = {f['t_s']:.3f} s"
                         for f in failed)
        return {"milestone": self.stages[s].name, "checks": failed,
                "reason": f"{self.stages[s].name} not reached: {text}" if text else ""}

    def outcome(self, tr: Trace) -> Outcome:
        feasible, within, why, det = self.penetration_verdict(tr)
        reached, progress = 0, 1.0
        for s in range(len(self.stages)):
            ok, val, checks = self.gate(tr, 0, s)
            det[self.stages[s].name] = float(val[0])
            if ok[0]:
                reached += 1
                continue
            progress = float(val[0])
            det["failed"] = self.explain(tr, s, checks)
            break
        det.update(self.final_details(tr))
        success = reached == len(self.stages) and feasible and within
        if reached == len(self.stages) and not success:
            # every gate passed, but the tool went too deep between them: the last milestone is not reached
            reached, progress = reached - 1, 0.99
        if not why and "failed" in det:
            why = det["failed"]["reason"]
        return Outcome(reached, float(np.clip(progress, 0, 1)), success, feasible, why, det)

    def feasibility(self) -> str:
        """Empty if the tool may start here; else why not (checked before any simulation; the
        tool's own legality, self-overlap included, is hot_core.validate's, checked earlier)."""
        pen = self.sim.initial_penetration()
        if pen:
            name, depth = max(pen, key=lambda p: p[1])
            return f"initial penetration: tool overlaps {name} by {depth * 1000:.2f} mm at the start pose"
        return ""
