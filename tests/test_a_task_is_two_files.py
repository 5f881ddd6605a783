"""A new task is two files: the fixture task pull_back (tests/fixtures/tasks/pull_back.yaml and
pull_back.py beside it, nothing else edited), copied alone into an empty directory on
$HOT_TASK_PATH, runs through the whole product: `hot evaluate --design reference`, `hot bench
evaluate --random`, `hot bench arm-tasks`, `hot design` (a small calibration) and the designer
node over real DDS; and the generic tests pick it up (it is one of task_names())."""
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import ROOT, domain_id, repo_env, ros_env, stop

from hot_core.tasks import load_task, task_names

NAME = "pull_back"
FIXTURE = Path(__file__).resolve().parent / "fixtures" / "tasks"
DOMAIN = domain_id(41)


@pytest.fixture(scope="module")
def alone(tmp_path_factory):
    """A task path of the product's tasks and this task's two files, nothing else."""
    d = tmp_path_factory.mktemp("tasks")
    for f in (f"{NAME}.yaml", f"{NAME}.py"):
        shutil.copy(FIXTURE / f, d / f)
    assert sorted(p.name for p in d.iterdir()) == [f"{NAME}.py", f"{NAME}.yaml"]
    env = repo_env()
    env["HOT_TASK_PATH"] = str(d)
    env["HOT_CACHE_DIR"] = str(tmp_path_factory.mktemp("cache"))
    return d, env


def _hot(env, cwd, *args, timeout=120):
    r = subprocess.run([sys.executable, "-m", "hot_core.cli", *args], cwd=cwd, env=env, capture_output=True,
                       text=True, timeout=timeout)
    assert r.returncode in (0, 1), f"hot {' '.join(args)}: exit {r.returncode}\n{r.stderr[-3000:]}"
    return json.loads(r.stdout)


def test_the_generic_tests_pick_it_up():
    assert NAME in task_names()
    task = load_task(NAME)
    assert task.simulated and task.rules.__name__ == "PullBack" and task.path.parent == FIXTURE


@pytest.mark.timeout(240)
def test_the_two_files_alone_run_through_the_cli(alone, tmp_path):
    d, env = alone
    t0 = time.monotonic()
    ev = _hot(env, tmp_path, "evaluate", NAME, "--design", "reference", "--json", "--out", str(tmp_path / "ref.json"))
    assert ev["task"] == NAME and ev["success"] is True and ev["certified"] is True, ev
    assert ev["milestones"] == ev["milestones_total"] == 2 and ev["core_seconds"] < 1.0
    bench = _hot(env, tmp_path, "bench", "evaluate", NAME, "--random", "20", "--json")
    assert bench["n"] == 20 and bench["invalid_fraction"] == 0.0
    assert sum(bench["milestone_histogram"]) + round(bench["infeasible_fraction"] * 20) >= 20 - 1
    assert bench["median_core_seconds"] < 1.0
    arm = _hot(env, tmp_path, "bench", "arm-tasks", "--tasks", NAME, "--seeds", "2", "--workers", "1", "--json")
    (s,) = arm["summary"]
    assert s["task"] == NAME and s["ideal_successes"] == 2 and s["kept_under_arm"] == 2, s
    assert s["limit_violations"] == 0 and s["arm_scene_collisions"] == 0
    run = _hot(env, tmp_path, "design", NAME, "--budget", "60", "--calibration", "10", "--workers", "2",
               "--out", str(tmp_path / "run"), "--json", timeout=180)
    assert run["task"] == NAME and run["status"] == "finished" and 10 < run["evaluations"] <= 60
    assert run["invalid"] == 0 and run["stages"] == 2
    assert time.monotonic() - t0 < 150


@pytest.mark.timeout(180)
def test_the_designer_node_designs_it_over_dds(alone, tmp_path):
    rclpy = pytest.importorskip("rclpy")
    from diagnostic_msgs.msg import DiagnosticStatus
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    from hot_core.commands.echo import status_dict
    d, env = alone
    env = {**ros_env(DOMAIN), "HOT_TASK_PATH": env["HOT_TASK_PATH"], "HOT_CACHE_DIR": env["HOT_CACHE_DIR"]}
    latched = QoSProfile(depth=50, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    proc = subprocess.Popen([sys.executable, "-m", "hot_ros.designer", "--ros-args", "--params-file",
                             str(ROOT / "config" / "designer_params.yaml"), "-p", f"task:={NAME}", "-p", "budget:=12",
                             "-p", "calibration:=4", "-p", "workers:=2", "-p", "backend:=local", "-p", "seed:=3",
                             "-p", "progress_history:=50", "-p", f"output_dir:={tmp_path / 'run'}"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    try:
        node = rclpy.create_node("hot_two_files_test_peer", context=ctx)
        ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        progress, designs = [], []
        node.create_subscription(DiagnosticStatus, "hot/progress", lambda m: progress.append(status_dict(m)), latched)
        node.create_subscription(String, "hot/design", lambda m: designs.append(json.loads(m.data)), latched)
        end = time.monotonic() + 150
        while time.monotonic() < end and not any(p.get("status") == "finished" for p in progress):
            ex.spin_once(timeout_sec=0.1)
            assert proc.poll() is None, proc.stdout.read()
        final = [p for p in progress if p.get("status") == "finished"]
        assert final, f"no finished progress; got {progress[-1:]}"
        assert final[-1]["task"] == NAME and final[-1]["evaluations"] <= 12
        assert any(p.get("phase") == "calibration" for p in progress)
        for _ in range(20):
            ex.spin_once(timeout_sec=0.1)
        assert designs and designs[-1]["task"] == NAME
    finally:
        rclpy.try_shutdown(context=ctx)
        stop(proc, timeout=20)
