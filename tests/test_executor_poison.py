"""Latched poison on hot/design: publishers that keep holding JSON nested 100,000 deep and a
Design whose trajectory.t holds a 401-digit integer (TRANSIENT_LOCAL: every executor that
starts receives them again). Each start refuses each of them once, with a report, and stays
up; a restarted executor does the same, and still executes a verified Design afterwards."""
import json
import signal

import pytest
from processes import domain_id, stop

pytest.importorskip("rclpy")
from executor_peer import Peer, latched, start_executor, verified_design  # noqa: E402
from std_msgs.msg import String  # noqa: E402

DOMAIN = domain_id(5)


@pytest.mark.timeout(120)
def test_a_restarted_executor_survives_the_latched_poison():
    good = verified_design()
    body = json.dumps(good)
    poisoned = body.replace('"t": [0.0,', '"t": [' + "7" * 401 + ",", 1)
    assert poisoned != body
    peer = Peer(DOMAIN)
    # two more publishers, each holding its one latched message (a depth-1 history, as the designer's)
    deep = peer.node.create_publisher(String, "hot/design", latched(1))
    digits = peer.node.create_publisher(String, "hot/design", latched(1))
    deep.publish(String(data="[" * 100_000))
    digits.publish(String(data=poisoned))
    proc = None
    try:
        for start in range(2):
            proc = start_executor(DOMAIN, "realtime_factor:=0.0", "task_scene:=false")
            peer.procs = [proc]
            peer.reports.clear()
            assert peer.spin_until(lambda: len(peer.reports) >= 2, 60), f"start {start}: {peer.reports}"
            peer.spin(2.0)
            reasons = sorted(r["reason"] for r in peer.reports)
            assert reasons == ["invalid", "too_deep"], (start, reasons)   # once each, no more
            assert any("integer of 401 digits" in r["message"] for r in peer.reports), peer.reports
            assert proc.poll() is None
            if start == 1:
                peer.design(good)
                assert peer.spin_until(lambda: len(peer.reports) >= 3, 60), peer.reports
                r = peer.reports[-1]
                assert r["refused"] is False and r["success"] is True, r
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=30)
            assert proc.returncode == 0, proc.output()[-3000:]
            assert "Traceback" not in proc.output()
    finally:
        peer.close()
        if proc is not None and proc.poll() is None:
            stop(proc)
