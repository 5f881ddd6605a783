"""Reading a Design for the shape commands: a Design JSON file, or a task name for its reference tool."""
from __future__ import annotations

from pathlib import Path


def load_design(spec: str):
    """A hot_core.design.Design from a JSON path, or the reference tool when `spec` names a task."""
    from hot_core.design import Design
    from hot_core.tasks import load_task
    p = Path(spec)
    if p.suffix == ".json" or p.exists():
        return Design.from_json(p)
    try:
        return load_task(spec).reference_design()
    except ValueError as exc:
        raise FileNotFoundError(f"{spec!r} is neither a Design file nor a task with a reference tool ({exc})") from None
