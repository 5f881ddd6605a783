"""`colcon build` installs the nodes where `ros2 run hot_ros <exe>` looks on a ROS 2 install."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.mark.timeout(300)
def test_colcon_build_installs_lib_hot_ros_executables(tmp_path):
    colcon = Path(sys.executable).parent / "colcon"
    if not colcon.exists():
        pytest.fail("colcon is missing from the venv (requirements.txt installs colcon-common-extensions)")
    src = tmp_path / "src" / "hot_ros"
    # A copy of the package alone: no venv, no build outputs.
    shutil.copytree(REPO, src, ignore=shutil.ignore_patterns(".venv", ".git", "build", "install", "log",
                                                              "__pycache__", "*.egg-info", "demo_out", "runs"))
    env = {**os.environ, "PATH": f"{colcon.parent}:{os.environ.get('PATH', '')}"}
    out = subprocess.run([str(colcon), "build", "--base-paths", str(tmp_path / "src"),
                          "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install")],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=280)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    lib = tmp_path / "install" / "hot_ros" / "lib" / "hot_ros"
    for exe in ("designer", "executor"):
        assert (lib / exe).is_file() and os.access(lib / exe, os.X_OK), sorted(p.name for p in lib.glob("*"))
    share = tmp_path / "install" / "hot_ros" / "share"
    assert (share / "hot_ros" / "package.xml").is_file()
    assert (share / "ament_index" / "resource_index" / "packages" / "hot_ros").is_file()
    assert (share / "hot_ros" / "config" / "tasks" / "torque_bolt.yaml").is_file()
