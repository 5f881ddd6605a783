"""`hot bench arm-tasks`: does a designed action still achieve its task when the
RM75-B, not the ideal drive, moves the tool?

For each task and seed: stage 1 optimizes the reference tool's action (the
task's own optimizer and seed), and a successful action is executed by the arm
in the task scene (hot_core.execution.task_scene.execute_in_task). Reported per task:
how many actions succeeded in simulation, how many of those kept success under
the arm (the rate this bench is for), and the medians of the arm's time
stretch, tracking error and planning time, with the reasons of the failures, and
the peak tool-scene contact force under the arm against stage 1's: the net force
(what the hand holding the tool pushes the scene with) averaged over
task_scene.force_window_s, and, for comparison, its single-step peak and the
contact points' normal forces added up (hot_core.execution.task_scene.force_figures).
"""
import argparse
import json
import statistics
import sys
from collections import Counter
from concurrent.futures import ProcessPoolExecutor

from hot_core.arguments import positive_int

def register(sub):
    p = sub.add_parser("arm-tasks", help="success kept under RM75-B execution in the task scene, over seeds")
    p.add_argument("--tasks", nargs="+", default=None, metavar="TASK",
                   help="tasks to run (default: every task with a reference tool on the task path)")
    p.add_argument("--seeds", type=positive_int, default=6, help="stage-1 seeds per task (0 .. N-1)")
    p.add_argument("--workers", type=positive_int, default=2, help="processes (one case each)")
    p.add_argument("--also-at", nargs="+", default=[], metavar="STEP", type=_step,
                   help="execute every stage-1 success again at these steps (sim, certify or seconds, "
                        "config/arm.yaml task_scene.timestep): is the arm's verdict the same at each?")
    p.add_argument("--also-accel", nargs="+", default=[], metavar="SCALE", type=_scale,
                   help="execute every stage-1 success again with the arm's joint acceleration and jerk limits "
                        "scaled (config/arm.yaml joints: [EST] figures), e.g. 0.5: does the verdict hold?")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def _scale(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = -1.0
    if not v > 0:
        raise argparse.ArgumentTypeError(f"a scale is a positive number, not {text!r}")
    return v


def accel_scaled(cfg, scale: float):
    """The arm's config with its joint acceleration and jerk limits times `scale`."""
    j = cfg.raw["joints"]
    return cfg.with_overrides({"joints": {
        "acceleration_limit_rad_s2": [float(a) * scale for a in j["acceleration_limit_rad_s2"]],
        "jerk_limit_rad_s3": [float(a) * scale for a in j["jerk_limit_rad_s3"]]}})


def _step(text: str):
    from hot_core.execution.wrist import TIMESTEPS
    if text in TIMESTEPS:
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"a step is sim, certify or seconds, not {text!r}") from None


