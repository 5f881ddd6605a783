"""Task registry: one module per task; a new task is a YAML file in config/tasks plus a
module here, registered in TASKS."""
from __future__ import annotations

import importlib

TASKS = {
    "torque_bolt": "hot_core.tasks.torque_bolt:TorqueBolt",
    "sweep_balls": "hot_core.tasks.sweep_balls:SweepBalls",
    "scoop_balls": "hot_core.tasks.scoop_balls:ScoopBalls",
    "hammer_extract_nail": "hot_core.tasks.hammer_extract_nail:HammerExtractNail",
}


def task_class(name: str):
    if name not in TASKS:
        raise KeyError(f"unknown task {name!r}; known: {', '.join(sorted(TASKS))}")
    mod, cls = TASKS[name].split(":")
    return getattr(importlib.import_module(mod), cls)
