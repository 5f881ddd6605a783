"""The executor's checks without ROS (hot_core.execution.inputs, hot_core.execution.queueing):
the caps on raw text, the JSON reader's bounds, the Design screen (verification, limits,
agreement of a stored trajectory with its action), the bounded queue and the matching of a
Design's copy on hot/trajectory."""
import json
import threading

import pytest
import yaml
from task_path import any_simulated_task, stored_action

from hot_core.tasks import load_task, reference_design
from hot_core.errors import ConfigError
from hot_core.execution.inputs import (InputRefused, executor_settings, motion_key, nesting_depth,
                                       parse_document, screen_design, screen_trajectory)
from hot_core.execution.queueing import Job, JobQueue, Twins

SETTINGS = executor_settings()


def _refused(fn, *args, **kw) -> InputRefused:
    with pytest.raises(InputRefused) as info:
        fn(*args, **kw)
    return info.value


def claimed(task=None) -> dict:
    """The reference tool with its stored action and every verdict claimed (the screen reads the claims)."""
    task = task or any_simulated_task()
    d = reference_design(task)
    d.action = {"values": stored_action(task)}
    d.evaluation = {"success": True, "certified": True, "arm": {"success": True}}
    return d.to_dict()


def test_nesting_depth_counts_brackets_outside_strings_only():
    assert nesting_depth(b'{"a": [[1, 2], [3]]}') == 3
    assert nesting_depth(b'{"a": "[[[[{{{{", "b": "\\"[[[["}') == 1
    assert nesting_depth(b'["\\\\", [["x"]]]') == 3      # an escaped backslash ends before the quote
    assert nesting_depth(b"[" * 100_000) == 100_000
    assert nesting_depth(b"1") == 0


def test_raw_text_is_capped_before_it_is_parsed():
    assert _refused(parse_document, "[" * 100_000, SETTINGS).reason == "too_deep"
    assert _refused(parse_document, "x" * (SETTINGS["input"]["max_message_bytes"] + 1), SETTINGS).reason == "too_large"
    e = _refused(parse_document, '{"trajectory": {"t": [' + "9" * 401 + "]}}", SETTINGS)
    assert e.reason == "invalid" and "trajectory.t[0] is an integer of 401 digits" in str(e)
    for text, where, what in (('{"a": {"b": [1, NaN]}}', "a.b[1]", "NaN"), ('[0, 1e999]', "[1]", "Infinity"),
                              ('{"x": -Infinity}', "x", "-Infinity")):
        e = _refused(parse_document, text, SETTINGS)
        assert e.reason == "invalid" and f"{where} is {what}" in str(e), str(e)
    assert _refused(parse_document, "{nope", SETTINGS).reason == "invalid"
    assert parse_document('{"a": [1, 2.5, "NaN"]}', SETTINGS) == {"a": [1, 2.5, "NaN"]}


def test_a_trajectory_is_checked_against_the_plan_limits_before_arrays_are_built():
    n = SETTINGS["plan"]["max_points"] + 1
    e = _refused(screen_trajectory, {"t": [0.0] * n, "position": [], "quaternion": []}, SETTINGS)
    assert e.reason == "over_limit" and f"{n} points" in str(e)
    e = _refused(screen_trajectory, {"t": [0.0, 3600.0], "position": [[0, 0, 0]] * 2, "quaternion": [[1, 0, 0, 0]] * 2},
                 SETTINGS)
    assert e.reason == "over_limit" and "3600 s" in str(e)
    e = _refused(screen_trajectory, {"t": [0.0, 1.0, 1.0], "position": [[0, 0, 0]] * 3,
                                     "quaternion": [[1, 0, 0, 0]] * 3}, SETTINGS)
    assert e.reason == "invalid" and "increase strictly" in str(e)
    e = _refused(screen_trajectory, {"t": [0.0, 1.0], "position": [[0, 0, 0], [0, 10 ** 400, 0]],
                                     "quaternion": [[1, 0, 0, 0]] * 2}, SETTINGS)
    assert e.reason == "invalid"


