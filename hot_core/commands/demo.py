"""`hot demo`: the main job on embedded defaults (config/demo.yaml).

Designs a tool for the demo task from scratch (calibration, then BASS-guided
search with real MuJoCo evaluations), then writes the best Design, its STL
and the milestone plot into the output folder, checks it on the arm, and leaves a
video of the arm using the tool (arm.mp4). Each step calls the library
(hot_core.run, hot_core.shape, hot_core.arm, hot_core.render) directly.

A fresh demo (no run in OUT/run yet) does not write over the outputs of another one
unless --force is given; an interrupted demo continues and rewrites its own.
"""
import json
import sys
import time
from pathlib import Path

import yaml

from hot_core.arguments import add_force, writable


def register(sub):
    p = sub.add_parser("demo", help="design a tool from scratch on embedded defaults (what `make demo` runs)")
    p.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    p.add_argument("--config", default=None, help="demo settings YAML (default: config/demo.yaml)")
    add_force(p)
    p.set_defaults(func=run)

# what the demo writes into OUT (besides its run folder, OUT/run)
OUTPUTS = ("design_summary.json", "best_design.json", "best_design.stl", "milestones.png", "execution_report.json",
           "arm.mp4", "arm.gif")
VIDEO_FPS, VIDEO_SIZE = 25, (960, 400)   # the arm video: frames per second, pixels (two views side by side)


def _step(title):
    print(f"\n== {title}", flush=True)


def _settings(path: Path) -> dict:
    from hot_core.errors import ConfigError
    cfg = yaml.safe_load(path.read_text()) or {}
    for key, kind in (("task", str), ("workers", int), ("budget", int), ("calibration", int), ("seed", int)):
        if not isinstance(cfg.get(key), kind) or isinstance(cfg.get(key), bool):
            raise ConfigError(path, key, f"missing or not a {kind.__name__}")
    for key, low in (("workers", 0), ("budget", 1), ("calibration", 0), ("seed", 0)):
        if cfg[key] < low:
            raise ConfigError(path, key, f"must be at least {low}, got {cfg[key]}")
    return cfg


