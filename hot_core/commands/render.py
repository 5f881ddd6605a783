"""`hot render DESIGN [--arm] [--out FILE]`: watch a Design in its task scene, rendered
offscreen as an animation (.gif, .mp4) or a strip of frames (.png) by hot_core.render.

Without --arm: the tool alone, its action replayed by the simulation's drive. With --arm:
the RM75-B holding the tool executes the Design (as `hot execute` does), seen whole beside
a close view of the tool-scene contact. A Design without an action is evaluated first."""
from __future__ import annotations

import json
import sys
from pathlib import Path

from hot_core.arguments import (DESIGN_HELP, add_force, default_output, design_argument, positive_int, size,
                                     writable)


def register(sub):
    p = sub.add_parser("render", help="render a Design in its task scene offscreen (GIF, MP4 or a PNG frame strip)")
    p.add_argument("design", help=DESIGN_HELP + " (without an action it is evaluated first)")
    p.add_argument("--arm", action="store_true",
                   help="the RM75-B arm holding the tool executes the Design (default: the tool alone, replayed)")
    p.add_argument("--out", metavar="FILE", help="output file: .gif, .mp4 or .png (a strip of frames); default: "
                                                 "beside the Design, NAME.replay.mp4 or NAME.arm.mp4 with --arm")
    add_force(p)
    p.add_argument("--fps", type=positive_int, default=25, help="frames per second of simulated time (default 25)")
    p.add_argument("--frames", type=positive_int, default=8, help="frames in a .png strip (default 8)")
    p.add_argument("--size", type=size, default=None, metavar="WIDTHxHEIGHT",
                   help="frame size in pixels (default 480x360; with --arm 960x400, two views side by side)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: the file, its frames, the outcome and (with --arm) the views chosen")
    p.set_defaults(func=run)


def run(args):
    from hot_core.render import FORMATS, RenderUnavailable
    out = args.out or default_output(args.design, "arm" if args.arm else "replay", ".mp4")
    if Path(out).suffix.lower() not in FORMATS:
        raise ValueError(f"--out {out}: unsupported format; use {', '.join(FORMATS)}")
    design = design_argument(args.design)
    out = writable(out, args.force)
    try:
        return _render(args, design, out)
    except RenderUnavailable as exc:   # the machine's GL setup: a configuration error
        print(f"hot: error: {exc}", file=sys.stderr)
        return 2


def _render(args, design, out):
    from hot_core.render import arm_frames, replay_frames, write_animation
    if args.arm:
        frames, summary = arm_frames(design, args.fps, args.size or (960, 400))
        if summary.get("refused"):
            raise ValueError(f"{args.design}: the arm refused the design ({summary.get('reason')}): "
                             f"{summary.get('message')}")
        write_animation(frames, out, args.fps, args.frames)
        result = {"out": str(out), "frames": len(frames), "arm": True,
                  **{k: summary.get(k) for k in ("success", "milestones", "milestones_total", "reasons", "views")}}
        verdict = (f"executed by the arm: success {result['success']}, "
                   f"{result['milestones']}/{result['milestones_total']} milestones")
    else:
        if not design.action:
            from hot_core.commands.evaluate import attach
            from hot_core.evaluate import evaluate
            ev = evaluate(design.task, design)
            attach(design, ev)
            if not design.action:
                raise ValueError(f"{args.design}: the evaluation produced no action ({design.evaluation.get('reason')})")
        frames, outcome = replay_frames(design, design.action, args.fps, args.size or (480, 360))
        write_animation(frames, out, args.fps, args.frames)
        result = {"out": str(out), "frames": len(frames), "arm": False, "success": bool(outcome.success),
                  "milestones": int(outcome.milestones), "reasons": [outcome.reason] if outcome.reason else []}
        verdict = f"replayed: {result['milestones']} milestones, success {result['success']}"
    if args.json:
        print(json.dumps(result))
    else:
        reasons = result.get("reasons") or []
        print(f"{out}: {len(frames)} frames; {verdict}" + (f" ({'; '.join(reasons)})" if reasons else ""))
    return 0
