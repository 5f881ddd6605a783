"""Stage 1: optimize the action of one fixed structure, stage by stage.

Stage s owns knots [k0, k1] (see hot_core.sim.rollout for the parameterization).
Knots before it are frozen, knots after it hold knot k1, so each stage's rollouts
start from the saved state at the end of the previous stage and stop at the
stage's gate time: a stage costs only its own window of simulation. A stage stops
as soon as a candidate passes its gate; if none does within its budget, the best
candidate is kept, later motion stays frozen and the optimization ends (the
reference's stop-motion rule), because a later milestone cannot count anyway.

Every budget is a count, never a clock: stage s spends at most
optimizer.stage_budget_steps[s] simulation steps, and each optimizer stops on its
own counts too (generations, iterations, patience). The same
structure and seed therefore give the same action, bit for bit, on an idle or a
loaded machine, a fast or a slow one.

Two optimizers over the same stage problem (registered in hot_core.optimize):
- "cma": CMA-ES (package cma) on the stage's knots scaled to [-1, 1], each
  generation one batched mujoco.rollout.
- "trust_region": a trust-region descent whose gradient comes from one batch of
  forward finite differences (n + 1 rollouts), then a batched line search over
  4 step lengths; the radius is the RMS change per knot in scaled units.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cma
import numpy as np

from hot_core.sim.rollout import Simulator
from hot_core.tasks.base import Rules

BIG = 1e12


@dataclass
class StageReport:
    name: str
    passed: bool
    loss: float
    rollouts: int
    invalid: int
    steps: int          # simulation steps the stage spent (its budget is in steps)
    seconds: float      # CPU seconds, reported only: nothing stops on it


@dataclass
class Stage1Result:
    action: np.ndarray
    stages: list = field(default_factory=list)
    passed: int = 0
    invalid_rollouts: int = 0
    start: str = "kinematic"


class _Problem:
    """One stage as a function of its scaled knot block z (B, n)."""

    def __init__(self, task: Rules, sim: Simulator, x: np.ndarray, s: int, start: str = "kinematic"):
        st = task.stages[s]
        self.task, self.sim, self.s, self.start = task, sim, s, start
        self.x = x.copy()
        self.a, self.bk = st.k0 - 1, st.k1          # 0-based slice of the (K, 4) action
        self.step0 = int(sim.knot_steps[st.k0 - 1])
        self.step1 = int(sim.knot_steps[st.k1])
        self.init = sim.state_at(x, self.step0)
        self.shape = (self.bk - self.a, 4)
        self.n = self.shape[0] * 4
        self.invalid = 0
        self.rollouts = 0
        self.steps = 0      # simulation steps spent by this stage's rollouts: its budget's unit

    def ramp_start(self) -> np.ndarray:
        """Where the stage's first guess starts (optimizer.ramp_from): the last set-point
        ("setpoint"), or the tool's drive coordinates in the state the stage starts from
        ("tool"): contact can hold the tool far from a saturated set-point (a hammer resting
        on a cap with its set-point 70 mm inside the board), and a ramp from there first
        drags the tool along the scene."""
        if self.a <= 0:
            return np.zeros(4)
        if self.task.cfg["optimizer"].get("ramp_from", "setpoint") == "tool":
            return self.init[1:1 + self.sim.m.nq][self.sim.b.tool_qpos].copy()
        return self.x[self.a - 1].copy()

    def z0(self) -> np.ndarray:
        return (self.x[self.a:self.bk] / self.sim.bounds).reshape(-1)

    def expand(self, z: np.ndarray) -> np.ndarray:
        z = np.clip(np.atleast_2d(z), -1.0, 1.0)
        X = np.repeat(self.x[None], z.shape[0], axis=0)
        X[:, self.a:self.bk] = z.reshape(-1, *self.shape) * self.sim.bounds
        X[:, self.bk:] = X[:, self.bk - 1:self.bk]
        return X

    def __call__(self, z: np.ndarray):
        X = self.expand(z)
        tr = self.sim.rollout_action(X, self.step0, self.step1, self.init)
        loss = self.task.stage_loss(self.s, tr, X, self.step0)
        gate = self.task.stage_gate(self.s, tr, self.step0)
        bad = ~tr.valid | ~np.isfinite(loss)
        self.invalid += int(bad.sum())
        self.rollouts += len(X)
        self.steps += len(X) * (self.step1 - self.step0)
        loss = np.where(bad, BIG, loss)
        return loss, gate & ~bad, X


def _per_stage(v, s: int, default):
    if v is None:
        return default
    return v[min(s, len(v) - 1)] if isinstance(v, (list, tuple)) else v


def cma_stage(prob: _Problem, cfg: dict, seed: int, budget_steps: int, max_gen: int):
    z0 = _ik_start(prob)
    # the incumbent itself first: a held pose may already pass
    l0, g0, _ = prob(z0[None])
    best = (float(l0[0]), z0, bool(g0[0]))
    if best[2]:
        return best
    patience = int(_per_stage(cfg.get("patience"), prob.s, 15))
    # cma.restarts: a search that stalls (patience) starts again from the stage's first guess with
    # another seed while the stage's budget lasts, at most this many times (default 0: it gives up)
    restarts = int(_per_stage(cfg.get("restarts"), prob.s, 0))
    for r in range(restarts + 1):
        opts = {"seed": int(seed) + 1 + 7919 * r, "popsize": int(cfg.get("popsize", 16)), "bounds": [-1.0, 1.0],
                "verbose": -9, "maxiter": max_gen, "tolfun": 1e-12, "tolx": 1e-8}
        es = cma.CMAEvolutionStrategy(z0, float(_per_stage(cfg.get("sigma"), prob.s, 0.3)), opts)
        history = []
        while not es.stop() and prob.steps < budget_steps:
            Z = np.array(es.ask())
            loss, gate, _ = prob(Z)
            es.tell(list(Z), list(np.minimum(loss, BIG)))
            if gate.any():
                i = int(np.flatnonzero(gate)[np.argmin(loss[gate])])
                return float(loss[i]), Z[i], True
            i = int(np.argmin(loss))
            if loss[i] < best[0]:
                best = (float(loss[i]), Z[i], False)
            history.append(best[0])
            # a search that has not moved the stage's best loss by 1% for `patience` generations will not pass
            if len(history) > patience and history[-1] > 0.99 * history[-1 - patience]:
                break
        if prob.steps >= budget_steps:
            break
    return best


def ik_setpoint(sim: Simulator, q_start: np.ndarray, label: str, target: np.ndarray, iters: int = 30) -> np.ndarray | None:
    """Drive set-point offsets (4,) that put a marker on a target point, ignoring contact
    (damped Gauss-Newton from q_start, within the action bounds); None if unreachable."""
    import mujoco
    m, b = sim.m, sim.b
    d = mujoco.MjData(m)
    site = b.markers[label]
    q = np.array(q_start, dtype=float)
    jac = np.zeros((3, m.nv))
    for _ in range(iters):
        d.qpos[:] = sim.state0[1:1 + m.nq]
        d.qpos[b.tool_qpos] = sim.q0 + q
        mujoco.mj_kinematics(m, d)
        err = target - d.site_xpos[site]
        if np.linalg.norm(err) < 1e-5:
            break
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jac, None, site)
        J = jac[:, b.tool_qvel]
        # weigh the rotation less so translation does most of the work and the roll stays near its start
        W = np.diag([1.0, 1.0, 1.0, 0.02 ** 2])
        H = J @ W @ J.T + 1e-8 * np.eye(3)
        dq = W @ J.T @ np.linalg.solve(H, err)
        q = np.clip(q + dq, -sim.bounds, sim.bounds)
    return q if np.linalg.norm(err) < 1e-3 else None


def _ik_start(prob: _Problem) -> np.ndarray:
    """The stage's starting mean: a ramp from the held pose to the kinematic solution of the
    stage's marker target, when the task names one; else the held pose."""
    z = prob.z0()
    if prob.start == "zero":
        # the ablation: no scripted motion, each stage starts from holding the previous pose
        return z
    q_start = prob.ramp_start()
    guess = prob.task.stage_guess(prob.s, prob.x, prob.a, prob.bk, q_start)
    if guess is not None:
        return np.clip((guess / prob.sim.bounds).reshape(-1), -1, 1)
    tgt = prob.task.stage_target(prob.s)
    if tgt is None:
        return z
    label, point = tgt
    q = ik_setpoint(prob.sim, q_start, label, np.asarray(point, dtype=float))
    if q is None:
        return z
    n = prob.shape[0]
    w = np.minimum(np.arange(1, n + 1) / max(n - 1, 1), 1.0)[:, None]
    blk = q_start[None] * (1 - w) + q[None] * w
    return (blk / prob.sim.bounds).reshape(-1)


