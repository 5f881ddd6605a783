"""Inverse kinematics of the 7-DOF arm along a path of handle poses.

Damped least squares on the handle site's Jacobian (mj_jacSite), with joint
columns weighted by each joint's range, solved by SVD so that damping only
grows as the smallest singular value falls near a singularity. The seventh DOF (the elbow's swivel about the shoulder-wrist line) is
spent in the null space: towards a preferred bent posture, and away from any
joint that comes within `limit_zone_deg` of its limit. Each path point starts
from the previous solution, and targets far apart are approached through
interpolated poses, so the solution moves continuously along the path.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.linalg import lapack

from hot_core.arm.config import ArmConfig
from hot_core.arm.model import ArmIndex
from hot_core.rotations import quat_angle, quat_conj, quat_mul, rotation_vector, slerp

_gesdd = lapack.dgesdd


def _as_slice(idx: np.ndarray):
    idx = np.asarray(idx)
    if len(idx) and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


@dataclass
class IKResult:
    q: np.ndarray             # (N, 7) joint positions, rad
    position_error: np.ndarray  # (N,) m, handle position residual
    orientation_error: np.ndarray  # (N,) rad
    iterations: int
    at_limit: np.ndarray      # (N, 7) bool: joint pressed against the solver's limit band

    @property
    def max_joint_step(self) -> float:
        return float(np.max(np.abs(np.diff(self.q, axis=0)))) if len(self.q) > 1 else 0.0


class PathIK:
    def __init__(self, model: mujoco.MjModel, index: ArmIndex, cfg: ArmConfig):
        self.m = model
        self.d = mujoco.MjData(model)
        self.ix = index
        c = cfg.ik
        self.tol_p = float(c["position_tolerance_m"])
        self.tol_r = float(c["orientation_tolerance_rad"])
        self.L = float(c["orientation_length_m"])
        self.lam0 = float(c["damping"])
        self.lam_max = float(c["damping_max"])
        self.s0 = float(c["singular_value_threshold"])
        self.max_iter = int(c["max_iterations"])
        self.max_step = float(c["max_step_rad"])
        self.sub_m = float(c["subdivide_m"])
        self.sub_rad = float(c["subdivide_rad"])
        self.null_gain = float(c["null_gain"])
        self.null_speed = float(c["null_speed_rad_s"])
        self.null_speed_limit = float(c["null_speed_near_limit_rad_s"])
        self._cap_near_limit = 1.0
        self.null_rate = float(c["null_rate_per_s"])
        self._dt = 0.0
        self.first_null_tol = float(c["first_pose_posture_tolerance_rad"])
        margin = np.radians(float(c["limit_margin_deg"]))
        self.lo = cfg.q_min + margin
        self.hi = cfg.q_max - margin
        self.zone = np.radians(float(c["limit_zone_deg"]))
        self.sing = np.asarray(c["singular_at_zero"], int) - 1
        self.sing_zone = np.radians(float(c["singular_zone_deg"]))
        self.q_pref = np.radians(np.asarray(c["preferred_posture_deg"], float))
        self.w_pref = np.asarray(c["posture_weights"], float)
        rng = cfg.q_max - cfg.q_min
        self.scale = rng / rng.mean() if bool(c["weight_joints_by_range"]) else np.ones(7)
        self.iterations = 0
        # contiguous addresses index as slices (views), much cheaper than fancy indexing
        self._qsl = _as_slice(index.qpos)
        self._dsl = _as_slice(index.qvel)
        self._buf = (np.empty(4), np.empty(4), np.empty(4), np.empty(6), np.empty(3),
                     np.zeros((3, model.nv)), np.zeros((3, model.nv)), np.empty((6, 7)))

    # -- one pose -----------------------------------------------------------
    def fk(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.d.qpos[self._qsl] = q
        mujoco.mj_kinematics(self.m, self.d)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.d.site_xmat[self.ix.handle_site])
        return self.d.site_xpos[self.ix.handle_site].copy(), quat

    def _null_target(self, q: np.ndarray) -> np.ndarray:
        # posture pull, plus pushes that grow linearly inside the limit zone
        # and inside the zone around the elbow and wrist singularities
        # (q4 = 0, q6 = 0), away from them on the side the joint is on
        push = np.maximum(self.zone - (q - self.lo), 0.0) - np.maximum(self.zone - (self.hi - q), 0.0)
        out = self.w_pref * (self.q_pref - q) + (2.0 / self.zone) * push
        qs = q[self.sing]
        out[self.sing] += (2.0 / self.sing_zone) * np.where(qs >= 0, 1.0, -1.0) * np.maximum(self.sing_zone - np.abs(qs), 0.0)
        return out

    def solve(self, q: np.ndarray, p_t: np.ndarray, quat_t: np.ndarray, max_iter: int | None = None,
              null_cap: float | None = None):
        """Iterate from q towards the target; returns (q, position error, orientation error).

        null_cap None: the posture is optimized to convergence as well (for a
        first pose). A number: one null-space step of at most that many rad,
        so the swivel drifts along a path at a bounded rate and never jerks.
        """
        m, d, ix = self.m, self.d, self.ix
        site, qadr, dof = ix.handle_site, self._qsl, self._dsl
        q = q.copy()
        cur, neg, err_q, e, rv, jacp, jacr, J = self._buf
        ep = er = np.inf
        null_step = np.inf
        for it in range(max_iter or self.max_iter):
            d.qpos[qadr] = q
            mujoco.mj_kinematics(m, d)
            mujoco.mju_mat2Quat(cur, d.site_xmat[site])
            mujoco.mju_negQuat(neg, cur)
            mujoco.mju_mulQuat(err_q, quat_t, neg)
            mujoco.mju_quat2Vel(rv, err_q, 1.0)   # world-frame rotation vector, shortest way
            e[:3] = p_t - d.site_xpos[site]
            e[3:] = rv
            ep = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            er = math.sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2])
            if it > 0 and ep < self.tol_p and er < self.tol_r and (null_cap is not None or null_step < self.first_null_tol):
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jacp, jacr, site)
            # columns scaled by each joint's range: a weighted least-norm
            # step, so a joint with a wide range (J7) takes its share of a
            # roll instead of the minimum-norm spread over the whole arm
            J[:3] = jacp[:, dof] * self.scale
            J[3:] = (self.L * jacr[:, dof]) * self.scale
            e[3:] *= self.L
            U, sv, Vt, info = _gesdd(J)     # LAPACK directly: numpy's wrapper costs 3x on a 6x7
            if info != 0:
                U, sv, Vt = np.linalg.svd(J)
            # damping only as the smallest singular value falls (near q4 = 0 or q6 = 0)
            lam2 = self.lam0 ** 2
            if sv[5] < self.s0:
                lam2 += (1.0 - (sv[5] / self.s0) ** 2) * self.lam_max ** 2
            dq = self.scale * (Vt[:6].T @ ((sv / (sv * sv + lam2)) * (U.T @ e)))
            # the exact null direction of J (the elbow swivel): the posture
            # term moves along it and nothing else, so it never fights the task
            if null_cap is None or it == 0:
                v7 = Vt[6] * self.scale
                g = float(Vt[6] @ (self.scale * self._null_target(q)))
                if null_cap is None:
                    dn = self.null_gain * g
                else:
                    # along a path: first-order in *time* (so uneven point
                    # spacing does not make the swivel speed uneven), with a
                    # smooth speed cap, higher near a joint limit
                    near = bool(np.any(np.minimum(q - self.lo, self.hi - q) < self.zone)
                                or np.any(np.abs(q[self.sing]) < self.sing_zone))
                    c = null_cap * (self._cap_near_limit if near else 1.0)
                    dn = c * math.tanh(self.null_rate * self._dt * g / c)
                null_step = abs(dn)
                dq += dn * v7
            step = max(dq.max(), -dq.min())
            if step > self.max_step:
                dq *= self.max_step / step
            q = np.minimum(np.maximum(q + dq, self.lo), self.hi)
            self.iterations += 1
        return q, ep, er

    def solve_far(self, q: np.ndarray, p_from, quat_from, p_t, quat_t, null_cap: float | None = None):
        """Approach a distant target through interpolated poses (continuation)."""
        n = int(max(np.ceil(np.linalg.norm(p_t - p_from) / self.sub_m),
                    np.ceil(float(quat_angle(quat_from, quat_t)) / self.sub_rad), 1))
        cap = None if null_cap is None else null_cap / n
        dt_full = self._dt
        self._dt = dt_full / n
        for k in range(1, n):
            u = k / n
            q, _, _ = self.solve(q, (1 - u) * p_from + u * p_t, slerp(quat_from, quat_t, u), max_iter=8,
                                 null_cap=cap)
        q, ep, er = self.solve(q, p_t, quat_t, null_cap=cap)
        self._dt = dt_full
        return q, ep, er

    # -- the path -------------------------------------------------------------
    def _centre_roll(self, q: np.ndarray, quaternion: np.ndarray) -> np.ndarray:
        """Pick the turn of joint 7 (q7 or q7 -+ 2 pi, the same pose) that keeps
        the path's roll about the handle axis, which joint 7 carries almost
        alone (the handle lies along the flange's Z), inside its range."""
        rel = quat_mul(quat_conj(quaternion[:-1]), quaternion[1:])
        # roll about handle +Y is roll about flange -Z
        d7 = -np.concatenate([[0.0], np.cumsum(rotation_vector(rel)[:, 1])])
        lo, hi = self.lo[6], self.hi[6]
        best, best_margin = q, -np.inf
        for k in (-1, 0, 1):
            q7 = q[6] + 2 * np.pi * k
            margin = min(q7 + d7.min() - lo, hi - (q7 + d7.max()))
            if lo <= q7 <= hi and margin > best_margin + 1e-9:
                best_margin = margin
                best = q.copy()
                best[6] = q7
        return best

    def equivalents(self, q: np.ndarray) -> list[np.ndarray]:
        """Configurations with the same handle pose: the spherical shoulder
        (q1+pi, -q2, q3+pi) and the spherical wrist (q5+pi, -q6, q7+pi) can
        each be flipped, and J7's +-360 deg range may hold q7 -+ 2 pi."""
        out = []
        for sh in (False, True):
            for wr in (False, True):
                c = q.copy()
                if sh:
                    c[0] += np.pi; c[1] = -c[1]; c[2] += np.pi
                if wr:
                    c[4] += np.pi; c[5] = -c[5]; c[6] += np.pi
                for j in (0, 2, 4, 6):
                    # wrap into (-pi, pi]: the middle of every symmetric range
                    c[j] = (c[j] + np.pi) % (2 * np.pi) - np.pi
                if np.all((c >= self.lo) & (c <= self.hi)):
                    out.append(c)
        return out

    def clearance(self, Q: np.ndarray) -> float:
        """Worst distance along a joint path (N, 7) to a limit or to the q4/q6
        singularities, each as a fraction of its zone (1 = fully clear)."""
        lim = np.min(np.minimum(Q - self.lo, self.hi - Q)[:, :6]) / self.zone
        sing = np.min(np.abs(Q[:, self.sing])) / self.sing_zone
        return float(min(lim, sing, 1.0))

    def _score(self, q: np.ndarray) -> tuple:
        margin = min(float(np.min(np.minimum(q - self.lo, self.hi - q)[:6])) / self.zone,
                     float(np.min(np.abs(q[self.sing]))) / self.sing_zone)
        return (min(margin, 1.0), -float(np.sum(self.w_pref * (q - self.q_pref) ** 2)))

    def first_pose(self, p_t: np.ndarray, quat_t: np.ndarray, seeds: list[np.ndarray]) -> tuple:
        """Solve the first path point from several seeds, then pick among all
        converged solutions and their flipped equivalents the one furthest
        from the joint limits (up to the limit zone) and nearest the posture."""
        cands = []
        fallback = None
        for s in seeds:
            q, ep, er = self.solve(np.clip(s, self.lo, self.hi), p_t, quat_t, max_iter=4 * self.max_iter)
            if ep < self.tol_p and er < self.tol_r:
                for c in self.equivalents(q):
                    # re-polish: the flip is exact, but its posture is not yet optimized
                    c2, ep2, er2 = self.solve(c, p_t, quat_t, max_iter=2 * self.max_iter)
                    if ep2 < self.tol_p and er2 < self.tol_r:
                        cands.append((self._score(c2), c2, ep2, er2))
                if cands:
                    break   # the flips already cover the discrete alternatives
            elif fallback is None or ep < fallback[2]:
                fallback = (None, q, ep, er)
        if not cands:
            return fallback[1], fallback[2], fallback[3]
        best = max(cands, key=lambda c: c[0])
        return best[1], best[2], best[3]

    def solve_path(self, position: np.ndarray, quaternion: np.ndarray, t: np.ndarray | None = None,
                   q_seed: np.ndarray | None = None) -> IKResult:
        """Solve every pose in order. `t` (nominal times) bounds how fast the
        null-space posture may drift between points."""
        n = len(position)
        dt = np.diff(t) if t is not None else np.full(max(n - 1, 0), 0.02)
        cap = self.null_speed * dt
        self._cap_near_limit = self.null_speed_limit / max(self.null_speed, 1e-12)
        Q = np.empty((n, 7))
        ep = np.empty(n)
        er = np.empty(n)
        self.iterations = 0
        if q_seed is None:
            seeds = [self.q_pref]
            for flip in ([1, 1, 1, 1, 1, -1, 1], [1, 1, 1, -1, 1, 1, 1], [1, -1, 1, -1, 1, -1, 1]):
                seeds.append(self.q_pref * np.asarray(flip, float))
        else:
            seeds = [np.asarray(q_seed, float)]
        far = ((np.linalg.norm(np.diff(position, axis=0), axis=1) > self.sub_m)
               | (quat_angle(quaternion[1:], quaternion[:-1]) > self.sub_rad))
        q, ep[0], er[0] = self.first_pose(position[0], quaternion[0], seeds)
        q = self._centre_roll(q, quaternion)
        Q[0] = q
        for i in range(1, n):
            self._dt = float(dt[i - 1])
            if far[i - 1]:
                q, ep[i], er[i] = self.solve_far(q, position[i - 1], quaternion[i - 1], position[i], quaternion[i],
                                                 null_cap=cap[i - 1])
            else:
                q, ep[i], er[i] = self.solve(q, position[i], quaternion[i], null_cap=cap[i - 1])
            Q[i] = q
        band = 1e-9
        at_limit = (Q <= self.lo + band) | (Q >= self.hi - band)
        return IKResult(Q, ep, er, self.iterations, at_limit)
