"""The Ray backend runs a small search end to end on a private local Ray instance
(ray.init(num_cpus=2, include_dashboard=False)), with a fault on the way."""
import pytest

from hot_core.run import DesignRun, RunStore

ray = pytest.importorskip("ray")


def test_ray_backend_small_search_end_to_end(tmp_path):
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False)
    try:
        seen = []
        dr = DesignRun.create("holding", tmp_path / "ray", budget=14, calibration=6, backend="ray", workers=2,
                              evaluator="hot_core.run.evaluators:faulty", timeout_s=12.0,  # generous: cold Ray workers import MuJoCo first
                              evaluator_options={"raise_on": [2], "hang_on": [5], "sleep_s": 0.05,
                                                 "success_rate": 0.0},
                              progress=False, on_evaluation=lambda ev, design: seen.append(ev))
        s = dr.run()
        assert ray.is_initialized()  # the backend leaves a Ray instance it did not start running
    finally:
        ray.shutdown()
    assert s["backend"] == "ray" and s["evaluations"] == 14 and s["status"] == "finished"
    assert s["invalid"] == 2 and "raised RuntimeError" in s["invalid_reasons"]
    assert any(k.startswith("timed out after 12 s; ray task cancelled") for k in s["invalid_reasons"])
    assert [e["eval_index"] for e in seen] == list(range(1, 15))
    assert {e["phase"] for e in seen} == {"calibration", "guided"}
    store = RunStore(tmp_path / "ray", create=False)
    rows = store.rows()
    store.close()
    # evaluations ran in Ray worker processes, not in this one
    import os
    workers = {r["worker"] for r in rows}
    assert workers and all(not w.endswith(f":{os.getpid()}") for w in workers)
    assert len({r["space_id"] for r in rows}) == 14
