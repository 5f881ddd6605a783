"""The size estimator for spaces too large to sweep, checked where the exact answer is known."""
from hot_core.tasks import load_task
from hot_core.space import Space, count_space
from hot_core.space.estimate import estimate_space


def test_estimate_brackets_the_exact_count():
    g = load_task("holding").grammar(max_head_links=2)
    exact = count_space(g).summary()
    est = estimate_space(g, samples=300, seed=3)
    for key in ("terminals", "nodes", "edges"):
        err = abs(est[key] - exact[key])
        assert err <= 4 * est[f"{key}_stderr"] + 1, (key, est[key], exact[key])
        assert est[f"{key}_stderr"] < 0.15 * exact[key]


def test_count_cache_round_trip(tmp_path, monkeypatch):
    monkeypatch.setenv("HOT_CACHE_DIR", str(tmp_path))
    fresh = Space.for_task("holding", max_head_links=2, assets=["cube", "small_cuboid"])
    n = fresh.terminal_count()
    assert list(tmp_path.glob("space-*.npz"))
    cached = Space.for_task("holding", max_head_links=2, assets=["cube", "small_cuboid"])
    cached._nodes.clear()
    assert cached.count().summary()["terminals"] == n
    for i in (0, n // 2, n - 1):
        assert cached.terminal_at(i).key == fresh.terminal_at(i).key
