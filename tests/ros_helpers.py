"""Shared by the tests that start ROS nodes as real processes."""
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def ros_env(domain: int) -> dict:
    """Environment for a node subprocess: loopback-only discovery, a private domain, the venv's ament index."""
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=sys.prefix, PYTHONUNBUFFERED="1")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env
