"""The executor acts only on verified Designs: over real DDS, with its default parameters (the
task scene, the in-process MuJoCo arm), an unverified Design, a verified one whose stored
trajectory is not its action's motion, and a bare trajectory are each refused with a
report and nothing on any command topic; a verified Design is executed once. Settings that
would let it command a real arm unsafely stop it at start."""
import json

import pytest
from processes import domain_id, stop

pytest.importorskip("rclpy")
from executor_peer import Peer, start_executor, unverified_design, verified_design, wait_exit  # noqa: E402

DOMAIN = domain_id(61)


@pytest.mark.timeout(150)
def test_only_a_verified_design_is_commanded():
    good, plain = verified_design(), unverified_design()
    proc = start_executor(DOMAIN, "realtime_factor:=0.0")
    peer = Peer(DOMAIN, (proc,))
    try:
        peer.wait_matched()
        # 1. an unverified Design (a stage-1 success the arm never ran) and its copy on hot/trajectory
        peer.design(plain)
        peer.trajectory(plain["trajectory"])
        assert peer.spin_until(lambda: len(peer.reports) >= 2, 30), peer.reports
        r = peer.reports[0]
        assert r["source"] == "design" and r["refused"] is True and r["reason"] == "unverified", r
        assert "not verified by the arm in its task scene" in r["message"]
        assert peer.reports[1]["source"] == "trajectory" and peer.reports[1]["reason"] == "duplicate", peer.reports[1]
        # 2. a Design that claims verification, with a stored trajectory moved 5 mm off its action's motion
        tampered = json.loads(json.dumps(good))
        for p in tampered["trajectory"]["position"][100:120]:
            p[2] += 0.005
        peer.design(tampered)
        # 3. a bare trajectory (execute_bare_trajectories is off by default): refused after its grace
        peer.trajectory({"t": [0.0, 1.0], "position": [[0.0, 0.0, 0.2], [0.0, 0.05, 0.2]],
                         "quaternion": [[0.7071068, 0.0, 0.0, 0.7071068]] * 2})
        assert peer.spin_until(lambda: len(peer.reports) >= 4, 30), peer.reports
        r = next(x for x in peer.reports[2:] if x["source"] == "design")
        assert r["refused"] is True and r["reason"] == "disagreement" and "5 mm" in r["message"], r
        r = next(x for x in peer.reports[2:] if x["source"] == "trajectory")
        assert r["refused"] is True and r["reason"] == "bare_trajectories_off", r
        peer.spin(1.0)
        assert peer.plans == [] and peer.joints == [] and peer.commands == [], "a refused input reached the arm"
        # 4. the verified Design: planned, checked and executed in its task scene, once
        peer.design(good)
        assert peer.spin_until(lambda: len(peer.reports) >= 5 and peer.plans and peer.joints, 90), peer.reports
        r = peer.reports[4]
        assert r["source"] == "design" and r["refused"] is False and r["verified"] is True, r
        assert r["success"] is True and r["task_success"] is True and r["milestones"] == good["evaluation"]["milestones"], r.get("reasons")
        peer.spin(1.0)
        assert len(peer.plans) == 1 and peer.commands == [] and len(peer.reports) == 5, peer.reports[5:]
        assert sorted(x["sequence"] for x in peer.reports) == [1, 2, 3, 4, 5]
    finally:
        peer.close()
        stop(proc)
    assert proc.returncode == 0


@pytest.mark.timeout(90)
def test_unsafe_settings_stop_the_executor_at_start():
    cases = {   # the parameter each refusal names: (parameters)
        "preview_unverified": ["arm_interface:=joint_trajectory_controller", "base_pose:=[-0.6, 0.0, -0.1, 0.0]",
                               "preview_unverified:=true"],
        "base_pose": ["arm_interface:=joint_trajectory_controller"],
        "trajectory_scene": ["execute_bare_trajectories:=true"],
        "max_plan_points": ["max_plan_points:=abc"],
        "queue_policy": ["queue_policy:=oldest_wins"],
    }
    procs = {name: start_executor(DOMAIN, *params) for name, params in cases.items()}
    for name, proc in procs.items():
        out = wait_exit(proc, 60)
        assert proc.returncode == 2, f"{name}: exit {proc.returncode}: {out[-2000:]}"
        assert f"parameter {name}:" in out and "Traceback" not in out, out[-2000:]

