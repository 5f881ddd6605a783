"""`hot echo [--topic hot/progress] [--follow] [--count N] [--timeout S] [--json]`: print the
designer's progress from its ROS 2 topic, for machines without `ros2 topic echo` (rclpy wheels
only). It says what it waits for, prints one readable line per status (milestone names
included), and exits 0 when the run reports its end (status finished, exhausted, stopped or
failed) unless --follow; SIGINT and SIGTERM end it quietly with exit 0.

The listening is hot_ros.echo's (hot_core never imports ROS): `hot echo` hands over to it.
status_dict and line read a message without importing its type."""
import json
import os
import sys
import time

from hot_core.arguments import non_negative_float, non_negative_int

END_STATUSES = ("finished", "exhausted", "stopped", "interrupted", "failed")
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def register(sub):
    p = sub.add_parser("echo", help="print milestone progress from the designer's ROS 2 topic")
    add_arguments(p)
    p.set_defaults(func=run)


def add_arguments(p):
    """The options of `hot echo` (and of hot_ros.echo, which does the listening)."""
    p.add_argument("--topic", default="hot/progress", help="topic (diagnostic_msgs/DiagnosticStatus; default hot/progress)")
    p.add_argument("--follow", action="store_true",
                   help="keep listening after the run reports its end (e.g. for the next run); Ctrl-C stops")
    p.add_argument("--count", type=non_negative_int, default=0, metavar="N", help="exit after N messages (0: no limit)")
    p.add_argument("--timeout", type=non_negative_float, default=0.0, metavar="SECONDS",
                   help="give up (exit 1) when no message came within this long (0: wait until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per message instead of text")


def status_dict(msg) -> dict:
    out = {"name": msg.name, "level": int.from_bytes(msg.level, "little") if isinstance(msg.level, bytes) else int(msg.level),
           "message": msg.message}
    for kv in msg.values:
        try:
            out[kv.key] = json.loads(kv.value)
        except json.JSONDecodeError:
            out[kv.key] = kv.value
    return out


def line(d: dict) -> str:
    """One readable line: time, level (if not OK), phase, message."""
    level = "" if d.get("level", 0) == 0 else f" {LEVELS.get(d['level'], d['level'])}"
    phase = f" [{d['phase']}]" if d.get("phase") else ""
    return f"{time.strftime('%H:%M:%S')}{level} {d.get('name', '')}{phase}: {d.get('message', '')}"


def run(args):
    """Hand over to the ROS side (hot_ros.echo), in this process: hot_core never imports ROS."""
    try:
        import importlib.util
        found = importlib.util.find_spec("rclpy") is not None and importlib.util.find_spec("hot_ros") is not None
    except ValueError:
        found = False
    if not found:
        print("hot echo needs rclpy (ROS 2 Jazzy) and the hot_ros package", file=sys.stderr)
        return 2
    argv = [sys.executable, "-m", "hot_ros.echo", "--topic", args.topic, "--count", str(args.count),
            "--timeout", str(args.timeout)] + (["--follow"] if args.follow else []) + (["--json"] if args.json else [])
    sys.stdout.flush()
    sys.stderr.flush()
    os.execv(sys.executable, argv)
