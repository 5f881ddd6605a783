"""The nodes' main loop: spin until SIGINT or SIGTERM (hot_core.stopping), never letting
rclpy's own signal handlers shut the context down under a work thread's publish."""
from rclpy.executors import SingleThreadedExecutor


def spin_until_stopped(node, stop, done=None, poll_s: float = 0.1):
    """Spin `node` until `stop` (or, where given, `done`) is set; returns the executor."""
    ex = SingleThreadedExecutor(context=node.context)
    ex.add_node(node)
    while not stop.is_set() and node.context.ok() and not (done is not None and done.is_set()):
        ex.spin_once(timeout_sec=poll_s)
    return ex