def _rms_step(g: np.ndarray, radius: float, nk: int) -> np.ndarray:
    norm = np.linalg.norm(g) / np.sqrt(max(nk, 1))
    return -g * (radius / norm) if norm > 0 else np.zeros_like(g)


def trust_region_stage(prob: _Problem, cfg: dict, seed: int, budget_steps: int, max_it: int):
    rng = np.random.default_rng(seed)
    h = float(cfg.get("fd_step", 0.01))
    r = float(cfg.get("radius", 0.05))
    rmax, rmin = float(cfg.get("radius_max", 0.3)), float(cfg.get("radius_min", 1e-3))
    z = _ik_start(prob)
    l0, g0, _ = prob(z[None])
    fz = float(l0[0])
    if g0[0]:
        return fz, z, True
    n = z.size
    nk = prob.shape[0]
    stall = 0
    for it in range(max_it):
        if prob.steps >= budget_steps:
            break
        # forward differences away from the bound (a clipped probe would read as zero slope)
        sign = np.where(z + h > 1.0, -1.0, 1.0)
        P = z[None] + np.diag(sign * h)
        lp, gp, _ = prob(P)
        if gp.any():
            i = int(np.flatnonzero(gp)[np.argmin(lp[gp])])
            return float(lp[i]), P[i], True
        g = np.where(lp < BIG, (lp - fz) / (sign * h), 0.0)
        dirs = [g]
        # a random probe direction helps to leave flat regions where contact is absent
        dirs.append(g + rng.normal(0, 1, n) * (np.linalg.norm(g) / np.sqrt(n) + 1e-9))
        trials = []
        for d in dirs:
            for f in (0.25, 0.5, 1.0, 2.0):
                trials.append(np.clip(z + _rms_step(d, r * f, nk), -1, 1))
        T = np.array(trials)
        lt, gt, _ = prob(T)
        if gt.any():
            i = int(np.flatnonzero(gt)[np.argmin(lt[gt])])
            return float(lt[i]), T[i], True
        i = int(np.argmin(lt))
        if lt[i] < fz:
            pred = -float(g @ (T[i] - z))
            rho = (fz - lt[i]) / pred if pred > 0 else 1.0
            fz, z = float(lt[i]), T[i]
            f = (0.25, 0.5, 1.0, 2.0)[i % 4]
            r = float(np.clip(r * f * (2.0 if rho >= cfg.get("growth_ratio", 0.75) else 1.0), rmin, rmax))
            stall = 0
        else:
            r = max(r * 0.25, rmin)
            stall += 1
            if stall >= 3:
                break
    return fz, z, False


