"""`hot execute DESIGN`: plan a Design's handle trajectory for the RM75-B
(IK, ruckig) and run it on the MuJoCo arm, as the executor node does. DESIGN is a Design
JSON file, a bare {"trajectory": ...} file, or a task name for its reference tool (whose
action stage 1 optimizes first).

A Design of a known task is executed inside its task scene, a bare trajectory
file (or --free-space) in free space: hot_core.execution.execute_design makes
that choice, for the executor node too. In the task scene exit 0 also needs
the task's milestones achieved under the arm.

Exit status: 0 executed within tolerance and limits (and the task achieved),
1 executed but not, 2 refused (nothing was commanded: "hot: error: refused (REASON):
..." on stderr, or the refusal as JSON with --json), a bad file or config. With --json every
outcome, a bad file included, is one JSON object naming the DESIGN it read ("design")."""
import json
import math
import sys

from hot_core.arguments import DESIGN_HELP, is_design_file


def register(sub):
    p = sub.add_parser("execute", help="plan and run a Design's trajectory on the simulated RM75-B arm")
    p.add_argument("design", help=DESIGN_HELP + ", or a bare trajectory file; its 'trajectory' (handle poses in "
                                                "the task world) is executed")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--full", action="store_true",
                   help="with --json: include the timed joint plan and the executed joint trajectory")
    p.add_argument("--fastest", action="store_true",
                   help="run the design as fast as the arm's limits allow (its own timing scaled uniformly) "
                        "instead of at the design's timing")
    p.add_argument("--base", nargs=4, type=float, metavar=("X", "Y", "Z", "YAW_DEG"),
                   help="place the arm base here in the task world instead of automatically")
    p.add_argument("--base-z", type=float, default=None, metavar="Z",
                   help="automatic placement, with the base standing on a surface at this height (m)")
    scene = p.add_mutually_exclusive_group()
    scene.add_argument("--task-scene", action="store_true",
                       help="(the default for a Design) execute inside the Design's task scene and judge the "
                            "task's milestones (hot_core.execution.task_scene; the base stands on the scene's ground "
                            "unless --base/--base-z); success then also needs the task achieved")
    scene.add_argument("--free-space", action="store_true",
                       help="execute without the task scene: planning, tracking and limits only")
    p.set_defaults(func=run)


def _document(spec: str):
    """What DESIGN names, for execute_design: a file's parsed JSON, or a task's reference Design."""
    if not is_design_file(spec):
        from hot_core.tasks import load_task
        return load_task(spec).reference_design()
    try:
        with open(spec) as f:
            text = f.read()
    except OSError as exc:
        raise FileNotFoundError(f"{spec}: no such Design file") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{spec}: not valid JSON: {exc}") from None


def run(args):
    from hot_core.arm.errors import InvalidTrajectoryError
    from hot_core.execution import execute_design

    base = None if args.base is None else (args.base[:3], math.radians(args.base[3]))
    try:
        out = execute_design(_document(args.design), task_scene=not args.free_space, base_pose=base,
                             base_z=args.base_z, follow_timing=False if args.fastest else None, keep=args.full,
                             where=args.design)
    except InvalidTrajectoryError as exc:   # pragma: no cover - execute_design reports refusals itself
        out = {"success": False, "refused": True, **exc.as_dict()}
    except (FileNotFoundError, ValueError) as exc:   # a missing or malformed file, an unknown task
        if not args.json:
            raise
        out = {"success": False, "refused": True, "reason": "invalid", "message": str(exc)}
    out["design"] = args.design
    report = out.pop("report", None)
    if args.full and report is not None:
        out.update({k: v for k, v in report.as_dict(full=True).items() if k in ("timed_plan", "joint_names", "executed")})
    if out["refused"]:
        return _refused(out, args)
    if args.json:
        print(json.dumps(out, default=float))
    else:
        _print_human(out)
        if out.get("scene") == "task":
            ideal = out["ideal"] or {}
            print(f"{'task milestones':>22}: {out['milestones']} / {out['milestones_total']}"
                  + (f" (ideal drive: {ideal['milestones']})" if "milestones" in ideal else ""))
            print_mount(out.get("mount") or {})
            c = out["arm_scene_clearance"]
            print(f"{'arm-scene clearance':>22}: "
                  + (f"{c['min_distance_m'] * 1e3:.1f} mm ({' / '.join(c['worst_pair'])})" if c["worst_pair"]
                     else f"more than {c['min_distance_m'] * 1e3:.0f} mm"))
            s1, ua = out.get("stage1") or {}, out.get("under_arm") or {}
            if s1:
                print(f"{'peak contact force':>22}: {ua['peak_contact_force_n']:.1f} N under the arm, "
                      f"{s1['peak_contact_force_n']:.1f} N in stage 1 (net; contact points' normals "
                      f"added up: {ua['peak_normal_force_sum_n']:.1f} / {s1['peak_normal_force_sum_n']:.1f} N)")
    return 0 if out["success"] else 1


