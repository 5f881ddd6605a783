"""The paper's Fig. 3 for one run: the rolling fraction of evaluations reaching each
milestone level, the calibration boundary, and a tick at every success."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from hot_core.run.config import run_config
from hot_core.run.store import RunStore, find_run_dir


def rolling_fractions(milestones: np.ndarray, levels: int, window: int) -> np.ndarray:
    """[levels, n]: at evaluation i, the fraction of the last `window` evaluations
    (fewer at the start) whose milestone count is at least level l + 1."""
    n = len(milestones)
    out = np.zeros((levels, n))
    if n == 0:
        return out
    idx = np.arange(n)
    lo = np.maximum(0, idx - window + 1)
    for l in range(levels):
        c = np.concatenate([[0], np.cumsum(milestones >= l + 1)])
        out[l] = (c[idx + 1] - c[lo]) / (idx + 1 - lo)
    return out


def plot_run(run_dir, out_png=None, window: int | None = None) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = run_config()["plot"]
    window = int(window or cfg["window"])
    if window < 1:
        raise ValueError(f"window must be at least 1 evaluation, got {window}")
    run_dir = find_run_dir(run_dir)
    store = RunStore(run_dir, create=False)
    try:
        rows, settings = store.rows(), store.settings()
    finally:
        store.close()
    if not rows:
        raise ValueError(f"{run_dir}: the run has no finished evaluations to plot")
    names = _milestone_names(settings["task"])
    levels = max([len(names)] + [int(r["milestones_total"] or 0) for r in rows] + [int(r["milestones"]) for r in rows])
    if len(names) < levels:
        names = names + [f"milestone {i + 1}" for i in range(len(names), levels)]
    # Invalid evaluations reached nothing: they stay in the denominator, as the compute they cost.
    m = np.array([r["milestones"] if r["valid"] else 0 for r in rows])
    x = np.array([r["eval_index"] for r in rows])
    frac = rolling_fractions(m, levels, window)
    fig, ax = plt.subplots(figsize=tuple(cfg["size_in"]))
    colors = plt.cm.viridis(np.linspace(0.15, 0.85, levels))
    for l in range(levels):
        ax.plot(x, frac[l], color=colors[l], lw=1.6, label=f"≥ {l + 1}: {names[l]}")
    cal = int(settings.get("calibration", 0))
    if 0 < cal < x[-1]:
        ax.axvline(cal + 0.5, color="0.3", ls="--", lw=1.0)
        ax.text(cal + 0.5, 0.97, " guided \u2192", transform=ax.get_xaxis_transform(), fontsize=8, va="top", color="0.3")
        ax.text(cal + 0.5, 0.97, "\u2190 calibration ", transform=ax.get_xaxis_transform(), fontsize=8, va="top",
                ha="right", color="0.3")
    succ = x[np.array([bool(r["success"]) for r in rows])]
    if len(succ):
        ax.plot(succ, np.full(len(succ), -0.04), "|", color="crimson", ms=10, mew=1.5, clip_on=False,
                label=f"success ({len(succ)})")
    ax.set_xlim(0.5, max(x[-1], 1) + 0.5)
    ax.set_ylim(-0.07, 1.0)
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"fraction reaching milestone ({window}-evaluation window)")
    ax.set_title(f"{settings['task']}: {len(rows)} evaluations, {settings.get('method', '')}, seed {settings.get('seed')}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False)
    ax.grid(alpha=0.25)
    fig.tight_layout()
    out = Path(out_png) if out_png else Path(run_dir) / "milestones.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=int(cfg["dpi"]))
    plt.close(fig)
    return out


def _milestone_names(task: str) -> list[str]:
    from hot_core.run.design_run import milestone_names
    try:
        return milestone_names(task)
    except (FileNotFoundError, ValueError):
        return []
