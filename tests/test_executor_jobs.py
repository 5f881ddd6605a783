"""One job at a time, bounded and current, over real DDS with the arm playing in real time: a
verified Design sent during a minute-long job cuts it (superseded) and is executed at once;
hot/arm/cancel stops the running job and drops the waiting ones; a full queue drops its
oldest job; SIGTERM reports the running job and the backlog. Every drop has its report."""
import signal
import time

import pytest
from processes import domain_id, stop

pytest.importorskip("rclpy")
from executor_peer import Peer, start_executor, verified_design  # noqa: E402
from std_srvs.srv import Trigger  # noqa: E402

from hot_core.arm import synthetic  # noqa: E402

DOMAIN = domain_id(86)
LONG = synthetic.circle(duration=60.0, turns=6.0)             # a minute of motion, 6001 points
SHORT = [synthetic.line(length=0.1 + 0.01 * k, duration=1.0) for k in range(3)]


@pytest.mark.timeout(150)
def test_long_jobs_are_cut_cancelled_dropped_and_reported():
    good = verified_design()
    proc = start_executor(DOMAIN, "realtime_factor:=1.0", "task_scene:=false", "execute_bare_trajectories:=true",
                          "trajectory_grace_s:=0.0", "queue_max_jobs:=2")
    peer = Peer(DOMAIN, (proc,))
    try:
        peer.wait_matched()
        cancel = peer.node.create_client(Trigger, "hot/arm/cancel")
        assert cancel.wait_for_service(timeout_sec=10)

        def long_job_started():
            n = len(peer.plans)
            peer.trajectory(LONG)
            assert peer.spin_until(lambda: len(peer.plans) > n, 60), peer.reports[-3:]
            peer.spin(1.0)                       # it plays

        def reports_of(source):
            return [r for r in peer.reports if r["source"] == source]

        # 1. a verified Design during a long job: the job is cut at once, the Design executed
        long_job_started()
        t0 = time.monotonic()
        peer.design(good)
        assert peer.spin_until(lambda: any(r.get("cut") for r in peer.reports), 10), peer.reports
        cut_s = time.monotonic() - t0
        assert peer.spin_until(lambda: reports_of("design"), 60), peer.reports
        design_s = time.monotonic() - t0
        r = reports_of("trajectory")[-1]
        assert r["cut"] is True and r["reason"] == "superseded" and r["success"] is False, r
        assert "playback stopped at" in r["message"], r
        d = reports_of("design")[-1]
        assert d["refused"] is False and d["success"] is True, d
        print(f"a minute-long job cut {cut_s:.2f} s after a verified Design arrived; the Design "
              f"({d['duration_s']:.1f} s of motion, played in real time) reported {design_s:.2f} s after")
        assert cut_s < 2.0 and design_s < d["duration_s"] + 10.0

        # 2. hot/arm/cancel: the running job stops, the waiting ones are dropped, each reported
        n = len(peer.reports)
        long_job_started()
        peer.trajectory(SHORT[0])
        peer.trajectory(SHORT[1])
        peer.spin(0.5)
        future = cancel.call_async(Trigger.Request())
        assert peer.spin_until(future.done, 10) and future.result().success
        assert peer.spin_until(lambda: len(peer.reports) >= n + 3, 10), peer.reports[n:]
        got = peer.reports[n:]
        assert sorted(r["reason"] for r in got) == ["cancelled"] * 3, got
        assert sum(bool(r.get("cut")) for r in got) == 1 and future.result().message.count("dropped #") == 2

        # 3. a full queue (2 jobs) drops its oldest waiting job, reported; 4. SIGTERM with a job
        #    running and two waiting: all three reported, the node exits 0
        n = len(peer.reports)
        long_job_started()
        for traj in SHORT:
            peer.trajectory(traj)
        assert peer.spin_until(lambda: len(peer.reports) >= n + 1, 10), peer.reports[n:]
        r = peer.reports[n]
        assert r["reason"] == "dropped" and "newer" in r["message"], r
        proc.send_signal(signal.SIGTERM)
        assert peer.spin_until(lambda: len(peer.reports) >= n + 4 or proc.poll() is not None, 30)
        peer.procs = []
        peer.spin_until(lambda: len(peer.reports) >= n + 4, 5)
        got = peer.reports[n + 1:]
        assert sorted(r["reason"] for r in got) == ["shutdown"] * 3, got
        assert sum(bool(r.get("cut")) for r in got) == 1
        proc.wait(timeout=30)
        assert proc.returncode == 0, proc.output()[-3000:]
        assert "shut down with 2 input(s) not executed" in proc.output()
        # every input has its one report
        assert sorted(r["sequence"] for r in peer.reports) == list(range(1, len(peer.reports) + 1))
    finally:
        peer.close()
        if proc.poll() is None:
            stop(proc)
