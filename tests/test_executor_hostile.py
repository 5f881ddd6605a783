"""The executor under hostile input, over real DDS: JSON nested 100,000 deep, integers of 401
digits, numbers beyond a float, a 20 MB string, a trajectory at the validation limits (36,001
points over 3,600 s), NaN and infinity in every part of a Design, a burst of 200 Designs in
10 s, 30 Design + trajectory pairs in 3 s, and an attempt to change every setting through
the parameter services. The node stays up, every input gets exactly one report, nothing is
commanded twice or without its checks, and its memory stays under 1 GB."""
import json
import time

import pytest
from processes import domain_id, stop

pytest.importorskip("rclpy")
from executor_peer import (Peer, memory_kb, start_executor, unverified_design,  # noqa: E402
                           verified_design)
from rcl_interfaces.srv import GetParameters, SetParameters  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from hot_core.arm import synthetic  # noqa: E402

DOMAIN = domain_id(76)
MEMORY_CAP_KB = 1024 * 1024


def _poses(n, duration):
    return {"t": [duration * k / (n - 1) for k in range(n)], "position": [[0.0, 0.0, 0.2]] * n,
            "quaternion": [[0.7071068, 0.0, 0.0, 0.7071068]] * n}


def _with(doc, path, value):
    """A copy of `doc` with the value at `path` (keys and indices) replaced."""
    out = json.loads(json.dumps(doc))
    x = out
    for k in path[:-1]:
        x = x[k]
    x[path[-1]] = value
    return out


@pytest.fixture(scope="module")
def executor():
    proc = start_executor(DOMAIN, "realtime_factor:=0.0", "task_scene:=false", "execute_bare_trajectories:=true",
                          "trajectory_grace_s:=1.0")
    peer = Peer(DOMAIN, (proc,))
    peer.wait_matched()
    yield proc, peer
    peer.close()
    stop(proc)
    print(proc.output()[-3000:])


def _expect(peer, n, timeout):
    """Wait for n reports in all; the executor's sequence numbers are then exactly 1..n."""
    if not peer.spin_until(lambda: len(peer.reports) >= n, timeout):
        missing = sorted(set(range(1, n + 1)) - {r["sequence"] for r in peer.reports})
        raise AssertionError(f"{len(peer.reports)} reports of {n}; none for {missing[:20]}")
    peer.spin(0.3)
    seqs = sorted(r["sequence"] for r in peer.reports)
    assert seqs == list(range(1, n + 1)), f"an input without its one report: {seqs[-10:]} of {n}"
    return peer.reports


