"""`hot demo`: the main job on embedded defaults (config/demo.yaml).

Designs a tool for the demo task from scratch (calibration, then BASS-guided
search with real MuJoCo evaluations), then writes the best Design, its STL
and the milestone plot into the output folder, and checks it on the arm.
"""
import json
import sys
import time
from pathlib import Path

import yaml


def register(sub):
    p = sub.add_parser("demo", help="design a tool from scratch on embedded defaults (what `make demo` runs)")
    p.add_argument("--out", default="demo_out", help="output folder (default: demo_out)")
    p.add_argument("--config", default=None, help="demo settings YAML (default: config/demo.yaml)")
    p.set_defaults(func=run)


def _step(title):
    print(f"\n== {title}", flush=True)


def run(args):
    from hot_core import config_dir
    from hot_core.cli import main as hot

    cfg_path = Path(args.config) if args.config else config_dir() / "demo.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    out = Path(args.out)
    run_dir = out / "run"
    t0 = time.time()
    _step(f"designing a {cfg['task']} tool from scratch ({cfg['workers']} workers, budget {cfg['budget']})")
    if (run_dir / "run.sqlite").exists():   # a demo that was interrupted continues where it stopped
        argv = ["design", "--resume", str(run_dir), "--json"]
    else:
        argv = ["design", cfg["task"], "--budget", str(cfg["budget"]), "--workers", str(cfg["workers"]),
                "--seed", str(cfg["seed"]), "--calibration", str(cfg["calibration"]), "--out", str(run_dir), "--json"]
    summary_path = out / "design_summary.json"
    out.mkdir(parents=True, exist_ok=True)
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = hot(argv)
    text = buf.getvalue().strip()
    summary = json.loads(text.splitlines()[-1]) if text else {}
    summary_path.write_text(json.dumps(summary, indent=1) + "\n")
    if rc != 0 or not summary.get("best_design"):
        print(f"hot demo: the design run failed (exit {rc}); see {run_dir}", file=sys.stderr)
        return rc or 1
    best = Path(summary["best_design"])
    final = out / "best_design.json"
    final.write_text(best.read_text())
    print(f"evaluations: {summary.get('evaluations')}, first success at: {summary.get('first_success_index')}, "
          f"successes: {summary.get('successes')}, wall: {summary.get('wall_seconds')} s")

    _step("printable mesh")
    hot(["export", str(final), "--stl", str(out / "best_design.stl")])
    _step("milestone plot")
    hot(["plot", str(run_dir), "--out", str(out / "milestones.png")])
    if summary.get("first_success_index") is not None and cfg.get("execute_on_arm", True):
        _step("executing the best design on the RM75-B in the task scene (MuJoCo)")
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            hot(["execute", str(final), "--task-scene", "--json"])
        report = buf.getvalue().strip()
        (out / "execution_report.json").write_text(report + "\n")
        try:
            r = json.loads(report.splitlines()[-1])
            if r.get("refused"):
                print(f"arm execution refused ({r.get('reason')}): {r.get('message')}")
            else:
                print(f"arm execution: success={r.get('success')} milestones={r.get('milestones')}/"
                      f"{r.get('milestones_total')} tracking_rms={1000 * r.get('tracking_rms_m', float('nan')):.2f} mm "
                      f"limit_violations={r.get('limit_violations')} slowed_by={r.get('time_stretch', float('nan')):.2f}x")
                for why in r.get("reasons") or []:
                    print(f"  {why}")
        except (ValueError, IndexError, TypeError):
            print("arm execution: no report")
    ok = summary.get("first_success_index") is not None
    print(f"\n{'SUCCESS' if ok else 'NO SUCCESS'}: {final} ({time.time() - t0:.0f} s); outputs in {out}/")
    return 0 if ok else 1