STARTS = ("kinematic", "zero")
RAMP_FROM = ("setpoint", "tool")


def optimize(task: Rules, sim: Simulator, method: str = "cma", seed: int = 0, budget_steps: int | None = None,
             x0: np.ndarray | None = None, start: str | None = None) -> Stage1Result:
    """`start`: where each stage's search begins: "kinematic" (the task's IK target or scripted
    guess, the default: optimizer.start in the task YAML) or "zero" (holding the previous pose).
    `budget_steps`: simulation steps for the whole optimization, split as the task's
    optimizer.stage_budget_steps (default: those steps themselves)."""
    import time

    from hot_core.optimize import stage_optimizer
    ocfg = task.cfg["optimizer"]
    start = start or ocfg.get("start", "kinematic")
    if ocfg.get("ramp_from", "setpoint") not in RAMP_FROM:
        from hot_core.errors import ConfigError
        raise ConfigError(task.task.path, "optimizer.ramp_from",
                          f"must be one of {', '.join(RAMP_FROM)}, got {ocfg.get('ramp_from')!r}")
    if start not in STARTS:
        raise ValueError(f"optimizer start must be one of {STARTS}, got {start!r}")
    registered = stage_optimizer(method)
    search = registered.load()
    mcfg = ocfg.get(method, {})
    stage_steps = np.asarray(ocfg["stage_budget_steps"], dtype=float)
    if budget_steps is not None:
        if budget_steps < 1:
            raise ValueError(f"the stage-1 budget must be at least 1 simulation step, got {budget_steps}")
        stage_steps = stage_steps / stage_steps.sum() * int(budget_steps)   # the same split, another total
    gens = mcfg.get(registered.steps_key, [50] * len(task.stages))
    x = np.zeros((sim.K, 4)) if x0 is None else np.array(x0, dtype=float)
    res = Stage1Result(action=x, start=start)
    for s, st in enumerate(task.stages):
        c0 = time.process_time()
        prob = _Problem(task, sim, x, s, start)
        # no carry-over: a step of one stage can cost 24x one of another (the noslip solver on a
        # contact), so steps a stage leaves are not a fair budget for the next
        loss, z, ok = search(prob, mcfg, seed + 101 * s, max(1, int(stage_steps[s])), int(gens[s]))
        x = prob.expand(z)[0]
        res.stages.append(StageReport(st.name, ok, loss, prob.rollouts, prob.invalid, prob.steps,
                                      round(time.process_time() - c0, 4)))
        res.invalid_rollouts += prob.invalid
        res.action = x
        if not ok:
            break
        res.passed += 1
    return res
