"""Offscreen renders of a Design, for a person to watch.

Two renders, both in the Design's task scene:

  replay_frames(design, action, fps, size): the tool alone, moved by the simulation's ideal
      drive (the stage-1 replay of its action), through the task YAML's `render` camera.
  arm_frames(design, fps, size): the RM75-B arm holding the tool executes the Design
      (hot_core.execution.task_scene.execute_in_task, with the defaults
      hot_core.execution.execute_design uses), recorded at the video's frame rate. Each
      frame shows two views side by side: the whole arm (in profile, across its reach), and
      a close view of the contact between the tool and the scene's moving parts (the bolt,
      the nails, the balls), aimed at the task's render.lookat. Each view's azimuth is the
      candidate where, over frames spread through the execution, the most of those parts
      and of the tool is in sight (the arm, the tool and the scene all drawn, against each
      drawn alone: visible_fraction). The tool is drawn in the palette colour farthest from
      every other colour in the model.

write_animation(frames, path, fps) writes .gif, .mp4 (imageio's ffmpeg) or .png (a strip).

MuJoCo picks its GL backend when it is first imported: MUJOCO_GL=egl (set here unless the
user set one, and by the `hot` command line before anything imports MuJoCo) renders
without a display. Where no offscreen context can be made, RenderUnavailable says so.
"""
from __future__ import annotations

import math
import os
import sys
from pathlib import Path

# the backend MuJoCo reads when it is first imported; None: it was imported before this module
GL_BACKEND = None if "mujoco" in sys.modules else os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

FORMATS = (".gif", ".mp4", ".png")
# tool colours to choose from (RGB): saturated, and far from the greys of the arm
PALETTE = ((0.10, 0.45, 1.00), (1.00, 0.15, 0.65), (0.10, 0.85, 0.30), (0.00, 0.85, 0.90),
           (1.00, 0.50, 0.00), (0.60, 0.20, 1.00))
HIDDEN_GROUP = 5          # geoms moved here are not drawn (MjvOption.geomgroup[5] off)
PROBE_SIZE = (160, 120)   # pixels of the segmentation renders that choose a view
PROBE_FRAMES = 8          # frames, spread over the execution, that a view is judged on
AZIMUTH_STEP_DEG = 30.0   # candidate azimuths around the looked-at point
HEADLIGHT = (0.35, 0.55)   # ambient, diffuse of the arm render's headlight (MuJoCo's: 0.1, 0.4)
ARM_VIEW_ELEVATION_DEG = -20.0   # the whole-arm view looks down this much
CONTACT_ZOOM = 1.3        # the contact view's distance, in units of the task's render.distance


class RenderUnavailable(RuntimeError):
    """No offscreen OpenGL context (MUJOCO_GL names the backend: egl, osmesa, glfw)."""


def _renderer(model: mujoco.MjModel, width: int, height: int) -> mujoco.Renderer:
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as exc:   # MuJoCo raises its own and GL libraries' errors here
        backend = (f"MUJOCO_GL={GL_BACKEND!r}" if GL_BACKEND is not None else
                   f"MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} at the time MuJoCo was first imported")
        raise RenderUnavailable(f"cannot render offscreen with {backend} ({type(exc).__name__}: {exc}); "
                                "set MUJOCO_GL=egl (or osmesa) in the environment") from None


def _camera(lookat, distance: float, azimuth: float, elevation: float) -> mujoco.MjvCamera:
    cam = mujoco.MjvCamera()
    cam.lookat[:] = lookat
    cam.distance, cam.azimuth, cam.elevation = float(distance), float(azimuth), float(elevation)
    return cam


def _view(task_cfg: dict) -> dict:
    """The task YAML's render camera (hot_core/tasks/schema.py), with the defaults it had before."""
    view = task_cfg.get("render") or {}
    return {"lookat": [float(v) for v in view.get("lookat", [0.15, 0.0, -0.03])],
            "distance": float(view.get("distance", 0.35)), "azimuth": float(view.get("azimuth", 135.0)),
            "elevation": float(view.get("elevation", -25.0))}


