"""Stage-1 optimizers behind one registry.

Every optimizer searches one stage's knot block (hot_core.optimize.stage1): it is
called as search(problem, settings, seed, budget_steps, max_iterations) and returns
(loss, z, passed). The registry names each one, the function, and the key of the
task YAML's optimizer.<name> section that caps its generations or iterations per stage. The command
line's choices come from here; the functions load on first use, so listing the
names imports no simulator.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass


@dataclass(frozen=True)
class StageOptimizer:
    name: str
    search: str        # "module:function" of the stage search
    steps_key: str     # optimizer.<name>.<steps_key>: per-stage caps (generations, iterations)
    summary: str

    def load(self):
        module, function = self.search.split(":")
        return getattr(importlib.import_module(module), function)


OPTIMIZERS = {o.name: o for o in (
    StageOptimizer("cma", "hot_core.optimize.stage1:cma_stage", "max_generations",
                   "CMA-ES on the stage's knots scaled to [-1, 1], one batched rollout per generation"),
    StageOptimizer("trust_region", "hot_core.optimize.stage1:trust_region_stage", "max_iterations",
                   "trust-region descent on one batch of forward finite differences, batched line search"),
)}


def optimizer_names() -> list[str]:
    return list(OPTIMIZERS)


def stage_optimizer(name: str) -> StageOptimizer:
    if name not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {name!r}")
    return OPTIMIZERS[name]
