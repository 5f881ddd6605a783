import os

# Every test that starts ROS nodes stays on this machine.
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")

# Space counts are cached on disk; tests use a private cache so they neither read
# a stale one nor leave files behind.
import tempfile  # noqa: E402

os.environ.setdefault("HOT_CACHE_DIR", tempfile.mkdtemp(prefix="hot-test-cache-"))