def _options() -> mujoco.MjvOption:
    opt = mujoco.MjvOption()
    opt.geomgroup[3] = 1
    opt.geomgroup[HIDDEN_GROUP] = 0
    return opt


# ---------------------------------------------------------------- the tool alone (stage-1 replay)

def replay_frames(design, action, fps: int, size: tuple[int, int]):
    """(frames, Outcome): the Design's action replayed by the simulation's drive, a frame
    every 1/fps s of simulated time, through the task's render camera."""
    from hot_core.evaluate import replay
    out, tr, sim, tk = replay(design.task, design, action)
    m = sim.m
    d = mujoco.MjData(m)
    view = _view(tk.cfg)
    cam = _camera(view["lookat"], view["distance"], view["azimuth"], view["elevation"])
    opt = _options()
    w, h = size
    step = max(1, int(round(1.0 / (fps * sim.dt))))
    frames = []
    with _renderer(m, w, h) as r:
        for i in range(0, tr.qpos.shape[1], step):
            d.qpos[:] = tr.qpos[0, i]
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam, scene_option=opt)
            frames.append(r.render().copy())
    return frames, out


# ---------------------------------------------------------------- the arm executing the Design

def _geoms_of(model: mujoco.MjModel, bodies) -> np.ndarray:
    bodies = set(int(b) for b in bodies)
    return np.array([g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies], int)


def _parts(model: mujoco.MjModel) -> dict:
    """Geom ids: the tool's, the scene's moving parts' (bodies under a joint of the scene:
    what the tool works on), the arm's (everything else but the ground)."""
    from hot_core.arm.model import PREFIX
    from hot_core.execution.task_scene import SCENE_PREFIX
    tool = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, PREFIX + "tool")
    tool_bodies = [b for b in range(model.nbody) if b == tool or _has_ancestor(model, b, tool)]
    moving = [b for b in range(1, model.nbody) if model.body(b).name.startswith(SCENE_PREFIX)
              and _moves(model, b)]
    arm = [b for b in range(1, model.nbody) if model.body(b).name.startswith(PREFIX) and b not in tool_bodies]
    return {"tool": _geoms_of(model, tool_bodies), "objects": _geoms_of(model, moving), "arm": _geoms_of(model, arm)}


def _has_ancestor(model, body: int, ancestor: int) -> bool:
    while body > 0:
        body = int(model.body_parentid[body])
        if body == ancestor:
            return True
    return False


def _moves(model, body: int) -> bool:
    """The body or one of its ancestors has a joint (it is not welded to the world)."""
    while body > 0:
        if model.body_jntnum[body]:
            return True
        body = int(model.body_parentid[body])
    return False


def tool_colour(model: mujoco.MjModel, tool_geoms) -> tuple[float, float, float]:
    """The PALETTE colour farthest (RGB distance) from every visible geom's colour that is not the tool's."""
    tool = set(int(g) for g in tool_geoms)
    others = np.array([model.geom_rgba[g, :3] for g in range(model.ngeom)
                       if g not in tool and model.geom_rgba[g, 3] > 0])
    if not len(others):
        return PALETTE[0]
    return max(PALETTE, key=lambda c: float(np.min(np.linalg.norm(others - np.asarray(c), axis=1))))


def _paint(model: mujoco.MjModel, geoms, rgb) -> None:
    for g in geoms:
        # the handle a shade darker than the heads: the two read apart
        shade = 0.65 if model.geom(int(g)).name.endswith("/handle") else 1.0
        model.geom_rgba[g, :3] = np.asarray(rgb) * shade
        model.geom_rgba[g, 3] = 1.0


