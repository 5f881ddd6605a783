"""The designer node as a separate process over real DDS: a small design run (the
synthetic evaluator on the holding task, two local workers) publishes progress per
evaluation and the best Design; a bad parameter ends in a clear ERROR status and exit 2."""
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from processes import domain_id, ros_env, stop

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = domain_id(84)

rclpy = pytest.importorskip("rclpy")
from diagnostic_msgs.msg import DiagnosticStatus  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import String  # noqa: E402
from visualization_msgs.msg import MarkerArray  # noqa: E402

from hot_core.commands.echo import status_dict  # noqa: E402

LATCHED = QoSProfile(depth=50, durability=DurabilityPolicy.TRANSIENT_LOCAL, reliability=ReliabilityPolicy.RELIABLE)


def _env():
    return ros_env(DOMAIN)


def _designer(*params):
    args = [sys.executable, "-m", "hot_ros.designer", "--ros-args", "--params-file",
            str(ROOT / "config" / "designer_params.yaml")]
    for p in params:
        args += ["-p", p]
    return subprocess.Popen(args, cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


@pytest.fixture
def peer():
    os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = rclpy.create_node("hot_designer_test_peer", context=ctx)
    ex = rclpy.executors.SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    yield node, ex
    rclpy.try_shutdown(context=ctx)


def test_designer_runs_a_search_and_publishes_progress_and_best(tmp_path, peer):
    node, ex = peer
    progress, designs, markers = [], [], []
    node.create_subscription(DiagnosticStatus, "hot/progress", lambda m: progress.append(status_dict(m)), LATCHED)
    node.create_subscription(String, "hot/design", lambda m: designs.append(json.loads(m.data)), LATCHED)
    node.create_subscription(MarkerArray, "hot/design_markers", markers.append, LATCHED)
    out_dir = tmp_path / "run"
    # progress_history:=50 keeps every status of this short run for a subscriber that matches late
    proc = _designer("task:=holding", "budget:=10", "progress_history:=50", "calibration:=4", "workers:=2", "backend:=local", "seed:=5",
                     f"output_dir:={out_dir}", "evaluator:=hot_core.run.evaluators:synthetic",
                     # rcl reads -p values as YAML: quote a JSON object to pass it as a string
                     "evaluator_options:='{\"sleep_s\": 0.1, \"success_rate\": 0.0}'")
    try:
        end = time.monotonic() + 150
        while time.monotonic() < end and not any(p.get("status") == "finished" for p in progress):
            ex.spin_once(timeout_sec=0.1)
            assert proc.poll() is None, proc.stdout.read()
        final = [p for p in progress if p.get("status") == "finished"]
        assert final, f"no final progress; got {progress[-1:]}"
        f = final[-1]
        assert f["evaluations"] == 10 and f["budget"] == 10 and f["task"] == "holding"
        steps = [p for p in progress if "eval_index" in p]
        assert steps and [p["eval_index"] for p in steps] == sorted(p["eval_index"] for p in steps)
        # progress from the first second: what the run does before its first evaluation, in order
        before = [p["phase"] for p in progress[:progress.index(steps[0])]]
        assert before[0] == "starting" and "space" in before and "workers" in before, before
        assert before.index("space") < before.index("workers") < len(before)
        swept = [p for p in progress if p["phase"] == "space" and "terminals" in p]
        # swept now, or loaded from the sweep an earlier test cached
        assert swept and swept[0]["terminals"] == 120, swept
        assert "design space swept" in swept[0]["message"] or "the cached sweep" in swept[0]["message"]
        assert [p["phase"] for p in progress if "eval_index" not in p and p["phase"] in ("calibration", "guided")] \
            == ["calibration", "guided"]   # each phase announced once, when it starts
        assert {p["phase"] for p in steps} <= {"calibration", "guided"} and steps[-1]["eval_index"] == 10
        assert "milestones" in steps[-1]["message"]
        for _ in range(20):
            ex.spin_once(timeout_sec=0.1)
        best = json.loads((out_dir / "best_design.json").read_text())
        assert designs and designs[-1]["provenance"]["eval_index"] == best["provenance"]["eval_index"]
        assert markers and len([m for m in markers[-1].markers if m.ns == "hot_design"]) == 1 + 2  # DELETEALL, handle, head
    finally:
        stop(proc, timeout=20)
    assert proc.returncode in (0, -signal.SIGINT), proc.stdout.read()


def test_designer_bad_parameter_is_a_clear_error_status_and_a_nonzero_exit(peer):
    node, ex = peer
    progress = []
    node.create_subscription(DiagnosticStatus, "hot/progress", lambda m: progress.append(m), LATCHED)
    proc = _designer("task:=no_such_task", "budget:=3")
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and proc.poll() is None:
            ex.spin_once(timeout_sec=0.1)
        for _ in range(10):
            ex.spin_once(timeout_sec=0.05)
        assert proc.poll() == 2, proc.stdout.read()   # refused at start, not left running
        out = proc.stdout.read()
        assert "parameter task: unknown task 'no_such_task'" in out, out
        assert progress, "no status for a bad task"
        assert progress[-1].level == DiagnosticStatus.ERROR and "unknown task 'no_such_task'" in progress[-1].message
    finally:
        stop(proc, timeout=20)


def test_designer_refuses_an_illegal_design_file(tmp_path, peer):
    """design_file names a Design the grammar cannot build (a task's reference tool with its first
    part on the handle's blocked grip end): an ERROR status with the reason, and no Design published."""
    from task_path import any_simulated_task
    from hot_core.tasks import reference_design
    task = any_simulated_task()
    node, ex = peer
    progress, designs = [], []
    node.create_subscription(DiagnosticStatus, "hot/progress", lambda m: progress.append(m), LATCHED)
    node.create_subscription(String, "hot/design", lambda m: designs.append(m), LATCHED)
    f = tmp_path / "blocked.design.json"
    d = reference_design(task)
    d.structure["links"][0]["parent_face"] = 2
    d.to_json(f)
    proc = _designer(f"task:={task}", f"design_file:={f}")
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and not progress:
            ex.spin_once(timeout_sec=0.1)
        assert progress, "no status for a refused design"
        st = status_dict(progress[-1])
        assert progress[-1].level == DiagnosticStatus.ERROR
        assert progress[-1].message.startswith("refused: design: grammar: link 1: handle has no free out-dock face 2")
        assert st["valid"] is False and st["status"] == "refused"
        for _ in range(10):
            ex.spin_once(timeout_sec=0.1)
        assert not designs
    finally:
        stop(proc, timeout=20)