def print_mount(m: dict):
    """The tool's own headline: its error against the design's tool path, and the mount's work."""
    mm = 1e3
    if m.get("tool_path_error_rms_m") is not None:
        print(f"{'tool path error':>22}: {m['tool_path_error_rms_m'] * mm:.2f} mm RMS, "
              f"{m['tool_path_error_max_m'] * mm:.2f} mm max (the tool against the design's tool path)")
    if m.get("kind") == "compliant":
        print(f"{'compliant mount':>22}: deflected {m['deflection_max_m'] * mm:.1f} mm of its "
              f"{m['stroke_m'] * mm:.0f} mm stroke; at its {m['force_cap_n']:.0f} N force cap for "
              f"{m['time_at_force_cap_s']:.2f} s ({100 * m['share_at_force_cap']:.1f} % of the execution); "
              f"{m['stiffness_n_per_m']:.0f} N/m (docs/arm.md)")
    elif m.get("kind") == "rigid":
        print(f"{'mount':>22}: rigid (no compliance between gripper and tool)")


def _refused(out: dict, args) -> int:
    """A refusal reads like every other subcommand's error: "hot: error: ..." and exit 2; its
    message names the DESIGN."""
    msg = str(out.get("message") or "")
    if not msg.startswith(args.design):
        out["message"] = f"{args.design}: {msg}"
    out["design"] = args.design
    if args.json:
        print(json.dumps(out, default=float))
    else:
        print(f"hot: error: refused ({out.get('reason')}): {out.get('message')}", file=sys.stderr)
    return 2


def _print_human(s):
    mm = 1e3
    print(f"{'success':>22}: {s['success']}" + (f"  ({'; '.join(s['reasons'])})" if s["reasons"] else ""))
    print(f"{'tracking RMS / max':>22}: {s['tracking_rms_m'] * mm:.3f} / {s['tracking_max_m'] * mm:.3f} mm")
    print(f"{'orientation RMS / max':>22}: {math.degrees(s['orientation_rms_rad']):.3f} / "
          f"{math.degrees(s['orientation_max_rad']):.3f} deg")
    print(f"{'limit violations':>22}: {s['limit_violations']}")
    print(f"{'plan time':>22}: {s['plan_seconds'] * 1e3:.1f} ms")
    print(f"{'duration':>22}: {s['duration_s']:.3f} s (design {s['nominal_duration_s']:.3f} s, "
          f"x{s['time_stretch']:.2f})")
    print(f"{'min position margin':>22}: {math.degrees(min(s['joint_position_margin_rad'])):.1f} deg")
    print(f"{'min speed margin':>22}: {min(s['velocity_margin']) * 100:.0f} % of the limit left")
    print(f"{'min effort margin':>22}: {min(s['effort_margin']) * 100:.0f} % of the limit left")
    b = s["base"]
    print(f"{'arm base':>22}: {[round(x, 3) for x in b['pos']]} m, yaw {math.degrees(b['yaw_rad']):.1f} deg"
          + (" (automatic)" if b["auto"] else ""))
