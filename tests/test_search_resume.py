"""A search killed with SIGKILL and resumed from its SQLite store continues
with exactly the proposals of an uninterrupted run with the same seed."""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from hot_core.search import SearchStore, make_searcher
from planted_oracle import SyntheticOracle
from hot_core.search.toy import ToySpace

DRIVER = textwrap.dedent("""
    import os, signal, sys
    from hot_core.search import make_searcher
    from planted_oracle import SyntheticOracle
    from hot_core.search.toy import ToySpace

    def world():
        sp = ToySpace(n_items=8, max_links=3)
        return sp, SyntheticOracle(sp, 11, 3, success_density=0.002)

    def step(s, oracle):
        props = s.propose(3)
        newest = props[-1].id if props else None
        for pid, p in sorted(s.pending.items()):
            if pid != newest:
                s.observe(pid, oracle(p.terminal))
        return props

    if __name__ == "__main__":
        method, store, kill_at = sys.argv[1], sys.argv[2], int(sys.argv[3])
        sp, oracle = world()
        s = make_searcher(method, sp, 12, seed=4, store=store)
        for i in range(kill_at):
            step(s, oracle)
        s.propose(3)                      # proposed and stored, never observed
        os.kill(os.getpid(), signal.SIGKILL)
""")


@pytest.mark.parametrize("method", ["pooled", "bass2", "thompson", "uct"])
def test_kill_and_resume_continues_exactly(tmp_path, method):
    drv = tmp_path / "driver.py"
    drv.write_text(DRIVER)
    sys.path.insert(0, str(tmp_path))
    try:
        import driver
    finally:
        sys.path.remove(str(tmp_path))
    db = tmp_path / "search.sqlite"
    tests_dir = os.path.dirname(os.path.abspath(__file__))     # planted_oracle, a test fixture
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([os.getcwd(), tests_dir, env_path()]))
    r = subprocess.run([sys.executable, str(drv), method, str(db), "9"], env=env, capture_output=True)
    assert r.returncode == -signal.SIGKILL, r.stderr.decode()

    # the uninterrupted run: same calls, then the observations the killed run never made
    sp, oracle = driver.world()
    ref = make_searcher(method, sp, 12, seed=4)
    for _ in range(9):
        driver.step(ref, oracle)
    last = ref.propose(3)

    sp2, oracle2 = driver.world()
    res = make_searcher(method, sp2, 12, seed=4, store=db)
    assert sorted(res.pending) == sorted(ref.pending)
    assert res.evaluations == ref.evaluations and res.evaluations > 12
    assert [p.id for p in last] == sorted(res.pending)[-3:]
    for _ in range(6):
        a = [(p.id, p.phase, p.terminal.key) for p in driver.step(ref, oracle)]
        b = [(p.id, p.phase, p.terminal.key) for p in driver.step(res, oracle2)]
        assert a == b and a
    assert res.first_success_index == ref.first_success_index
    evals = SearchStore(db).evaluations()
    assert len(evals) == res.evaluations
    assert len({e["proposal_id"] for e in evals}) == len(evals)


def env_path():
    return os.environ.get("PYTHONPATH", "")


def test_store_refuses_other_settings(tmp_path):
    sp = ToySpace(n_items=5, max_links=2)
    db = tmp_path / "s.sqlite"
    s = make_searcher("bass2", sp, 3, seed=1, store=db)
    s.propose(2)
    with pytest.raises(ValueError, match="other settings"):
        make_searcher("bass2", sp, 3, seed=2, store=db)


def test_replay_detects_a_changed_space(tmp_path):
    db = tmp_path / "s.sqlite"
    s = make_searcher("random", ToySpace(n_items=5, max_links=2, seed=0), 3, seed=1, store=db)
    o = SyntheticOracle(s.space, 0, 3)
    for p in s.propose(3):
        s.observe(p.id, o(p.terminal))
    other = ToySpace(n_items=5, max_links=2, seed=0)
    other._terms = other._terms[::-1]   # same size, another enumeration: replay must notice
    with pytest.raises(RuntimeError, match="diverged"):
        make_searcher("random", other, 3, seed=1, store=db)