def run(args):
    from hot_core import config_dir
    from hot_core.design import Design
    from hot_core.run import DesignRun, plot_run
    from hot_core.run.store import store_path
    from hot_core.shape.export import as_shape, export_stl

    import signal
    from hot_core.commands.design import _interrupt
    signal.signal(signal.SIGTERM, _interrupt)   # a kill ends the run like Ctrl-C: resumable
    cfg_path = Path(args.config) if args.config else config_dir() / "demo.yaml"
    cfg = _settings(cfg_path)
    out = Path(args.out)
    run_dir = out / "run"
    t0 = time.time()
    _step(f"designing a {cfg['task']} tool from scratch ({cfg['workers']} workers, budget {cfg['budget']})")
    if store_path(run_dir).exists():   # a demo that was interrupted continues where it stopped
        dr = DesignRun.resume(run_dir, workers=cfg["workers"])
    else:
        for name in OUTPUTS:   # another demo's outputs are not written over
            writable(out / name, args.force)
        out.mkdir(parents=True, exist_ok=True)
        dr = DesignRun.create(cfg["task"], run_dir, budget=cfg["budget"], workers=cfg["workers"], seed=cfg["seed"],
                              calibration=cfg["calibration"])
    summary = dr.run()
    (out / "design_summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    if summary["status"] == "interrupted":
        print(f"hot demo: interrupted; `hot demo --out {out}` continues the run in {run_dir}", file=sys.stderr)
        return 130
    if not summary.get("best_design"):
        print(f"hot demo: the design run produced no design ({summary['status']}); see {run_dir}", file=sys.stderr)
        return 1
    final = out / "best_design.json"
    tool = (summary.get("stage2") or {}).get("tool")
    # the demo's tool: the refined one where stage 2 kept one (its Design names the stage-1
    # design it came from), else the search's best
    final.write_text(Path(tool["design"] if tool else summary["best_design"]).read_text())
    print(f"evaluations: {summary['evaluations']}, first success at: {summary['first_success_index']}, "
          f"successes: {summary['successes']}, wall: {summary['wall_seconds']} s")
    if tool:
        print(f"stage 2: refined from evaluation {summary['first_success_index']}'s tool: loss "
              f"{tool['loss_before']:.4g} -> {tool['loss_after']:.4g} ({tool['loss_change_percent']:+.2f} %), "
              f"DR {tool['dr_percent']:.2f} %, certified, kept by the arm")
    elif summary.get("stage2"):
        st2 = summary["stage2"]
        why = "; ".join(x["why_not"] for x in st2.get("refined") or [] if x.get("why_not")) or st2.get("status")
        print(f"stage 2: no refined tool kept ({why}); the stage-1 tool stands")

    _step("printable mesh")
    design = Design.from_json(final)
    stl = export_stl(as_shape(design), out / "best_design.stl").as_dict()
    print(f"{stl['path']}: {stl['triangles']} triangles, watertight {stl['watertight']}, solids {stl['bodies']}")
    _step("milestone plot")
    print(plot_run(run_dir, out / "milestones.png"))
    if summary["first_success_index"] is not None and cfg.get("execute_on_arm", True):
        _step("executing the best design on the RM75-B in the task scene (MuJoCo)")
        execute_on_arm(design, out, str(final))
        _step("video of the arm using the tool")
        render_arm(design, out)
    ok = summary["first_success_index"] is not None
    kind = "refined, certified, arm-verified tool" if tool else "certified, arm-verified stage-1 tool"
    print(f"\n{'SUCCESS: a ' + kind if ok else 'NO SUCCESS'}: {final} ({time.time() - t0:.0f} s); outputs in {out}/")
    return 0 if ok else 1


def execute_on_arm(design, out, where: str = "design") -> dict:
    """The demo's last step: the Design executed by the arm in its task scene; the report is
    written to out/execution_report.json and summarized on stdout."""
    from hot_core.execution import execute_design
    r = execute_design(design.to_dict(), task_scene=True, where=where)
    r.pop("report", None)
    (Path(out) / "execution_report.json").write_text(json.dumps(r, default=float) + "\n")
    if r["refused"]:
        print(f"arm execution refused ({r.get('reason')}): {r.get('message')}")
    else:
        print(f"arm execution: success={r['success']} milestones={r['milestones']}/{r['milestones_total']} "
              f"tracking_rms={1000 * r['tracking_rms_m']:.2f} mm limit_violations={r['limit_violations']} "
              f"slowed_by={r['time_stretch']:.2f}x")
        from hot_core.commands.execute import print_mount
        print_mount(r.get("mount") or {})
        for why in r.get("reasons") or []:
            print(f"  {why}")
    return r


def render_arm(design, out) -> Path | None:
    """The arm executing the Design in its task scene, as a video (hot_core.render): out/arm.mp4,
    or out/arm.gif where imageio has no ffmpeg. A machine that cannot render offscreen gets a
    note instead, and the demo goes on."""
    from hot_core.render import RenderUnavailable, arm_frames, write_animation
    try:
        frames, summary = arm_frames(design, VIDEO_FPS, VIDEO_SIZE)
    except RenderUnavailable as exc:
        print(f"no video: {exc}")
        return None
    if not frames:
        print(f"no video: the arm refused the design ({summary.get('reason')}): {summary.get('message')}")
        return None
    try:
        path = write_animation(frames, Path(out) / "arm.mp4", VIDEO_FPS)
    except ValueError as exc:   # no ffmpeg for imageio: a GIF needs none
        print(f"{exc}; writing a GIF")
        path = write_animation(frames, Path(out) / "arm.gif", VIDEO_FPS)
    print(f"{path}: {len(frames)} frames at {VIDEO_FPS} fps, the whole arm beside the contact")
    return path