def one_case(task: str, seed: int, also_at: tuple = (), also_accel: tuple = ()) -> dict:
    from hot_core.evaluate import evaluate
    from hot_core.execution.task_scene import execute_in_task
    from hot_core.tasks import load_task
    reference = load_task(task).reference_design
    ev = evaluate(task, reference(), seed=seed)
    row = {"task": task, "seed": seed, "ideal_success": bool(ev.success), "stage1_core_s": ev.core_seconds}
    if not ev.success:
        return row
    d = reference()
    d.action = {"values": ev.action["values"]}
    r = execute_in_task(task, d)
    row.update({k: r.get(k) for k in ("success", "refused", "task_success", "milestones", "milestones_total",
                                      "time_stretch", "tracking_rms_m", "tracking_max_m", "limit_violations",
                                      "plan_seconds", "plan_cpu_seconds", "timestep_s")})
    row["reasons"] = list(r.get("reasons") or ([r.get("message")] if r.get("refused") else []))
    if not r.get("refused"):
        s1, ua = r.get("stage1") or {}, r.get("under_arm") or {}
        row.update(stage1_peak_force_n=s1.get("peak_contact_force_n"), arm_peak_force_n=ua.get("peak_contact_force_n"),
                   force_ratio=r.get("force_ratio"), force_ratio_in_path=r.get("force_ratio_in_path"),
                   force_ratio_step=r.get("force_ratio_step"), normal_force_sum_ratio=r.get("normal_force_sum_ratio"),
                   arm_peak_force_t_s=ua.get("peak_contact_force_t_s"),
                   path_end_s=(r["duration_s"] - r["stop_duration_s"]) if r.get("duration_s") is not None else None,
                   stage1_setpoint_error_max_m=s1.get("setpoint_error_max_m"),
                   arm_setpoint_error_max_m=ua.get("setpoint_error_max_m"),
                   tool_path_error_rms_m=ua.get("tool_path_error_rms_m"),
                   tool_path_error_max_m=ua.get("tool_path_error_max_m"),
                   arm_scene_overlaps=int(r["arm_scene_clearance"]["overlap_samples"]),
                   wrist_force_max_n=(r.get("wrist") or {}).get("force_max_n"))
    else:
        row["arm_scene_overlaps"] = 0
    if also_at:
        # the same action, the arm's verdict at other steps (a kept success that one of them
        # loses lies near a milestone's threshold)
        from hot_core.arm.config import load_arm_config
        base = load_arm_config()
        row["also_at"] = {}
        for step in also_at:
            other = execute_in_task(task, d, cfg=base.with_overrides({"task_scene": {"timestep": step}}))
            row["also_at"][str(step)] = {"timestep_s": other.get("timestep_s"), "success": bool(other.get("success")),
                                         "reasons": list(other.get("reasons") or [])}
    if also_accel:
        # the same action under an arm whose [EST] acceleration and jerk limits are scaled: stage 1's
        # envelope stays the 1x arm's, so a lower limit makes the arm slower than the design
        from hot_core.arm.config import load_arm_config
        base = load_arm_config()
        row["also_accel"] = {}
        for scale in also_accel:
            other = execute_in_task(task, d, cfg=accel_scaled(base, scale))
            row["also_accel"][f"{scale:g}"] = {"success": bool(other.get("success")),
                                               "time_stretch": other.get("time_stretch"),
                                               "reasons": list(other.get("reasons") or [])}
    return row


def _summary(task: str, rows: list) -> dict:
    ideal = [r for r in rows if r["ideal_success"]]
    ran = [r for r in ideal if not r.get("refused")]
    kept = [r for r in ideal if r.get("success")]

    def vals(key):
        return [r[key] for r in ran if r.get(key) is not None]

    def med(key):
        return statistics.median(vals(key)) if vals(key) else None

    def top(key):
        return max(vals(key), default=None)

    why = Counter(reason.split(" (")[0] for r in ideal if not r.get("success") for reason in r["reasons"])
    # the arm's verdict at the other steps (--also-at): kept at every one, and the seeds it flips on
    probed = [r for r in ideal if "also_at" in r]
    also = None
    if probed:
        flips = [r["seed"] for r in probed if any(v["success"] != bool(r.get("success")) for v in r["also_at"].values())]
        also = {"steps": sorted({v["timestep_s"] for r in probed for v in r["also_at"].values() if v["timestep_s"]}),
                "kept_at_every_step": sum(1 for r in probed if r.get("success")
                                          and all(v["success"] for v in r["also_at"].values())),
                "flipped_seeds": flips}
    return {"task": task, "seeds": len(rows), "ideal_successes": len(ideal), "kept_under_arm": len(kept),
            "kept_rate": len(kept) / len(ideal) if ideal else None,
            "median_time_stretch": med("time_stretch"), "median_tracking_rms_m": med("tracking_rms_m"),
            "max_tracking_m": top("tracking_max_m"),
            "limit_violations": sum(r["limit_violations"] or 0 for r in ran),
            "median_plan_seconds": med("plan_seconds"), "median_plan_cpu_seconds": med("plan_cpu_seconds"),
            "refused": sum(1 for r in ideal if r.get("refused")),
            "arm_scene_collisions": sum(1 for r in ran if r.get("arm_scene_overlaps")),
            "max_force_ratio": top("force_ratio"),
            # over the design's own path only (the arm's braking past its end and settling left out)
            "max_force_ratio_in_path": top("force_ratio_in_path"),
            "max_force_ratio_step": top("force_ratio_step"),
            # the contact points' normal forces added up (a squeeze counts, and the collider's
            # point count: hot_core.execution.task_scene.tool_contact_forces)
            "max_normal_force_sum_ratio": top("normal_force_sum_ratio"),
            "median_stage1_peak_force_n": med("stage1_peak_force_n"), "median_arm_peak_force_n": med("arm_peak_force_n"),
            "max_arm_peak_force_n": top("arm_peak_force_n"),
            "median_stage1_setpoint_error_max_m": med("stage1_setpoint_error_max_m"),
            "median_arm_setpoint_error_max_m": med("arm_setpoint_error_max_m"),
            "median_tool_path_error_rms_m": med("tool_path_error_rms_m"),
            "max_tool_path_error_m": top("tool_path_error_max_m"),
            "failures": dict(why), "also_at": also,
            "also_accel": {k: {"kept": sum(1 for r in ideal if r.get("also_accel", {}).get(k, {}).get("success")),
                               "of": sum(1 for r in ideal if k in r.get("also_accel", {}))}
                           for k in sorted({k for r in ideal for k in r.get("also_accel", {})})} or None}


