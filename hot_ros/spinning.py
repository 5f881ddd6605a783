"""The nodes' main loop: spin until SIGINT or SIGTERM (hot_core.stopping), never letting
rclpy's own signal handlers shut the context down under a work thread's publish, and never
letting one failed callback (a malformed request to a service rclpy serves, say) end the node."""
from rclpy.executors import SingleThreadedExecutor


def spin_until_stopped(node, stop, done=None, poll_s: float = 0.1):
    """Spin `node` until `stop` (or, where given, `done`) is set; returns the executor."""
    ex = SingleThreadedExecutor(context=node.context)
    ex.add_node(node)
    while not stop.is_set() and node.context.ok() and not (done is not None and done.is_set()):
        try:
            ex.spin_once(timeout_sec=poll_s)
        except Exception as exc:
            if not node.context.ok():
                break
            node.get_logger().error(f"a callback failed, the node goes on: {type(exc).__name__}: {str(exc)[:500]}")
    return ex
