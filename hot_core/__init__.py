"""HOT core: tool structure search, simulation, refinement and arm execution.

Never imports rclpy; the ROS 2 nodes in hot_ros are thin adapters over this package.
"""
from pathlib import Path

__version__ = "0.1.0"

PACKAGE_ROOT = Path(__file__).resolve().parent


def config_dir() -> Path:
    """Where config/*.yaml lives: beside the package in a checkout, or in share/ when installed."""
    here = PACKAGE_ROOT.parent / "config"
    if here.is_dir():
        return here
    import sys
    for prefix in (sys.prefix, *sys.path):
        cand = Path(prefix) / "share" / "hot_ros" / "config"
        if cand.is_dir():
            return cand
    raise FileNotFoundError("cannot find HOT's config/ directory")


def task_yaml_path(task: str, must_exist: bool = True) -> Path:
    """config/tasks/<task>.yaml, the one file that defines a task. must_exist: raise
    hot_core.errors.UnknownTask (a ValueError and a FileNotFoundError) naming the known tasks."""
    tasks = config_dir() / "tasks"
    path = tasks / f"{task}.yaml"
    if must_exist and not path.is_file():
        from hot_core.errors import UnknownTask
        known = sorted(p.stem for p in tasks.glob("*.yaml"))
        raise UnknownTask(f"unknown task {task!r}: no {path.name} in config/tasks; known tasks: {', '.join(known)}")
    return path
