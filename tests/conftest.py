import os

# Every test that starts ROS nodes stays on this machine.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

# Space counts are cached on disk; tests use a private cache so they neither read
# a stale one nor leave files behind.
import tempfile  # noqa: E402

os.environ.setdefault("HOT_CACHE_DIR", tempfile.mkdtemp(prefix="hot-test-cache-"))

# Grammar-only task fixtures (no physics; e.g. `holding`, one head) live in tests/fixtures/tasks,
# not among the product's tasks: HOT_TASK_PATH adds their directory to the task lookup.
from pathlib import Path  # noqa: E402

_FIXTURE_TASKS = str(Path(__file__).resolve().parent / "fixtures" / "tasks")
if _FIXTURE_TASKS not in os.environ.get("HOT_TASK_PATH", "").split(os.pathsep):
    os.environ["HOT_TASK_PATH"] = os.pathsep.join(p for p in (_FIXTURE_TASKS, os.environ.get("HOT_TASK_PATH")) if p)
