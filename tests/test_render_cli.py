"""`hot render --out FILE.mp4`, which its help offers, writes an MP4 with the ffmpeg that
requirements.txt installs (imageio-ffmpeg); the stored TorqueBolt reference action, small
frames, in a process of its own (MuJoCo picks its GL backend once per process)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
from processes import ROOT, repo_env

from hot_core.tasks import reference_design

STORED = json.loads((Path(__file__).parent / "test_tasks_reference_actions.json").read_text())


@pytest.mark.timeout(120)
def test_render_mp4(tmp_path):
    pytest.importorskip("imageio_ffmpeg", reason="requirements.txt installs imageio-ffmpeg")
    d = reference_design("torque_bolt")
    d.action = {"values": STORED["torque_bolt"]["values"]}
    d.to_json(tmp_path / "d.json")
    out = tmp_path / "run.mp4"
    p = subprocess.run([sys.executable, "-m", "hot_core.cli", "render", str(tmp_path / "d.json"), "--out", str(out),
                        "--size", "96x64", "--fps", "10"], cwd=ROOT, env=repo_env(), capture_output=True, text=True,
                       timeout=110)
    if p.returncode != 0 and ("EGL" in p.stderr or "OpenGL" in p.stderr):
        pytest.skip(f"no offscreen rendering on this machine: {p.stderr[-300:]}")
    assert p.returncode == 0, p.stderr[-2000:]
    data = out.read_bytes()
    assert len(data) > 1000 and data[4:8] == b"ftyp"   # an ISO media (MP4) file
    assert "frames; replayed" in p.stdout
