"""Shared by the tests that start the package's commands and nodes as real processes."""
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def domain_id(base: int) -> int:
    """A test's private ROS domain, shifted by HOT_TEST_DOMAIN_OFFSET so that two checkouts
    running their suites at once on one machine never hear each other's nodes."""
    return (base + int(os.environ.get("HOT_TEST_DOMAIN_OFFSET", "0"))) % 101


def repo_env() -> dict:
    """Environment for a subprocess that imports this checkout's hot_core and hot_ros."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def ros_env(domain: int) -> dict:
    """Environment for a node subprocess: loopback-only discovery, a private domain, the venv's ament index."""
    env = repo_env()
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=sys.prefix, PYTHONUNBUFFERED="1")
    return env


def stop(proc: subprocess.Popen, timeout: float = 15.0) -> None:
    """Stop a node as Ctrl-C would, and kill it if it does not exit within `timeout`."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def stored_evaluations(db_path) -> int:
    """Rows in a live run store's run_evaluations (read-only; 0 before the tables exist)."""
    if not Path(db_path).exists():
        return 0
    try:
        con = sqlite3.connect(f"file:{db_path}?mode=ro", uri=True, timeout=5)
        try:
            return con.execute("SELECT COUNT(*) FROM run_evaluations").fetchone()[0]
        finally:
            con.close()
    except sqlite3.OperationalError:
        return 0  # tables not created yet


def spin_until(executor, cond, timeout: float, procs=()) -> bool:
    """Spin a test peer's rclpy executor until cond() holds or `timeout` s pass, failing at
    once (with its output) if one of the node processes `procs` has exited."""
    import time
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        executor.spin_once(timeout_sec=0.05)
        for p in procs:
            assert p.poll() is None, p.stdout.read()
    return cond()
