"""`hot bench arm`: plan time and tracking of the RM75-B executor on
representative synthetic handle trajectories: two with the bare handle, and one
per task that names the synthetic motion it imitates (its YAML's
arm.bench_trajectory) with the task's reference tool; and on Design files given
with --design.

Plan time is the median wall time over --repeat plans; the CPU time of the
planning process is shown beside it because on a shared machine the wall time
also counts other processes' turns on the cores (`uptime` shows the load)."""
import json
import statistics

from hot_core.arguments import positive_int

# synthetic trajectories run with the bare handle; the tasks add their own cases
BARE = ("line", "circle")


def cases() -> list[tuple[str, str | None]]:
    """(synthetic trajectory, task whose reference tool it carries, or None for the bare handle)."""
    from hot_core.arm import synthetic
    from hot_core.errors import ConfigError
    from hot_core.tasks import load_task, task_names
    out = [(name, None) for name in BARE]
    for n in task_names():
        t = load_task(n)
        traj = (t.cfg.get("arm") or {}).get("bench_trajectory")
        if traj is None:
            continue
        if traj not in synthetic.CATALOG:
            raise ConfigError(t.path, "arm.bench_trajectory", f"must be one of {', '.join(synthetic.CATALOG)}, got {traj!r}")
        out.append((traj, n))
    return out


def register(sub):
    p = sub.add_parser("arm", help="RM75-B executor: planning time, tracking RMS and limit margins")
    p.add_argument("--repeat", type=positive_int, default=3, help="plans per trajectory (the median time is reported)")
    p.add_argument("--design", action="append", default=[], metavar="DESIGN_JSON",
                   help="also run a Design file's trajectory with its tool (repeatable), e.g. the output of "
                        "`hot evaluate TASK --design reference`")
    p.add_argument("--base-z", type=float, default=None, metavar="Z",
                   help="for --design runs: the arm stands on a surface at this height (the task's ground)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def bench(repeat: int = 3, designs=(), base_z=None) -> list:
    from hot_core.arm import TrajectoryRefused, execute_plan, plan_trajectory, synthetic
    from hot_core.arm.design_io import design_from_file
    from hot_core.tasks import load_task

    runs = [(name, synthetic.CATALOG[name](), load_task(task).reference_design().geometry() if task else None,
             task or "handle", None) for name, task in cases()]
    for path in designs:
        traj, tool, task = design_from_file(path)
        runs.append(("design", traj, tool, task or "?", base_z))
    rows = []
    for name, traj, tool, tool_name, bz in runs:
        times, cpu = [], []
        try:
            for _ in range(max(1, repeat)):
                plan = plan_trajectory(traj, tool, base_z=bz)
                times.append(plan.plan_seconds)
                cpu.append(plan.plan_cpu_seconds)
        except TrajectoryRefused as exc:
            rows.append({"trajectory": name, "tool": tool_name, "success": False, "refused": exc.as_dict()})
            continue
        r = execute_plan(plan)
        rows.append({"trajectory": name, "tool": tool_name, "points": r.n_points,
                     "plan_seconds": statistics.median(times), "plan_seconds_max": max(times),
                     "plan_cpu_seconds": statistics.median(cpu),
                     "tracking_rms_m": r.tracking_rms_m, "tracking_max_m": r.tracking_max_m,
                     "orientation_max_rad": r.orientation_max_rad, "limit_violations": r.limit_violations,
                     "duration_s": r.duration_s, "time_stretch": r.time_stretch,
                     "min_velocity_margin": min(r.velocity_margin), "min_effort_margin": min(r.effort_margin),
                     "execute_seconds": r.execute_seconds, "success": r.success})
    return rows


def run(args):
    rows = bench(args.repeat, args.design, args.base_z)
    if args.json:
        print(json.dumps({"benchmark": "arm", "repeat": args.repeat, "rows": rows}))
        return 0
    head = f"{'trajectory':<8} {'tool':<20} {'pts':>5} {'plan ms':>8} {'cpu ms':>7} {'RMS mm':>7} {'max mm':>7} {'viol':>4} " \
           f"{'dur s':>6} {'stretch':>7} {'v marg':>6} {'ok':>3}"
    print(head)
    print("-" * len(head))
    for r in rows:
        if "refused" in r:
            print(f"{r['trajectory']:<8} {r['tool']:<20} refused ({r['refused']['reason']}): {r['refused']['message']}")
            continue
        print(f"{r['trajectory']:<8} {r['tool']:<20} {r['points']:>5} {r['plan_seconds'] * 1e3:>8.1f} "
              f"{r['plan_cpu_seconds'] * 1e3:>7.1f} "
              f"{r['tracking_rms_m'] * 1e3:>7.3f} {r['tracking_max_m'] * 1e3:>7.3f} {r['limit_violations']:>4} "
              f"{r['duration_s']:>6.2f} {r['time_stretch']:>7.2f} {r['min_velocity_margin']:>6.2f} "
              f"{'yes' if r['success'] else 'NO':>3}")
    return 0
