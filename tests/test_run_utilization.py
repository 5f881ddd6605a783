"""Scheduling keeps two local workers busy: with one job prefetched per worker the gaps
while the coordinator stores, observes and proposes do not idle them (goal >= 90 %)."""
from hot_core.run import DesignRun, RunStore


def test_two_local_workers_stay_busy(tmp_path):
    dr = DesignRun.create("holding", tmp_path / "u", budget=30, calibration=6, backend="local", workers=2,
                          evaluator="hot_core.run.evaluators:synthetic",
                          evaluator_options={"sleep_s": 0.3, "success_rate": 0.0}, progress=False)
    s = dr.run()
    assert s["evaluations"] == 30 and s["workers"] == 2
    assert s["worker_utilization"] >= 0.9, s
    store = RunStore(tmp_path / "u", create=False)
    workers = {r["worker"] for r in store.rows()}
    store.close()
    assert len(workers) == 2  # both did work
