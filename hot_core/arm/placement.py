"""Where the arm base stands in the task world so that a trajectory is within reach."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hot_core.arm.config import ArmConfig
from hot_core.arm.errors import UnreachableError
from hot_core.arm.model import ToolMount
from hot_core.rotations import quat_to_mat


@dataclass(frozen=True)
class BasePlacement:
    pos: np.ndarray        # (3,) world position of the base frame (on the mounting surface)
    quat: np.ndarray       # (4,) world orientation: a turn about world Z only
    yaw: float             # rad
    shoulder_wrist_m: tuple  # (min, max) shoulder-to-wrist-centre distance along the path
    auto: bool

    def as_dict(self) -> dict:
        return {"pos": self.pos.tolist(), "quat": self.quat.tolist(), "yaw_rad": self.yaw,
                "shoulder_wrist_min_m": self.shoulder_wrist_m[0],
                "shoulder_wrist_max_m": self.shoulder_wrist_m[1], "auto": self.auto}


def wrist_centres(position: np.ndarray, quaternion: np.ndarray, mount: ToolMount, cfg: ArmConfig) -> np.ndarray:
    """Centres of the spherical wrist (joints 5-7 meet there) for handle poses."""
    p_f, q_f = mount.handle_to_flange(position, quaternion)
    z_f = quat_to_mat(q_f)[..., :, 2]
    return p_f - float(cfg.mdh[6, 2]) * z_f


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])


def _distances(w: np.ndarray, shoulder: np.ndarray) -> np.ndarray:
    return np.linalg.norm(w - shoulder, axis=-1)


def place_base(position: np.ndarray, quaternion: np.ndarray, mount: ToolMount, cfg: ArmConfig,
               base_pose: tuple | None = None, base_z: float | None = None) -> BasePlacement:
    """The preferred base placement (see base_candidates)."""
    return base_candidates(position, quaternion, mount, cfg, base_pose, base_z)[0]


def base_candidates(position: np.ndarray, quaternion: np.ndarray, mount: ToolMount, cfg: ArmConfig,
                    base_pose: tuple | None = None, base_z: float | None = None) -> list[BasePlacement]:
    """Base placements to try, best first (or just the given `base_pose` =
    (pos, yaw_rad), checked). Raises UnreachableError if the path's wrist
    centres cannot all be within the shoulder's reach from any of them.

    base_z: the height of the surface the arm stands on (a table or the
    scene's ground); the placement then only chooses where on it. Default
    from config (base_placement.base_z_m; null: free height).

    Rule (config/arm.yaml base_placement): stand the arm on the side the
    gripper comes from (the mean horizontal direction from handle to wrist
    centre), with the wrist centroid `wrist_distance_m` from the shoulder and
    `wrist_below_shoulder_m` below it; joint 1 faces the centroid. That comes
    first if it leaves `comfort_margin_m` to both reach bounds. Then come the
    best of a grid over azimuth, distance and height (unless given), ranked
    by that margin, one per azimuth, keeping the base `base_clearance_m` away
    from the handle's path: reach alone does not promise dexterity (a
    singular wrist, a joint limit), so planning tries them in turn.
    """
    bp = cfg.base_placement
    d1 = float(cfg.mdh[0, 2])
    dmin, dmax = float(bp["shoulder_wrist_min_m"]), float(bp["shoulder_wrist_max_m"])
    w = wrist_centres(position, quaternion, mount, cfg)
    if base_pose is not None:
        pos = np.asarray(base_pose[0], float)
        yaw = float(base_pose[1])
        dist = _distances(w, pos + [0.0, 0.0, d1])
        out = BasePlacement(pos, _yaw_quat(yaw), yaw, (float(dist.min()), float(dist.max())), False)
        _check(dist, dmin, dmax, out)
        return [out]
    wc = w.mean(axis=0)
    u = (w - position).mean(axis=0)[:2]
    if np.linalg.norm(u) < 1e-3:
        az = np.radians(float(bp["fallback_azimuth_deg"]))
        u = np.array([np.cos(az), np.sin(az)])
    u = u / np.linalg.norm(u)
    reach = float(bp["wrist_distance_m"])
    drop = float(bp["wrist_below_shoulder_m"])
    if base_z is None and bp.get("base_z_m") is not None:
        base_z = float(bp["base_z_m"])
    if base_z is not None:
        drop = base_z + d1 - wc[2]          # the shoulder height is given

    def placed(shoulder, uu):
        dist = _distances(w, shoulder)
        yaw = float(np.arctan2(-uu[1], -uu[0]))
        return BasePlacement(shoulder - [0.0, 0.0, d1], _yaw_quat(yaw), yaw,
                             (float(dist.min()), float(dist.max())), True), dist

    default, dist0 = placed(np.array([wc[0], wc[1], wc[2] + drop]) + np.r_[u, 0.0] * np.sqrt(max(reach ** 2 - drop ** 2, 0.0)), u)
    margin0 = min(dist0.min() - dmin, dmax - dist0.max())
    # the grid, on a subsample of the path
    ws = w[:: max(1, len(w) // 64)]
    hs = position[:: max(1, len(position) // 64), :2]
    offs = np.radians(np.asarray(bp["search_azimuth_offsets_deg"], float))
    heights = np.array([drop]) if base_z is not None else np.linspace(-0.3, 0.3, 9)
    r_hs = np.linspace(0.0, dmax, 12)
    cands, dirs, az_of = [], [], []
    for a, off in enumerate(offs):
        c, s_ = np.cos(off), np.sin(off)
        uu = np.array([c * u[0] - s_ * u[1], s_ * u[0] + c * u[1]])
        for dz in heights:
            for r_h in r_hs:
                cands.append([wc[0] + uu[0] * r_h, wc[1] + uu[1] * r_h, wc[2] + dz])
                dirs.append(uu)
                az_of.append(a)
    cands = np.asarray(cands)
    dists = np.linalg.norm(ws[None, :, :] - cands[:, None, :], axis=-1)
    score = np.minimum(dists.min(1) - dmin, dmax - dists.max(1))
    # the arm stands beside the work, not under it
    horiz = np.linalg.norm(hs[None, :, :] - cands[:, None, :2], axis=-1).min(1)
    score = np.where(horiz >= float(bp["base_clearance_m"]), score, -np.inf)
    out = []
    if margin0 >= float(bp["comfort_margin_m"]):
        out.append(default)
    seen = set()
    for k in np.argsort(-score):
        if not np.isfinite(score[k]) or score[k] <= 0 or len(out) >= int(bp["max_candidates"]):
            break
        if az_of[k] in seen:
            continue
        seen.add(az_of[k])
        cand, dist = placed(cands[k], dirs[k])
        if dist.min() >= dmin and dist.max() <= dmax:
            out.append(cand)
    if margin0 >= 0 and not any(c is default for c in out):
        out.append(default)
    if not out:
        _check(dist0, dmin, dmax, default)      # raises, naming the worst pose
    return out


def _check(dist: np.ndarray, dmin: float, dmax: float, placement: BasePlacement) -> None:
    if dist.max() > dmax:
        i = int(np.argmax(dist))
        raise UnreachableError(f"handle pose {i} puts the wrist {dist[i]:.3f} m from the shoulder; the RM75-B "
                               f"reaches {dmax:.3f} m (base at {np.round(placement.pos, 3).tolist()})", index=i)
    if dist.min() < dmin:
        i = int(np.argmin(dist))
        raise UnreachableError(f"handle pose {i} puts the wrist {dist[i]:.3f} m from the shoulder, closer than "
                               f"the {dmin:.3f} m the elbow can fold to (base at "
                               f"{np.round(placement.pos, 3).tolist()})", index=i)
