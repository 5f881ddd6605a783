"""Batched open-loop rollouts of a built task model, and the action parameterization.

Action parameterization (stage 1): the set-points of the 4 tool drives
(x, y, z in metres and the rotation in radians, all relative to the initial
pose, in the task's root frame) at K+1 knots t_k = k T / K. Knot 0 is the
initial pose and is not a variable; the K others are, so an action is a (K, 4)
array. Between knots the set-point is linearly interpolated. A stage that owns
knots [a, b] leaves the later knots equal to knot b (the tool holds still).

A task may give its drive a motion envelope (action.envelope in its YAML,
hot_core.sim.envelope): the knots are then rate-limited and the set-points
smoothed, causally, so that the designed motion is one the RM75-B can follow
at the design's own timing.
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from hot_core.sim.scene import BuiltModel

STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
BAD_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                mujoco.mjtWarning.mjWARN_BADQPOS)


class SimulationInvalid(RuntimeError):
    """The simulation diverged: the evaluation is invalid."""


@dataclass
class Trace:
    """Per-step records of a batch of rollouts (B batch, N steps)."""
    t: np.ndarray            # (N,) time after each step
    qpos: np.ndarray         # (B, N, nq)
    qvel: np.ndarray         # (B, N, nv)
    sensor: np.ndarray       # (B, N, nsensordata)
    ctrl: np.ndarray         # (B, N, nu)
    valid: np.ndarray        # (B,) bool: finite and within speed limits
    # where the arm will carry its gripper (B, N, 4), for a task that checks it there
    # (mount.gripper_housing: setpoint); and that gripper's penetration once measured (B, N)
    followed: np.ndarray | None = None
    gripper_pen: np.ndarray | None = None


class Simulator:
    def __init__(self, built: BuiltModel, horizon_s: float, knots: int, bounds, nthread: int = 0,
                 max_speed: float = 50.0, envelope=None):
        self.b = built
        self.m = built.model
        self.d = mujoco.MjData(self.m)
        self.dt = float(self.m.opt.timestep)
        self.nstep = int(round(horizon_s / self.dt))
        self.K = int(knots)
        self.bounds = np.asarray(bounds, dtype=float)
        self.knot_steps = np.round(np.arange(self.K + 1) * self.nstep / self.K).astype(int)
        self.envelope = envelope      # hot_core.sim.envelope.DriveEnvelope or None
        self.nthread = nthread
        self.max_speed = max_speed
        self._roll = mujoco.rollout.Rollout(nthread=nthread)
        self._datas = [mujoco.MjData(self.m) for _ in range(max(1, nthread))]
        mujoco.mj_resetData(self.m, self.d)
        mujoco.mj_forward(self.m, self.d)
        self.nstate = mujoco.mj_stateSize(self.m, STATE_SPEC)
        self.state0 = np.empty(self.nstate)
        mujoco.mj_getState(self.m, self.d, self.state0, STATE_SPEC)
        self.q0 = self.d.qpos[self.b.tool_qpos].copy()
        self.rollouts = 0
        self.steps = 0

    @classmethod
    def from_config(cls, built: BuiltModel, cfg: dict, path=None, nthread: int = 0) -> "Simulator":
        """The simulator a task's YAML describes (sections action and sim); path: the file, for errors."""
        a, sm = cfg["action"], cfg["sim"]
        from hot_core.sim.envelope import DriveEnvelope
        dt = float(built.model.opt.timestep)
        envelope = DriveEnvelope.from_config(a, path or cfg["name"], float(a["horizon_s"]) / int(a["knots"]), dt)
        return cls(built, float(a["horizon_s"]), int(a["knots"]), a["bounds"], nthread=nthread,
                   max_speed=float(sm.get("max_speed", 500.0)), envelope=envelope)

    # ---- action -> per-step set-points ----
    def knots(self, action: np.ndarray) -> np.ndarray:
        """(B, K, 4) requested knot offsets -> the knots the drive is commanded to:
        the same, or rate-limited by the task's envelope."""
        a = np.asarray(action, dtype=float)
        if a.ndim == 2:
            a = a[None]
        if self.envelope is None:
            return a
        return self.envelope.limit_knots(a, np.diff(self.knot_steps) * self.dt)

    def setpoints(self, action: np.ndarray, step0: int = 0, step1: int | None = None) -> np.ndarray:
        """(B, K, 4) knot offsets -> (B, step1 - step0, 4) actuator set-points."""
        a = self.knots(action)
        step1 = self.nstep if step1 is None else step1
        # the smoothing looks back in time, so an envelope's set-points are built from the start
        first = 0 if self.envelope is not None else step0
        full = np.concatenate([np.zeros((a.shape[0], 1, 4)), a], axis=1)  # knot 0 = initial pose
        # the set-point applied during step i is the one at its end time, so knot k is reached at t_k
        ts = np.arange(first + 1, step1 + 1, dtype=float)
        ks = self.knot_steps.astype(float)
        idx = np.clip(np.searchsorted(ks, ts, side="left"), 1, self.K)
        w = (ts - ks[idx - 1]) / (ks[idx] - ks[idx - 1])
        sp = full[:, idx - 1] * (1 - w)[None, :, None] + full[:, idx] * w[None, :, None]
        if self.envelope is not None:
            sp = self.envelope.smooth(sp, np.zeros(4), self.dt)[:, step0 - first:]
        return sp + self.q0[None, None, :]

    # ---- batched rollout ----
    def run(self, init_state: np.ndarray, ctrl: np.ndarray) -> Trace:
        init_state = np.atleast_2d(init_state)
        B, N = ctrl.shape[0], ctrl.shape[1]
        for dd in self._datas:
            for w in BAD_WARNINGS:
                dd.warning[w].number = 0
        state, sens = self._roll.rollout(self.m, self._datas, np.ascontiguousarray(np.broadcast_to(init_state, (B, self.nstate))),
                                         np.ascontiguousarray(ctrl), skip_checks=False)
        self.rollouts += B
        self.steps += B * N
        nq, nv = self.m.nq, self.m.nv
        qpos = state[:, :, 1:1 + nq]
        qvel = state[:, :, 1 + nq:1 + nq + nv]
        valid = np.isfinite(state).all(axis=(1, 2)) & np.isfinite(sens).all(axis=(1, 2))
        with np.errstate(invalid="ignore"):
            valid &= np.nan_to_num(np.abs(qvel), nan=np.inf).max(axis=(1, 2)) < self.max_speed
        warned = any(dd.warning[w].number > 0 for dd in self._datas for w in BAD_WARNINGS)
        if warned and valid.all():
            # a warning with every row finite: we cannot tell which row; treat the batch as suspect
            valid[:] = False
        t = state[0, :, 0] if np.isfinite(state[0, :, 0]).all() else (np.arange(1, N + 1) * self.dt)
        return Trace(t=t, qpos=qpos, qvel=qvel, sensor=sens, ctrl=ctrl, valid=valid)

    def rollout_action(self, action: np.ndarray, step0: int = 0, step1: int | None = None,
                       init_state: np.ndarray | None = None) -> Trace:
        ctrl = self.setpoints(action, step0, step1)
        tr = self.run(self.state0 if init_state is None else init_state, ctrl)
        self._follow(tr, action, step0, step1)
        return tr

    def _follow(self, tr: Trace, action: np.ndarray, step0: int, step1: int | None) -> None:
        """Attach to the trace where the arm will carry its gripper (tr.followed, like ctrl),
        for a task that checks it there (hot_core.sim.scene.GripperProbe): a filter over the
        set-points from the start, so a stage's window gets the filter's state at its start."""
        probe = self.b.gripper_probe
        if probe is None:
            return
        full = tr.ctrl if step0 == 0 else self.setpoints(action[None] if action.ndim == 2 else action, 0, step1)
        tr.followed = probe.followed(full, self.dt)[:, step0:]

    def state_at(self, action: np.ndarray, step: int) -> np.ndarray:
        """Full state after `step` steps of one action (0 = initial)."""
        if step == 0:
            return self.state0.copy()
        ctrl = self.setpoints(action[None] if action.ndim == 2 else action, 0, step)
        state, _ = self._roll.rollout(self.m, self._datas, self.state0[None], ctrl)
        self.rollouts += 1
        self.steps += step
        return state[0, -1].copy()

    # ---- one stepped rollout with per-step contact inspection (certification) ----
    def certify_run(self, action: np.ndarray, tool_bodies_only: bool = True):
        """Step one action in Python, recording the deepest tool penetration into each scene
        body at every step. Returns (Trace of batch 1, penetration (N, nbodies), names)."""
        m, d = self.m, self.d
        mujoco.mj_setState(m, d, self.state0, STATE_SPEC)
        mujoco.mj_forward(m, d)
        ctrl = self.setpoints(action)[0]
        N = ctrl.shape[0]
        names = list(self.b.scene_bodies) + ["world"]
        bid = {self.b.scene_bodies[n]: i for i, n in enumerate(self.b.scene_bodies)}
        pen = np.zeros((N, len(names)))
        qpos = np.empty((N, m.nq))
        qvel = np.empty((N, m.nv))
        sens = np.empty((N, m.nsensordata))
        tool = self.b.tool_body
        for w in BAD_WARNINGS:
            d.warning[w].number = 0
        for i in range(N):
            d.ctrl[:] = ctrl[i]
            mujoco.mj_step(m, d)
            sens[i] = d.sensordata
            qpos[i] = d.qpos
            qvel[i] = d.qvel
            for c in d.contact[:d.ncon] if d.ncon else ():
                b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
                if b1 == tool or b2 == tool:
                    other = b2 if b1 == tool else b1
                    j = bid.get(int(other), len(names) - 1)
                    pen[i, j] = max(pen[i, j], -c.dist)
        self.rollouts += 1
        self.steps += N
        valid = bool(np.isfinite(qpos).all() and np.isfinite(qvel).all() and np.abs(qvel).max() < self.max_speed)
        if any(d.warning[w].number > 0 for w in BAD_WARNINGS):
            valid = False
        tr = Trace(t=(np.arange(1, N + 1) * self.dt), qpos=qpos[None], qvel=qvel[None], sensor=sens[None],
                   ctrl=ctrl[None], valid=np.array([valid]))
        self._follow(tr, action, 0, None)
        return tr, pen, names

    def initial_penetration(self):
        """Contacts of the tool with the scene at the initial pose: [(other body name, depth)]."""
        m, d = self.m, self.d
        mujoco.mj_setState(m, d, self.state0, STATE_SPEC)
        mujoco.mj_forward(m, d)
        out = []
        inv = {v: k for k, v in self.b.scene_bodies.items()}
        for c in d.contact[:d.ncon] if d.ncon else ():
            b1, b2 = m.geom_bodyid[c.geom[0]], m.geom_bodyid[c.geom[1]]
            if self.b.tool_body in (b1, b2):
                other = b2 if b1 == self.b.tool_body else b1
                out.append((inv.get(int(other), "world"), float(-c.dist)))
        return out

    def handle_path(self, trace: Trace, row: int = 0, every: int = 1) -> dict:
        """The handle's SE(3) path (centre position and wxyz quaternion) in the task world
        frame, from t = 0 to the end of the trace (the horizon for a whole rollout)."""
        s = trace.sensor[row, ::every]
        n = trace.sensor.shape[1]
        # sensors are computed at the start of each step: their time is one step earlier
        t = np.arange(n)[::every] * self.dt
        # the pose after the last step has no sensor row: compute it from the final state,
        # or the path would stop one sample short of the design's last instant
        d = mujoco.MjData(self.m)
        d.qpos[:] = trace.qpos[row, -1]
        d.qvel[:] = trace.qvel[row, -1]
        mujoco.mj_forward(self.m, d)
        s = np.concatenate([s, d.sensordata[None]], axis=0)
        t = np.append(t, n * self.dt)
        q = s[:, self.b.handle_quat_sensor:self.b.handle_quat_sensor + 4]
        p = s[:, self.b.handle_pos_sensor:self.b.handle_pos_sensor + 3]
        return {"t": [round(float(x), 6) for x in t], "position": np.round(p, 7).tolist(),
                "quaternion": np.round(q, 7).tolist()}