def visible_fraction(model, data, renderer, cam, opt, parts: dict) -> dict:
    """For the tool and the scene's moving parts: the share of the pixels each covers when
    drawn alone that it still covers with everything drawn (1: nothing hides it; None: out
    of the picture). One segmentation render with all geoms, one per part alone."""
    def pixels(shown=None):
        saved = model.geom_group.copy()
        if shown is not None:
            model.geom_group[:] = HIDDEN_GROUP
            model.geom_group[shown] = saved[shown]
        try:
            renderer.update_scene(data, camera=cam, scene_option=opt)
            seg = renderer.render()
        finally:
            model.geom_group[:] = saved
        ids = seg[..., 0]
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), ids, -1)
        return ids
    every = pixels()
    out = {}
    for name in ("tool", "objects"):
        geoms = parts[name]
        if not len(geoms):
            out[name] = None
            continue
        alone = np.isin(pixels(geoms), geoms).sum()
        out[name] = None if alone == 0 else float(np.isin(every, geoms).sum()) / float(alone)
    return out


def choose_azimuth(model, states, lookat, distance: float, elevation: float, candidates, parts: dict,
                   prefer: float | None = None) -> tuple[float, float]:
    """(azimuth, score) of the candidate that best keeps the tool and the scene's moving
    parts in sight over `states` (qpos rows): the mean over them of the smaller of the two
    visible fractions (a part out of the picture counts 0). Near-ties (within 0.02) go to
    the candidate closest to `prefer` (the task's own azimuth)."""
    data = mujoco.MjData(model)
    opt = _options()
    w, h = PROBE_SIZE
    scores = {}
    with _renderer(model, w, h) as r:
        r.enable_segmentation_rendering()
        for az in candidates:
            cam = _camera(lookat, distance, az, elevation)
            total = 0.0
            for q in states:
                data.qpos[:] = q
                mujoco.mj_forward(model, data)
                v = visible_fraction(model, data, r, cam, opt, parts)
                seen = [x or 0.0 for k, x in v.items() if len(parts[k])]
                total += min(seen) if seen else 0.0
            scores[float(az)] = total / max(1, len(states))
    best = max(scores.values())
    near = [az for az, s in scores.items() if s >= best - 0.02]

    def gap(az):
        return 0.0 if prefer is None else abs((az - prefer + 180.0) % 360.0 - 180.0)
    az = min(near, key=gap)
    return az, scores[az]


def _overview(model, states, parts, lookat, fovy_deg: float, aspect: float) -> tuple[np.ndarray, float]:
    """(centre, distance) of a view that holds the arm, the tool and the looked-at point in
    every state: the bounding sphere of their bodies' positions, fitted to the narrower
    field of view."""
    data = mujoco.MjData(model)
    bodies = sorted(set(int(model.geom_bodyid[g]) for g in np.concatenate([parts["arm"], parts["tool"]])))
    pts = [np.asarray(lookat, float)]
    for q in states:
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        pts.extend(data.xpos[bodies])
    pts = np.asarray(pts)
    centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    radius = float(np.linalg.norm(pts - centre, axis=1).max()) + 0.08   # the links' own thickness
    half = math.radians(fovy_deg) / 2.0
    half = min(half, math.atan(math.tan(half) * aspect))
    return centre, radius / math.sin(half)