def test_the_design_screen_runs_the_actions_motion_and_refuses_what_disagrees():
    doc = claimed()
    out = screen_design(doc, SETTINGS)
    assert out["verified"] is True and len(out["doc"]["trajectory"]["t"]) == 1 + round(
        float(load_task(any_simulated_task()).cfg["action"]["horizon_s"]) / 0.01)   # the replayed path at 100 Hz
    # the stored trajectory, when present, must be the action's motion
    doc["trajectory"] = out["doc"]["trajectory"]
    assert screen_design(doc, SETTINGS)["doc"]["trajectory"] == doc["trajectory"]
    moved = json.loads(json.dumps(doc))
    moved["trajectory"]["position"][len(moved["trajectory"]["t"]) // 2][0] += 0.002
    e = _refused(screen_design, moved, SETTINGS)
    assert e.reason == "disagreement" and "2 mm" in str(e)
    turned = json.loads(json.dumps(doc))
    turned["trajectory"]["t"] = [t * 1.01 for t in turned["trajectory"]["t"]]
    assert _refused(screen_design, turned, SETTINGS).reason == "disagreement"
    other = json.loads(json.dumps(doc))
    other["action"]["values"] = other["action"]["values"][:-1]
    assert _refused(screen_design, other, SETTINGS).reason == "invalid"
    # unverified: refused unless previewed
    plain = json.loads(json.dumps(doc))
    plain["evaluation"]["certified"] = False
    e = _refused(screen_design, plain, SETTINGS)
    assert e.reason == "unverified" and "not certified" in str(e)
    assert screen_design(plain, SETTINGS, preview_unverified=True)["verified"] is False


def test_the_queue_drops_or_refuses_and_says_which():
    q = JobQueue(2, "newest_wins")
    jobs = [Job(k, "design", 0.0) for k in range(4)]
    assert q.put(jobs[0]) == (True, []) and q.put(jobs[1]) == (True, [])
    assert q.put(jobs[2]) == (True, [jobs[0]])
    q = JobQueue(2, "reject_when_full")
    q.put(jobs[0])
    q.put(jobs[1])
    assert q.put(jobs[2]) == (False, [jobs[2]])
    assert q.get(0.01) is jobs[0] and q.close() == [jobs[1]] and q.put(jobs[3]) == (False, [jobs[3]])
    with pytest.raises(ValueError):
        JobQueue(2, "oldest_wins")
    job = Job(1, "design", 0.0)
    assert job.cut_with("superseded", "a") and not job.cut_with("cancelled", "b") and job.cut_reason == "superseded"
    assert isinstance(job.cut, threading.Event) and job.cut.is_set()


def test_a_designs_copy_matches_only_within_the_grace_time():
    traj = {"t": [0.0, 0.5, 1.0], "position": [[0, 0, 0.1]] * 3, "quaternion": [[1, 0, 0, 0]] * 3}
    key = motion_key(traj)
    twins = Twins(grace_s=1.0)

    def trajectory(seq, received, t=traj):
        job = Job(seq, "trajectory", received)
        job.key = motion_key(t)
        return job
    # the copy first, its Design 0.2 s later: matched when the Design arrives
    early = trajectory(1, 10.0)
    assert twins.trajectory(early) is None and twins.next_due() == 11.0
    assert twins.design(key, 2, 10.2) == [early] and twins.next_due() is None
    # the Design first: its copy 0.5 s later matches at once; one 1.5 s later is a new input
    assert twins.trajectory(trajectory(3, 10.7)) == (2, 10.2)
    late = trajectory(4, 11.7)
    assert twins.trajectory(late) is None and twins.due(12.0) == [] and twins.due(12.8) == [late]
    # nanosecond times on the message: the same motion within a microsecond
    t_ns = dict(traj, t=[0.0, 0.5 + 4e-10, 1.0])
    assert twins.trajectory(trajectory(5, 10.3, t_ns)) == (2, 10.2)
    other = dict(traj, position=[[0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.1]])
    assert twins.trajectory(trajectory(6, 10.3, other)) is None


def test_a_bad_executor_config_names_its_key(tmp_path):
    from hot_core import config_dir
    raw = yaml.safe_load((config_dir() / "executor.yaml").read_text())
    raw["queue"]["policy"] = "oldest_wins"
    f = tmp_path / "executor.yaml"
    f.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="queue.policy: must be one of newest_wins, reject_when_full"):
        executor_settings(f)
    del raw["queue"]
    f.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match="queue.max_jobs: missing"):
        executor_settings(f)
