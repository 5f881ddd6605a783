"""`python -m hot_ros.echo` (what `hot echo` hands over to): print the designer's progress from
its ROS 2 topic, one readable line per status, and exit when the run reports its end."""
import argparse
import json
import os
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from hot_core.commands.echo import END_STATUSES, add_arguments, line, status_dict


def listen(args) -> int:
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


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="hot echo", description=__doc__.splitlines()[0])
    add_arguments(p)
    return listen(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
