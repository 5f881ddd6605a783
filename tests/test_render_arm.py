"""`hot render DESIGN --arm`: the RM75-B executing a Design in its task scene, as a GIF a
person can watch, and the demo's arm video. Rendering runs in a process of its own (MuJoCo
picks its GL backend once per process, when it is first imported)."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from processes import ROOT, repo_env

from task_path import any_simulated_task, stored_design

from hot_core.tasks import load_task

TASK = any_simulated_task()


def stored(tmp_path) -> Path:
    """The cheapest task's reference tool with its stored action, as a Design file."""
    path = tmp_path / f"{TASK}.design.json"
    stored_design(TASK).to_json(path)
    return path


def run(args, timeout=110):
    p = subprocess.run([sys.executable, *args], cwd=ROOT, env=repo_env(), capture_output=True, text=True,
                       timeout=timeout)
    if p.returncode != 0 and ("EGL" in p.stderr or "OpenGL" in p.stderr or "offscreen" in p.stderr):
        pytest.skip(f"no offscreen rendering on this machine: {p.stderr[-300:]}")
    assert p.returncode == 0, p.stderr[-2000:]
    return p


@pytest.mark.timeout(120)
def test_render_arm_gif_of_the_execution(tmp_path):
    import imageio.v2 as imageio
    out = tmp_path / "arm.gif"
    p = run(["-m", "hot_core.cli", "render", str(stored(tmp_path)), "--arm", "--out", str(out),
             "--size", "128x64", "--fps", "8", "--json"])
    got = json.loads(p.stdout)
    assert got["arm"] is True and got["success"] is True
    assert got["milestones"] == got["milestones_total"] == len(load_task(TASK).milestones)
    assert out.read_bytes()[:6] == b"GIF89a"
    frames = [np.asarray(f)[..., :3].astype(int) for f in imageio.mimread(out)]
    # (the GIF writer merges identical frames, as at the end, where the arm settles, into one)
    assert got["frames"] >= len(frames) > 8 and frames[0].shape == (64, 128, 3)
    # the arm moves: most consecutive frames differ, and the last is far from the first
    changed = [np.abs(a - b).mean() > 0.1 for a, b in zip(frames, frames[1:])]
    assert sum(changed) > len(changed) / 2 and np.abs(frames[-1] - frames[0]).mean() > 1.0
    # the contact view keeps the tool and the scene's moving parts in sight (hot_core.render.visible_fraction)
    views = got["views"]
    assert set(views) == {"arm", "contact"} and views["contact"]["lookat"] == load_task(TASK).cfg["render"]["lookat"]
    assert views["contact"]["in_sight"] > 0.5 and views["arm"]["in_sight"] > 0.3


@pytest.mark.timeout(120)
def test_the_demo_leaves_a_video_of_the_arm(tmp_path):
    design = stored(tmp_path)
    p = run(["-c", "import sys; from hot_core.design import Design; from hot_core.commands.demo import render_arm; "
                   "print(render_arm(Design.from_json(sys.argv[1]), sys.argv[2]))", str(design), str(tmp_path)],
            timeout=115)
    if "no video: cannot render offscreen" in p.stdout:
        pytest.skip(f"no offscreen rendering on this machine: {p.stdout[-300:]}")
    video = tmp_path / "arm.mp4"
    data = video.read_bytes()
    assert len(data) > 10_000 and data[4:8] == b"ftyp"   # an ISO media (MP4) file


def test_recording_the_execution_for_a_render_changes_no_result(tmp_path):
    from hot_core.design import Design
    from hot_core.execution.task_scene import execute_in_task
    design = Design.from_json(stored(tmp_path))
    plain = execute_in_task(None, design)
    watched = execute_in_task(None, design, keep=True, record_interval_s=0.1)
    observer = watched.pop("observer")
    watched.pop("report")
    for r in (plain, watched):   # what was timed on the clock differs from run to run
        for key in ("wall_seconds", "plan_seconds", "plan_cpu_seconds", "execute_seconds", "plan_breakdown"):
            r.pop(key)
    assert json.dumps(plain, sort_keys=True, default=float) == json.dumps(watched, sort_keys=True, default=float)
    t = np.asarray(observer.recorded_t)
    assert len(observer.recorded_qpos) == len(t) and observer.recorded_qpos[0].shape == (observer.model.nq,)
    assert np.allclose(np.diff(t), 0.1) and t[-1] > watched["duration_s"] - 0.1