@pytest.mark.timeout(300)
def test_hostile_inputs_each_get_one_report_and_the_node_stays_up(executor):
    proc, peer = executor
    good, plain = verified_design(), unverified_design()
    sent = 0
    # per topic, in the order sent (one topic keeps its order; two topics need not keep theirs):
    # the reasons each input's report may give
    expect = {"design": [], "trajectory": []}

    def send(doc, *reasons):
        nonlocal sent
        peer.design(doc)
        sent += 1
        expect["design"].append(reasons)

    def send_traj(traj, *reasons):
        nonlocal sent
        peer.trajectory(traj)
        sent += 1
        expect["trajectory"].append(reasons)

    def expected(r):
        """The reasons allowed for report r: its place among its topic's reports."""
        same = sorted(x["sequence"] for x in peer.reports if x["source"] == r["source"])
        return expect[r["source"]][same.index(r["sequence"])]

    # 1. malformed text: nesting, long integers, numbers beyond a float, size, not an object
    t0 = time.monotonic()
    send("[" * 100_000, "too_deep")
    send('{"a":' * 50_000 + "1" + "}" * 50_000, "too_deep")
    send('{"trajectory": {"t": [' + "9" * 401 + ', 1.0], "position": [[0,0,0.2],[0,0,0.2]], '
         '"quaternion": [[1,0,0,0],[1,0,0,0]]}}', "invalid")
    send(_with(good, ("trajectory", "t", 5), 10 ** 39), "invalid", "disagreement")
    send('{"trajectory": {"t": [0, 1e999], "position": [[0,0,0.2],[0,0,0.2]], "quaternion": [[1,0,0,0],[1,0,0,0]]}}',
         "invalid")
    send({"trajectory": {"t": [0.0, 1e308], "position": [[0, 0, 0.2]] * 2, "quaternion": [[1, 0, 0, 0]] * 2}},
         "over_limit")
    send({"trajectory": {"t": [0.0, 1.0], "position": [[1e300, 0, 0.2]] * 2, "quaternion": [[1, 0, 0, 0]] * 2}},
         "invalid")
    send("x" * (20 * 1024 * 1024), "too_large")
    send(json.dumps("y" * (15 * 1024 * 1024)), "invalid")
    send("not json at all {", "invalid")
    send("[]", "invalid")
    # 2. a trajectory at the validation limits (36,001 points over 3,600 s): refused before planning
    send({"trajectory": _poses(36_001, 3600.0)}, "over_limit")
    send_traj(_poses(36_001, 3600.0), "over_limit")
    send({"trajectory": _poses(1001, 3600.0)}, "over_limit")
    # the largest hot/trajectory the size cap lets through (80 bytes a point serialized: 200,000
    # points, 16 MB, deserialized and refused by its length), and one beyond it (never deserialized)
    send_traj(_poses(200_000, 100.0), "over_limit")
    send_traj(_poses(220_000, 100.0), "too_large")
    # 3. NaN and infinity in every part of a Design
    for path, value in ((("trajectory", "t", 3), float("nan")), (("trajectory", "position", 7, 1), float("inf")),
                        (("trajectory", "quaternion", 2, 0), float("-inf")), (("action", "values", 2, 1), float("nan")),
                        (("action", "horizon_s"), float("inf")), (("shape",), {"offsets": [[0.0, float("nan")]]}),
                        (("evaluation", "loss"), float("nan")), (("provenance", "wall_s"), float("inf"))):
        send(_with(good, path, value), "invalid")
    bad = synthetic.line()
    bad["position"][7][1] = float("nan")
    send_traj(bad, "invalid")
    # 4. other Designs that must not run: not verified, no motion, an action for another horizon
    send(plain, "unverified")
    send(_with(good, ("trajectory",), None) | {"action": None}, "no_trajectory")
    send(_with(good, ("action", "horizon_s"), 5.0), "disagreement")
    send(_with(good, ("schema",), "hot.other"), "invalid")
    send(_with(good, ("structure", "links", 0, "parent"), 10 ** 30), "invalid")
    reports = _expect(peer, sent, 120)
    for r in reports:
        assert r["refused"] is True and r["reason"] in expected(r), (expected(r), r)
    print(f"{sent} malformed inputs refused in {time.monotonic() - t0:.1f} s")
    assert peer.plans == [] and peer.joints == [] and peer.commands == []
    nan_t = [r for r in reports if r["source"] == "design"][13]     # the 14th Design sent
    assert "NaN" in nan_t["message"] and "trajectory.t[3]" in nan_t["message"], nan_t

    # 5. a burst of 200 Designs in 10 s, one in ten verified: each reported, each verified one run or superseded
    t0 = time.monotonic()
    first = sent + 1
    for k in range(200):
        send(good if k % 10 == 0 else plain, *(("superseded", "dropped", None) if k % 10 == 0 else ("unverified",)))
        peer.spin_until(lambda: time.monotonic() >= t0 + 0.05 * (k + 1), 1.0)
    reports = _expect(peer, sent, 120)
    burst = [r for r in reports if r["sequence"] >= first]
    ran = [r for r in burst if r["refused"] is False and not r.get("cut")]
    assert all(r["reason"] in expected(r) for r in burst if r["refused"]), \
        [r for r in burst if r["refused"] and r["reason"] not in expected(r)][:3]
    assert ran and all(r["verified"] is True and r["success"] is True for r in ran)
    print(f"burst of 200 Designs: {len(ran)} executed, all reported within {time.monotonic() - t0:.1f} s")

    # 6. 30 Design + trajectory pairs in 3 s: each copy on hot/trajectory skipped, never executed
    t0 = time.monotonic()
    plans_before = len(peer.plans)
    first = sent + 1
    for k in range(30):
        send(good, "superseded", "dropped", None)
        send_traj(good["trajectory"], "duplicate")
        peer.spin_until(lambda: time.monotonic() >= t0 + 0.1 * (k + 1), 1.0)
    reports = _expect(peer, sent, 120)
    pairs = [r for r in reports if r["sequence"] >= first]
    copies = [r for r in pairs if r["source"] == "trajectory"]
    assert len(copies) == 30 and all(r["refused"] and r["reason"] == "duplicate" for r in copies), copies[:3]
    ran = [r for r in pairs if r["refused"] is False]      # executed, or cut by a newer one while it played
    peer.spin(0.5)
    # what was commanded is what was reported as commanded: one plan each, none for a copy
    assert len(peer.plans) - plans_before == len(ran) and all(r["source"] == "design" for r in ran)
    print(f"30 pairs: {len(ran)} Designs executed, 30 copies skipped, in {time.monotonic() - t0:.1f} s")

    # 7. every setting, flipped through the parameter service: each refused, nothing changed
    names = [n for n in _parameter_names(peer)]
    flipped = [Parameter(n, value=_flip(v)) for n, v in names]
    client = peer.node.create_client(SetParameters, "hot_executor/set_parameters")
    assert client.wait_for_service(timeout_sec=10)
    future = client.call_async(SetParameters.Request(parameters=[p.to_parameter_msg() for p in flipped]))
    assert peer.spin_until(future.done, 20)
    results = future.result().results
    assert len(results) == len(flipped) and not any(r.successful for r in results), \
        [(p.name, r.reason) for p, r in zip(flipped, results) if r.successful]
    assert repr(_parameter_names(peer)) == repr(names)
    log = proc.output()
    for name in ("task_scene", "base_pose", "max_plan_points", "preview_unverified", "execute_bare_trajectories"):
        assert f"refused a change of parameter {name}" in log, name
    send(plain, "unverified")      # preview_unverified is still off
    _expect(peer, sent, 30)
    assert peer.reports[-1]["reason"] == "unverified"

    assert proc.poll() is None
    mem = memory_kb(proc.pid)
    print(f"executor memory: peak {mem['VmHWM'] / 1024:.0f} MB, now {mem['VmRSS'] / 1024:.0f} MB")
    assert mem["VmHWM"] < MEMORY_CAP_KB, mem


def _parameter_names(peer):
    """(name, value) of every parameter the executor declares, read through its services."""
    from rcl_interfaces.srv import ListParameters
    lst = peer.node.create_client(ListParameters, "hot_executor/list_parameters")
    get = peer.node.create_client(GetParameters, "hot_executor/get_parameters")
    assert lst.wait_for_service(timeout_sec=10) and get.wait_for_service(timeout_sec=10)
    f = lst.call_async(ListParameters.Request())
    assert peer.spin_until(f.done, 10)
    names = [n for n in f.result().result.names if n != "use_sim_time"]
    g = get.call_async(GetParameters.Request(names=names))
    assert peer.spin_until(g.done, 10)
    return [(n, Parameter.from_parameter_msg(_msg(n, v)).value) for n, v in zip(names, g.result().values)]


def _msg(name, value):
    from rcl_interfaces.msg import Parameter as ParameterMsg
    return ParameterMsg(name=name, value=value)


def _flip(v):
    if isinstance(v, bool):
        return not v
    if isinstance(v, (int, float)):
        return v + 1 if v == v else 0.0
    if isinstance(v, str):
        return v + "_changed"
    return [1.0, 2.0, 3.0, 4.0]
