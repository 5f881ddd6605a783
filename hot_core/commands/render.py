"""`hot render DESIGN --out FILE`: replay a Design's action in its task scene and
write an animation (.gif, .mp4) or a strip of frames (.png), rendered offscreen."""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def register(sub):
    p = sub.add_parser("render", help="render a Design's rollout offscreen (GIF, MP4 or a PNG frame strip)")
    p.add_argument("design", help="Design JSON file (with an action; without one it is evaluated first)")
    p.add_argument("--out", required=True, help="output file: .gif, .mp4 or .png (strip of frames)")
    p.add_argument("--fps", type=int, default=25)
    p.add_argument("--frames", type=int, default=8, help="frames in a .png strip")
    p.add_argument("--size", default="480x360", help="WIDTHxHEIGHT")
    p.set_defaults(func=run)


def render_frames(task: str, design, action, fps: int, size: tuple[int, int], every_frame: bool = True):
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco
    from hot_core.evaluate import replay
    out, tr, sim, tk = replay(task, design, action)
    m = sim.m
    d = mujoco.MjData(m)
    cam = mujoco.MjvCamera()
    view = tk.cfg.get("render", {})
    cam.lookat[:] = view.get("lookat", [0.15, 0.0, -0.03])
    cam.distance = float(view.get("distance", 0.35))
    cam.azimuth = float(view.get("azimuth", 135.0))
    cam.elevation = float(view.get("elevation", -25.0))
    opt = mujoco.MjvOption()
    opt.geomgroup[3] = 1
    w, h = size
    m.vis.global_.offwidth = max(m.vis.global_.offwidth, w)
    m.vis.global_.offheight = max(m.vis.global_.offheight, h)
    step = max(1, int(round(1.0 / (fps * sim.dt))))
    frames = []
    with mujoco.Renderer(m, height=h, width=w) as r:
        for i in range(0, tr.qpos.shape[1], step):
            d.qpos[:] = tr.qpos[0, i]
            mujoco.mj_forward(m, d)
            r.update_scene(d, camera=cam, scene_option=opt)
            frames.append(r.render().copy())
    return frames, out


def run(args):
    from hot_core.design import Design
    design = Design.from_json(args.design)
    action = design.action
    if not action:
        from hot_core.commands.evaluate import attach
        from hot_core.evaluate import evaluate
        ev = evaluate(design.task, design)
        attach(design, ev)
        action = design.action
        if not action:
            raise ValueError(f"{args.design}: the evaluation produced no action ({design.evaluation.get('reason')})")
    w, h = (int(v) for v in args.size.lower().split("x"))
    frames, outcome = render_frames(design.task, design, action, args.fps, (w, h))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    import imageio.v2 as imageio
    suffix = out.suffix.lower()
    if suffix == ".png":
        idx = np.linspace(0, len(frames) - 1, max(2, args.frames)).astype(int)
        imageio.imwrite(out, np.concatenate([frames[i] for i in idx], axis=1))
    elif suffix == ".gif":
        imageio.mimsave(out, frames, duration=1.0 / args.fps, loop=0)
    elif suffix == ".mp4":
        try:
            imageio.mimsave(out, frames, fps=args.fps)
        except Exception as exc:  # imageio needs its ffmpeg plugin for MP4
            raise ValueError(f"cannot write MP4 ({exc}); write a .gif or .png instead") from None
    else:
        raise ValueError(f"--out: unsupported format {suffix!r}; use .gif, .mp4 or .png")
    print(f"{out}: {len(frames)} frames; replayed: {outcome.milestones} milestones, success {outcome.success}")
    return 0
