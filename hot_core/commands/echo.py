"""`hot echo [--topic hot/progress] [--follow] [--count N] [--timeout S] [--json]`: print the
designer's progress from its ROS 2 topic, for machines without `ros2 topic echo` (rclpy wheels
only). It says what it waits for, prints one readable line per status (milestone names
included), and exits 0 when the run reports its end (status finished, exhausted, stopped or
failed) unless --follow; SIGINT and SIGTERM end it quietly with exit 0.

rclpy is imported inside the handler: hot_core never needs ROS to import."""
import json
import os
import sys
import time

from hot_core.commands._args import non_negative_float, non_negative_int

END_STATUSES = ("finished", "exhausted", "stopped", "interrupted", "failed")
LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def register(sub):
    p = sub.add_parser("echo", help="print milestone progress from the designer's ROS 2 topic")
    p.add_argument("--topic", default="hot/progress", help="topic (diagnostic_msgs/DiagnosticStatus; default hot/progress)")
    p.add_argument("--follow", action="store_true",
                   help="keep listening after the run reports its end (e.g. for the next run); Ctrl-C stops")
    p.add_argument("--count", type=non_negative_int, default=0, metavar="N", help="exit after N messages (0: no limit)")
    p.add_argument("--timeout", type=non_negative_float, default=0.0, metavar="SECONDS",
                   help="give up (exit 1) when no message came within this long (0: wait until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="one JSON object per message instead of text")
    p.set_defaults(func=run)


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
    try:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
    except ImportError as exc:
        print(f"hot echo needs rclpy (ROS 2 Jazzy): {exc}", file=sys.stderr)
        return 2
    from hot_core.stopping import stop_on_signals
    # Latched like the publisher, so the last progress message arrives even after the fact.
    qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    got = []

    def on_msg(msg):
        d = status_dict(msg)
        got.append(d)
        print(json.dumps(d) if args.json else line(d), flush=True)

    rclpy.init(args=None, signal_handler_options=SignalHandlerOptions.NO)
    stop = stop_on_signals()
    node = rclpy.create_node("hot_echo")
    topic = node.resolve_topic_name(args.topic)
    node.create_subscription(DiagnosticStatus, args.topic, on_msg, qos)
    print(f"hot echo: waiting for diagnostic_msgs/DiagnosticStatus on {topic} (ROS_DOMAIN_ID "
          f"{os.environ.get('ROS_DOMAIN_ID', '0')}); start the designer (ros2 run hot_ros designer); "
          f"Ctrl-C to stop", file=sys.stderr, flush=True)
    start = time.monotonic()
    rc = 0
    try:
        while not stop.is_set() and rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            if args.count and len(got) >= args.count:
                break
            if got and not args.follow and got[-1].get("status") in END_STATUSES:
                break
            if args.timeout and not got and time.monotonic() - start > args.timeout:
                print(f"hot echo: no message on {topic} within {args.timeout:g} s", file=sys.stderr)
                rc = 1
                break
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return rc
