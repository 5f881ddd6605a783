"""`hot echo [--topic hot/progress] [--count N]`: print the designer's milestone progress
from its ROS 2 topic, for machines without `ros2 topic echo` (rclpy wheels only).

rclpy is imported inside the handler: hot_core never needs ROS to import."""
import json
import sys
import time


def register(sub):
    p = sub.add_parser("echo", help="print milestone progress from the designer's ROS 2 topic")
    p.add_argument("--topic", default="hot/progress", help="topic (diagnostic_msgs/DiagnosticStatus; default hot/progress)")
    p.add_argument("--count", type=int, default=0, metavar="N", help="exit after N messages (0: until Ctrl-C)")
    p.add_argument("--timeout", type=float, default=0.0, metavar="SECONDS",
                   help="give up (exit 1) when no message came within this long (0: wait forever)")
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


def run(args):
    if args.count < 0:
        raise ValueError(f"--count must be 0 or positive, got {args.count}")
    try:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticStatus
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    except ImportError as exc:
        print(f"hot echo needs rclpy (ROS 2 Jazzy): {exc}", file=sys.stderr)
        return 2
    # Latched like the publisher, so the last progress message arrives even after the fact.
    qos = QoSProfile(depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    got = []

    def on_msg(msg):
        d = status_dict(msg)
        got.append(d)
        if args.json:
            print(json.dumps(d), flush=True)
        else:
            extra = " ".join(f"{k}={v}" for k, v in d.items() if k not in ("name", "level", "message"))
            print(f"[{d['name']}] {d['message']}  {extra}", flush=True)

    rclpy.init(args=None)
    node = rclpy.create_node("hot_echo")
    node.create_subscription(DiagnosticStatus, args.topic, on_msg, qos)
    start = time.monotonic()
    try:
        while rclpy.ok():
            rclpy.spin_once(node, timeout_sec=0.1)
            if args.count and len(got) >= args.count:
                break
            if args.timeout and not got and time.monotonic() - start > args.timeout:
                print(f"hot echo: no message on {args.topic} within {args.timeout:g} s", file=sys.stderr)
                return 1
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
