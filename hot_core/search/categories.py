"""Evaluation outcomes, milestone categories and the calibrated prior.

An outcome maps to a category in 0..L, where L = sum_j (bins_j + 1) over the
task's stages: each stage is split by progress thresholds learned from the
calibration runs, success is L, and an invalid evaluation carries no evidence.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Outcome:
    """What one evaluation reports back to the searcher.

    milestones: stages passed in order (0..stages); progress: within the first
    unpassed stage, in [0, 1]; valid=False means the evaluation crashed or
    returned a non-finite score (no evidence); feasible=False means the tool
    violated a hard constraint (category 0).
    """
    milestones: int
    progress: float = 0.0
    success: bool = False
    valid: bool = True
    feasible: bool = True

    def check(self, stages: int) -> "Outcome":
        if not self.valid:
            return self
        if isinstance(self.milestones, bool) or int(self.milestones) != self.milestones:
            raise ValueError(f"outcome milestones must be an integer, got {self.milestones!r}")
        if not 0 <= self.milestones <= stages:
            raise ValueError(f"outcome milestones {self.milestones} outside 0..{stages}")
        if not (math.isfinite(self.progress) and 0.0 <= self.progress <= 1.0):
            raise ValueError(f"outcome progress must be a finite number in [0, 1], got {self.progress!r}")
        if self.success and self.milestones != stages:
            raise ValueError(f"a successful outcome must pass all {stages} stages, got {self.milestones}")
        return self

    def as_dict(self) -> dict:
        return {"milestones": int(self.milestones), "progress": float(self.progress),
                "success": bool(self.success), "valid": bool(self.valid), "feasible": bool(self.feasible)}


@dataclass
class Calibration:
    """Progress bins per stage and the hazard prior built from calibration outcomes."""
    stages: int
    thresholds: list[list[float]]
    category_counts: list[int]
    at_risk: list[int]
    survived: list[int]
    continuation_means: list[float]
    kappa: float
    smoothing: float
    bins_source: str = "auto"
    runs: int = 0
    accepted: int = 0
    offsets: list[int] = field(default_factory=list)

    def __post_init__(self):
        if len(self.thresholds) != self.stages:
            raise ValueError("one threshold list per stage is required")
        self.offsets = [0]
        for th in self.thresholds:
            self.offsets.append(self.offsets[-1] + len(th) + 1)

    @property
    def levels(self) -> int:
        """L: the number of hazard levels (success is category L)."""
        return self.offsets[-1]

    @property
    def alpha0(self) -> np.ndarray:
        return self.kappa * (1.0 - np.asarray(self.continuation_means))

    @property
    def beta0(self) -> np.ndarray:
        return self.kappa * np.asarray(self.continuation_means)

    @property
    def prior_success_mean(self) -> float:
        return float(np.prod(self.continuation_means))

    def category(self, outcome: Outcome) -> int | None:
        """The outcome's category, or None for an invalid evaluation (no evidence)."""
        outcome.check(self.stages)
        if not outcome.valid:
            return None
        L = self.levels
        if outcome.success:
            return L
        if not outcome.feasible:
            return 0
        m = int(outcome.milestones)
        if m == self.stages:
            return L - 1
        th = self.thresholds[m]
        return self.offsets[m] + int(sum(1 for t in th if t <= outcome.progress))

    def as_dict(self) -> dict:
        return {"format": "hot-search-calibration-v1", "stages": self.stages,
                "bins_per_stage": [len(t) for t in self.thresholds], "bins_source": self.bins_source,
                "progress_thresholds": self.thresholds, "category_counts": self.category_counts,
                "hazard_at_risk_counts": self.at_risk, "hazard_survival_counts": self.survived,
                "continuation_prior_means": self.continuation_means,
                "prior_strength": self.kappa, "smoothing": self.smoothing,
                "prior_success_mean": self.prior_success_mean, "runs": self.runs, "accepted": self.accepted}


def calibrate(outcomes, stages: int, kappa: float, smoothing: float, max_bins: int = 2,
              bins_per_stage=None, threshold_samples: str = "interior") -> Calibration:
    """Build the bins and the prior from the calibration outcomes (valid or not).

    bins_per_stage: a fixed list (one entry per stage) or None for automatic
    bins, min(max_bins, unique samples - 1). A stage without threshold samples
    gets no bins, whatever was asked.
    """
    if stages < 1:
        raise ValueError("a task needs at least one stage")
    if kappa <= 0:
        raise ValueError("prior strength kappa must be positive")
    if threshold_samples not in ("interior", "all"):
        raise ValueError("threshold_samples must be 'interior' or 'all'")
    if bins_per_stage is not None and len(bins_per_stage) != stages:
        raise ValueError(f"bins_per_stage needs {stages} entries, got {len(bins_per_stage)}")
    outcomes = [o.check(stages) for o in outcomes]
    accepted = [o for o in outcomes if o.valid]
    thresholds = []
    for j in range(stages):
        samples = [o.progress for o in accepted
                   if not o.success and o.feasible and o.milestones == j]
        if threshold_samples == "interior":
            samples = [p for p in samples if 0.0 < p < 1.0]
        uniq = len(set(samples))
        if bins_per_stage is not None:
            bins = int(bins_per_stage[j])
        else:
            bins = max(0, min(max_bins, uniq - 1))
        if not samples:
            bins = 0
        qs = [k / (bins + 1) for k in range(1, bins + 1)]
        thresholds.append([float(x) for x in np.quantile(np.asarray(samples), qs)] if bins else [])
    cal = Calibration(stages=stages, thresholds=thresholds, category_counts=[], at_risk=[], survived=[],
                      continuation_means=[], kappa=float(kappa), smoothing=float(smoothing),
                      bins_source="config" if bins_per_stage is not None else "auto",
                      runs=len(outcomes), accepted=len(accepted))
    L = cal.levels
    cats = np.array([cal.category(o) for o in accepted], dtype=np.int64)
    counts = np.bincount(cats, minlength=L + 1) if len(cats) else np.zeros(L + 1, np.int64)
    cal.category_counts = [int(x) for x in counts]
    cal.at_risk, cal.survived, cal.continuation_means = hazard_prior(cal.category_counts, smoothing)
    return cal


def hazard_prior(category_counts, smoothing: float):
    """at-risk and survival counts per level, and smoothed continuation means.

    category_counts has L + 1 entries (categories 0..L, L = success).
    """
    counts = np.asarray(category_counts, np.int64)
    at_risk, survived, means = [], [], []
    for l in range(len(counts) - 1):
        a, s = int(counts[l:].sum()), int(counts[l + 1:].sum())
        at_risk.append(a)
        survived.append(s)
        # an unobserved level gets an even prior rather than a made-up one
        means.append(0.5 if a == 0 else float((s + smoothing) / (a + 2 * smoothing)))
    return at_risk, survived, means