def run(args):
    from hot_core.tasks import load_task, task_names
    if args.tasks is None:
        args.tasks = [n for n in task_names() if load_task(n).simulated and load_task(n).cfg.get("reference_tool")]
    for t in args.tasks:
        load_task(t)   # an unknown task names the known ones; a malformed file its key
    if args.also_at:
        # a step no task can execute at is refused before any stage 1 runs
        from hot_core.arm.config import load_arm_config
        from hot_core.execution.wrist import execution_timestep
        base = load_arm_config()
        for step in args.also_at:
            for t in args.tasks:
                execution_timestep(base.with_overrides({"task_scene": {"timestep": step}}), load_task(t).cfg)
    cases = [(t, s) for t in args.tasks for s in range(args.seeds)]
    rows = []
    # never fork: the parent may hold rclpy or MuJoCo threads (a forked child then crashed importing matplotlib)
    import multiprocessing
    with ProcessPoolExecutor(max_workers=max(1, args.workers), mp_context=multiprocessing.get_context("forkserver")) as pool:
        futures = [pool.submit(one_case, t, s, tuple(args.also_at), tuple(args.also_accel)) for t, s in cases]
        for i, f in enumerate(futures, 1):
            r = f.result()
            rows.append(r)
            state = ("no stage-1 success" if not r["ideal_success"] else
                     "kept" if r.get("success") else "LOST: " + "; ".join(r["reasons"])[:120])
            print(f"[{i}/{len(cases)}] {r['task']} seed {r['seed']}: {state}", file=sys.stderr, flush=True)
    summaries = [_summary(t, [r for r in rows if r["task"] == t]) for t in args.tasks]
    if args.json:
        print(json.dumps({"benchmark": "arm-tasks", "seeds": args.seeds, "summary": summaries, "rows": rows}))
        return 0
    head = (f"{'task':<20} {'sim ok':>6} {'kept':>5} {'stretch':>7} {'RMS mm':>7} {'max mm':>7} {'viol':>4} "
            f"{'coll':>4} {'F s1 N':>7} {'F arm N':>7} {'F max x':>7} {'in path':>7} {'Fn sum x':>8} {'plan ms':>7}")
    print(head)
    print("-" * len(head))
    for s in summaries:
        def f(v, scale=1.0, fmt="{:.2f}"):
            return "-" if v is None else fmt.format(v * scale)
        print(f"{s['task']:<20} {s['ideal_successes']:>3}/{s['seeds']:<2} {s['kept_under_arm']:>5} "
              f"{f(s['median_time_stretch']):>7} {f(s['median_tracking_rms_m'], 1e3, '{:.3f}'):>7} "
              f"{f(s['max_tracking_m'], 1e3, '{:.3f}'):>7} {s['limit_violations']:>4} {s['arm_scene_collisions']:>4} "
              f"{f(s['median_stage1_peak_force_n'], 1, '{:.1f}'):>7} {f(s['median_arm_peak_force_n'], 1, '{:.1f}'):>7} "
              f"{f(s['max_force_ratio']):>7} {f(s['max_force_ratio_in_path']):>7} "
              f"{f(s['max_normal_force_sum_ratio']):>8} "
              f"{f(s['median_plan_seconds'], 1e3, '{:.0f}'):>7}")
        for why, n in s["failures"].items():
            print(f"{'':<20}   lost x{n}: {why}")
        if s["also_at"]:
            a = s["also_at"]
            steps = ", ".join(f"{x * 1e3:g} ms" for x in a["steps"])
            print(f"{'':<20}   kept at every step ({steps} too): {a['kept_at_every_step']}; "
                  f"verdict flips on seeds {a['flipped_seeds'] or 'none'}")
        for k, v in (s.get("also_accel") or {}).items():
            print(f"{'':<20}   at {k}x the arm's acceleration and jerk: kept {v['kept']} of {v['of']}")
    return 0
