"""Synthetic and replay oracles, the exact random-FSI shortcut, and the bench CLI."""
import csv
import json

import numpy as np
import pytest

from hot_core.search.oracles import ReplayOracle, random_fsi_median, terminal_id
from planted_oracle import SyntheticOracle
from hot_core.search.toy import ToySpace


@pytest.fixture(scope="module")
def space():
    return ToySpace(n_items=10, max_links=3)


def test_synthetic_oracle_is_deterministic_and_planted(space):
    a = SyntheticOracle(space, 7, 3, success_density=0.003)
    b = SyntheticOracle(space, 7, 3, success_density=0.003)
    c = SyntheticOracle(space, 8, 3, success_density=0.003)
    terms = space.terminals()
    oa, ob = [a(t) for t in terms], [b(t) for t in terms]
    assert oa == ob
    assert oa != [c(t) for t in terms]
    wins = [t.key for t, o in zip(terms, oa) if o.success]
    assert sorted(wins) == sorted(p.key for p in a.prototypes)
    assert len(wins) == a.successes == max(1, round(0.003 * space.terminal_count()))
    # later milestones are rarer: planted structure, not noise
    counts = np.bincount([o.milestones for o in oa if o.valid], minlength=4)
    assert counts[0] > counts[1] > counts[2] > 0 and counts[3] == a.successes
    invalid = sum(not o.valid for o in oa) / len(oa)
    assert 0.01 < invalid < 0.12
    # a terminal that shares the prototype's boxes progresses further than one that shares none
    p = a.prototypes[0]
    near = [o for t, o in zip(terms, oa) if t.key[1] == p.key[1] and set(t.key[2]) & set(p.key[2])]
    far = [o for t, o in zip(terms, oa) if t.key[1] != p.key[1]]
    assert np.mean([o.milestones for o in near]) > np.mean([o.milestones for o in far])


def test_random_fsi_shortcut_matches_exact_median(space):
    o = SyntheticOracle(space, 1, 3, success_density=0.002)
    T, S = o.terminals, o.successes
    rng = np.random.default_rng(0)
    draws = [o.random_fsi(rng) for _ in range(4000)]
    assert min(draws) >= 1 and max(draws) <= T - S + 1
    assert np.median(draws) == pytest.approx(random_fsi_median(T, S), rel=0.08)
    assert random_fsi_median(1000, 1) == 500          # one success: uniform rank
    assert random_fsi_median(10, 10) == 1


def test_replay_oracle_reads_records(tmp_path, space):
    terms = space.terminals()[:3]
    path = tmp_path / "evals.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["terminal", "milestones", "progress", "success", "valid", "feasible"])
        w.writerow([terminal_id(space, terms[0]), 3, 1.0, 1, 1, 1])
        w.writerow([terminal_id(space, terms[1]), 1, 0.25, "false", "true", "true"])
    o = ReplayOracle(space, path, 3)
    assert o(terms[0]).success and o.successes == 1
    assert o(terms[1]).milestones == 1 and o(terms[1]).progress == 0.25
    assert not o(terms[2]).valid
    bad = tmp_path / "bad.csv"
    bad.write_text("terminal,milestones\nx,1\n")
    with pytest.raises(ValueError, match="missing columns"):
        ReplayOracle(space, bad, 3)
    with pytest.raises(FileNotFoundError):
        ReplayOracle(space, tmp_path / "none.csv", 3)


def _toy_record(tmp_path):
    """A replay record of the bench's toy space: two successes, a trail of milestones."""
    sp = ToySpace(n_items=14, max_links=4)
    terms = sp.terminals()
    path = tmp_path / "toy.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["terminal", "milestones", "progress", "success", "valid", "feasible"])
        for i, t in enumerate(terms):
            _, mode, items = t.key
            ms = 3 if i in (1000, 3000) else min(2, sum(1 for it in items if it < 3))
            w.writerow([terminal_id(sp, t), ms, 0.5, int(ms == 3), 1, 1])
    return str(path), len(terms)


def test_bench_search_json_on_toy(capsys, tmp_path):
    from hot_core.cli import main
    record, T = _toy_record(tmp_path)
    rc = main(["bench", "search", "toy", "--oracle", "replay", "--record", record, "--methods", "pooled,bass2,random",
               "--seeds", "2", "--budget", "4000", "--calibration-budget", "50", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["terminals"] == T == 4740 and out["successes"] == 2
    assert out["random_fsi_median_exact"] == random_fsi_median(T, 2)
    for m in ("pooled", "bass2", "random"):
        r = out["methods"][m]
        assert r["fsi_min"] <= r["fsi_median"] <= r["fsi_max"]
        # the ratio is taken against the exact median, not the drawn random FSIs
        assert r["ratio_to_random"] == round(out["random_fsi_median_exact"] / r["fsi_median"], 2)
    assert main(["bench", "search", "toy", "--methods", "annealing"]) == 2


def test_bench_runs_do_not_depend_on_earlier_runs(capsys, tmp_path):
    from hot_core.cli import main
    record, _ = _toy_record(tmp_path)
    common = ["bench", "search", "toy", "--oracle", "replay", "--record", record, "--methods", "bass2",
              "--budget", "3000", "--calibration-budget", "40", "--json"]
    assert main(common + ["--seeds", "2"]) == 0
    both = json.loads(capsys.readouterr().out)["methods"]["bass2"]["fsi"]
    assert main(common + ["--seeds", "1", "--seed-offset", "1"]) == 0
    alone = json.loads(capsys.readouterr().out)["methods"]["bass2"]["fsi"]
    assert alone == both[1:]


def test_replay_oracle_reads_a_design_run_store(tmp_path):
    """A real design run (synthetic evaluator, holding task) replayed from its run.sqlite."""
    from hot_core.run import DesignRun, RunStore
    from hot_core.space import Space
    run_dir = tmp_path / "run"
    DesignRun.create("holding", run_dir, budget=12, calibration=6, backend="serial", stop_on_success=False,
                     evaluator="hot_core.run.evaluators:synthetic", progress=False).run()
    rows = RunStore(run_dir, create=False).rows()
    assert len(rows) == 12
    space = Space.for_task("holding")
    o = ReplayOracle(space, run_dir, 1)
    assert len(o.records) == 12 and o.successes == sum(r["success"] for r in rows)
    by_id = {terminal_id(space, t): t for t in (space.terminal_at(i) for i in range(space.terminal_count()))}
    for r in rows:
        got = o(by_id[r["space_id"]])
        assert (got.milestones, got.progress, got.success, got.valid, got.feasible) == \
            (r["milestones"], r["progress"], bool(r["success"]), bool(r["valid"]), bool(r["feasible"]))
    unseen = next(t for k, t in by_id.items() if k not in o.records)
    assert not o(unseen).valid                    # not in the record: invalid (config/search.yaml)


def test_bench_search_runs_on_a_real_tasks_geometric_oracle(capsys):
    """`hot bench search TASK --oracle geometric` on a task of the task path (the one with an
    oracle and the smallest grammar), not only on the toy space."""
    from hot_core.cli import main
    from hot_core.tasks import load_task
    from task_path import TASKS
    with_oracle = [n for n in TASKS if "oracle" in load_task(n).cfg]
    if not with_oracle:
        pytest.skip("no task with a geometric oracle on the task path")
    task = min(with_oracle, key=lambda n: (load_task(n).cfg["grammar"]["max_head_links"], n))
    capsys.readouterr()
    assert main(["bench", "search", task, "--oracle", "geometric", "--methods", "random,pooled", "--seeds", "1",
                 "--budget", "60", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["task"] == task and set(out["methods"]) == {"random", "pooled"}
