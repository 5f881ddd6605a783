"""HOT core: tool structure search, simulation, refinement and arm execution.

Never imports rclpy; the ROS 2 nodes in hot_ros are thin adapters over this package.
"""
import os
from pathlib import Path

__version__ = "0.1.0"

PACKAGE_ROOT = Path(__file__).resolve().parent
SHARE_NAME = "hot_ros"   # the ROS package that installs config/ under share/hot_ros/


def _config_candidates():
    """Where config/ may be, in order, each with the name of the rule that found it."""
    if os.environ.get("HOT_CONFIG_DIR"):
        yield "HOT_CONFIG_DIR", Path(os.environ["HOT_CONFIG_DIR"])
    yield "source tree", PACKAGE_ROOT.parent / "config"
    # Installed: hot_core sits in <prefix>/lib/pythonX.Y/site-packages/ (a colcon install
    # space, a pip install, a venv) and setup.py's data_files put config in <prefix>/share/hot_ros/.
    if len(PACKAGE_ROOT.parents) > 3:
        yield "install prefix", PACKAGE_ROOT.parents[3] / "share" / SHARE_NAME / "config"
    # The ament index (what `source install/setup.bash` puts on AMENT_PREFIX_PATH).
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        if (Path(prefix) / "share" / "ament_index" / "resource_index" / "packages" / SHARE_NAME).is_file():
            yield "ament index", Path(prefix) / "share" / SHARE_NAME / "config"
    import sys
    yield "sys.prefix", Path(sys.prefix) / "share" / SHARE_NAME / "config"


def config_dir() -> Path:
    """HOT's config/ directory: $HOT_CONFIG_DIR, beside the package in a checkout, or
    share/hot_ros/config of the prefix it is installed in (colcon, pip) or of the ament index."""
    tried = []
    for _rule, cand in _config_candidates():
        if (cand / "run.yaml").is_file() and (cand / "tasks").is_dir():
            return cand
        tried.append(str(cand))
    raise FileNotFoundError("cannot find HOT's config/ directory (looked in " + ", ".join(tried)
                            + "); set HOT_CONFIG_DIR, or source the install space's setup.bash")


def task_dirs() -> list[Path]:
    """Directories that hold task YAML files: config/tasks, then each entry of $HOT_TASK_PATH
    (os.pathsep-separated; the test suite's grammar-only fixtures live there)."""
    extra = [Path(p) for p in os.environ.get("HOT_TASK_PATH", "").split(os.pathsep) if p]
    return [config_dir() / "tasks", *extra]


def task_names() -> list[str]:
    """Every task on the task path (config/tasks, then $HOT_TASK_PATH), first one of a name wins
    (here, not in hot_core.tasks, which re-exports it: the package root sits below every layer)."""
    seen = []
    for d in task_dirs():
        if d.is_dir():
            for p in sorted(d.glob("*.yaml")):
                if p.stem not in seen:
                    seen.append(p.stem)
    return seen


def task_yaml_path(task: str, must_exist: bool = True) -> Path:
    """The one YAML file that defines a task (config/tasks/<task>.yaml, or a fixture on
    $HOT_TASK_PATH). must_exist: raise hot_core.errors.UnknownTask (a ValueError and a
    FileNotFoundError) naming the known tasks."""
    for d in task_dirs():
        p = d / f"{task}.yaml"
        if p.is_file():
            return p
    path = task_dirs()[0] / f"{task}.yaml"
    if must_exist:
        from hot_core.errors import UnknownTask
        where = ", ".join(str(d) for d in task_dirs())
        raise UnknownTask(f"unknown task {task!r}: no {path.name} in {where}; known tasks: {', '.join(task_names())}")
    return path
