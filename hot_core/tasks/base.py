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
from scipy.ndimage import minimum_filter1d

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

    def held_penetration(self, pen: np.ndarray) -> np.ndarray:
        """(B, N) from (B, N) per-step penetration: the depth held for at least
        thresholds.penetration_hold_s (the deepest the tool stayed over a window that long;
        0 or absent: every step counts). MuJoCo's soft contact yields for about its time
        constant on an impact (a strike at v sinks ~ v tau / e: 2.4 mm at 1.6 m/s, tau 4 ms)
        where a steel cap would not; the severe depth still applies at every step."""
        hold = float(self.th.get("penetration_hold_s", 0.0))
        w = int(round(hold / self.sim.dt))
        if w <= 1:
            return pen
        return minimum_filter1d(pen, size=w, axis=1, mode="nearest")

    def pen_ok(self, tr: Trace, j: int) -> np.ndarray:
        """(B,) the tool stayed within max_penetration (held, see held_penetration) at every
        step of the window up to j."""
        held = self.held_penetration(self.tool_penetration(tr)[:, :j + 1])
        return held.max(axis=1) <= self.thr("max_penetration")

    def deepest_overlap(self, tr: Trace, held: bool = False) -> tuple[float, str]:
        """The deepest penetration of the whole rollout (row 0) and the scene body it was into
        (held: the deepest held for penetration_hold_s)."""
        names = list(self.b.contact_sensor)
        pens = [self.penetration(tr, n)[:1] for n in names]
        grip = self.gripper_penetration(tr)
        if grip is not None:
            names.append("gripper")
            pens.append(grip[:1])
        depth = np.array([(self.held_penetration(p) if held else p).max() for p in pens])
        i = int(np.argmax(depth))
        if names[i] == "gripper":
            return float(depth[i]), "the scene (the arm's gripper at the drive's set-point)"
        return float(depth[i]), ("the scene's static geometry" if names[i] == "world" else names[i])

    def penetration_verdict(self, tr: Trace) -> tuple[bool, bool, str, dict]:
        """(feasible, within the limit at every step, reason, details) for the whole rollout:
        deeper than severe_penetration anywhere is infeasible; a success needs at most
        max_penetration anywhere, at any time (held for penetration_hold_s where a task sets it)."""
        depth, where = self.deepest_overlap(tr)
        det = {"max_penetration_m": depth, "max_penetration_into": where}
        if depth > self.thr("severe_penetration"):
            return False, False, f"severe overlap: tool {depth * 1000:.1f} mm into {where}", det
        hold = float(self.th.get("penetration_hold_s", 0.0))
        if hold:
            depth, where = self.deepest_overlap(tr, held=True)
            det["held_penetration_m"] = depth
        if depth > self.thr("max_penetration"):
            held = f" for {hold * 1e3:g} ms" if hold else ""
            return True, False, (f"penetration: tool {depth * 1000:.2f} mm into {where}{held} "
                                 f"(limit {self.thr('max_penetration') * 1000:.1f} mm)"), det
        return True, True, "", det

    def scene_q(self, tr: Trace, joint: str) -> np.ndarray:
        return tr.qpos[:, :, self.b.scene_qpos[joint]]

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

    # A task's `_gate(tr, step0, s)` returns (passed, progress within the stage); the gate and
    # the ordered milestone walk below are shared, and every penetration is the whole tool's
    # into the whole scene (tool_penetration). A task adds `final_details`.

    def _gate(self, tr: Trace, step0: int, s: int):
        raise NotImplementedError

    def final_details(self, tr: Trace) -> dict:
        return {}

    def stage_gate(self, s: int, tr: Trace, step0: int) -> np.ndarray:
        """The optimizer's gate: the milestone with optimizer.gate_margin applied, and held over
        the last optimizer.gate_hold_s of the stage where that names it."""
        self._margin_on = True
        try:
            ok = self._gate(tr, step0, s)[0] & tr.valid
            hold = int(round(float(self.gate_hold_s.get(self.stages[s].name, 0.0)) / self.sim.dt))
            for shift in range(1, hold + 1):
                self._hold_shift = shift
                ok = ok & self._gate(tr, step0, s)[0]
            return ok
        finally:
            self._margin_on = False
            self._hold_shift = 0

    def outcome(self, tr: Trace) -> Outcome:
        feasible, within, why, det = self.penetration_verdict(tr)
        reached, progress = 0, 1.0
        for s in range(len(self.stages)):
            ok, val = self._gate(tr, 0, s)
            det[self.stages[s].name] = float(val[0])
            if ok[0]:
                reached += 1
                continue
            progress = float(val[0])
            break
        det.update(self.final_details(tr))
        success = reached == len(self.stages) and feasible and within
        if reached == len(self.stages) and not success:
            # every gate passed, but the tool went too deep between them: the last milestone is not reached
            reached, progress = reached - 1, 0.99
        return Outcome(reached, float(np.clip(progress, 0, 1)), success, feasible, why, det)

    def feasibility(self) -> str:
        """Empty if the tool may start here; else why not (checked before any simulation; the
        tool's own legality, self-overlap included, is hot_core.validate's, checked earlier)."""
        pen = self.sim.initial_penetration()
        if pen:
            name, depth = max(pen, key=lambda p: p[1])
            return f"initial penetration: tool overlaps {name} by {depth * 1000:.2f} mm at the start pose"
        return ""