def arm_frames(design, fps: int, size: tuple[int, int], base_pose=None, base_z: float | None = None):
    """(frames, summary): the RM75-B executing the Design in its task scene, a frame every
    1/fps s of execution time, the whole arm on the left and the contact on the right (see
    the module docstring). summary: the execution's JSON-ready result (success, milestones,
    reasons, ...; `refused` and no frames when it was refused) and the views chosen."""
    from hot_core.execution.task_scene import execute_in_task
    from hot_core.tasks import load_task
    out = execute_in_task(None, design, base_pose=base_pose, base_z=base_z, keep=True,
                          record_interval_s=1.0 / fps)
    observer = out.pop("observer", None)
    out.pop("report", None)
    if out.get("refused"):
        return [], out
    model, states = observer.model, np.asarray(observer.recorded_qpos)
    parts = _parts(model)
    _paint(model, parts["tool"], tool_colour(model, parts["tool"]))
    # a brighter headlight than MuJoCo's default: the arm's links stay grey, not black, away
    # from the scene's spot light
    model.vis.headlight.ambient[:] = HEADLIGHT[0]
    model.vis.headlight.diffuse[:] = HEADLIGHT[1]
    view = _view(load_task(design.task).cfg)
    w, h = size
    pw = max(1, w // 2)
    probes = states[np.linspace(0, len(states) - 1, min(PROBE_FRAMES, len(states))).astype(int)]
    around = [(view["azimuth"] + k * AZIMUTH_STEP_DEG) % 360.0 for k in range(int(360 / AZIMUTH_STEP_DEG))]
    close_d = CONTACT_ZOOM * view["distance"]
    close_az, close_score = choose_azimuth(model, probes, view["lookat"], close_d, view["elevation"], around, parts,
                                           prefer=view["azimuth"])
    centre, wide_d = _overview(model, probes, parts, view["lookat"], float(model.vis.global_.fovy), pw / h)
    wide_el = ARM_VIEW_ELEVATION_DEG
    # the arm in profile: looking across its reach (base to the looked-at point), from the
    # side the contact view looks from
    reach = np.asarray(view["lookat"], float) - np.asarray(out["base"]["pos"], float)
    reach_az = math.degrees(math.atan2(reach[1], reach[0]))
    profile = min(((reach_az + 90.0) % 360.0, (reach_az - 90.0) % 360.0),
                  key=lambda a: abs((a - close_az + 180.0) % 360.0 - 180.0))
    wide_az, wide_score = choose_azimuth(model, probes, centre, wide_d, wide_el,
                                         [(profile + k * AZIMUTH_STEP_DEG) % 360.0 for k in range(-2, 3)], parts,
                                         prefer=profile)
    cams = [_camera(centre, wide_d, wide_az, wide_el), _camera(view["lookat"], close_d, close_az, view["elevation"])]
    out["views"] = {
        "arm": {"lookat": [round(float(v), 4) for v in centre], "distance": round(wide_d, 4), "azimuth": round(wide_az, 1),
                "elevation": wide_el, "in_sight": round(wide_score, 3)},
        "contact": {"lookat": view["lookat"], "distance": round(close_d, 4), "azimuth": round(close_az, 1),
                    "elevation": view["elevation"], "in_sight": round(close_score, 3)}}
    data = mujoco.MjData(model)
    opt = _options()
    frames = []
    with _renderer(model, pw, h) as r:
        for q in states:
            data.qpos[:] = q
            mujoco.mj_forward(model, data)
            panels = []
            for cam in cams:
                r.update_scene(data, camera=cam, scene_option=opt)
                panels.append(r.render().copy())
            frames.append(np.concatenate(panels, axis=1))
    return frames, out


# ---------------------------------------------------------------- files

def write_animation(frames, path, fps: int, strip_frames: int = 8) -> Path:
    """frames (H, W, 3 uint8) as an animated .gif, an .mp4 or a .png strip of strip_frames frames."""
    import imageio.v2 as imageio
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: unsupported format {suffix!r}; use {', '.join(FORMATS)}")
    if not frames:
        raise ValueError(f"{path}: no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".png":
        idx = np.linspace(0, len(frames) - 1, max(2, strip_frames)).astype(int)
        imageio.imwrite(path, np.concatenate([frames[i] for i in idx], axis=1))
    elif suffix == ".gif":
        imageio.mimsave(path, frames, duration=1.0 / fps, loop=0)
    else:
        # H.264 in yuv420p needs even sides: an odd row or column is cropped (the default
        # macro_block_size would rescale to multiples of 16 instead, with a warning)
        h, w = (frames[0].shape[0] // 2) * 2, (frames[0].shape[1] // 2) * 2
        if min(h, w) < 2:
            raise ValueError(f"{path}: frames of {frames[0].shape[1]}x{frames[0].shape[0]} are too small for MP4")
        try:
            imageio.mimsave(path, [f[:h, :w] for f in frames], fps=fps, macro_block_size=1)
        except Exception as exc:  # imageio needs its ffmpeg plugin (imageio-ffmpeg) for MP4
            raise ValueError(f"cannot write MP4 ({exc}); write a .gif or .png instead") from None
    return path
