"""What the executor takes from a Design: its handle trajectory and its tool."""
from __future__ import annotations

import json
from pathlib import Path

from hot_core.arm.errors import InvalidTrajectoryError
from hot_core.geometry import ToolGeometry


def design_payload(raw: dict, where: str = "design") -> tuple[dict, ToolGeometry | None, str | None]:
    """(trajectory, tool geometry or None, task or None) from a parsed Design.

    A full Design (schema "hot.design") gives its tool's geometry too; a bare
    {"trajectory": {...}} document (synthetic tests, hand-written files) is
    executed with the default handle only.
    """
    if not isinstance(raw, dict):
        raise InvalidTrajectoryError(f"{where}: a Design must be a JSON object")
    traj = raw.get("trajectory")
    if traj is None:
        raise InvalidTrajectoryError(f"{where}: has no 'trajectory' to execute (a design before stage 1?)")
    tool = None
    if raw.get("schema") is not None:
        from hot_core.design import Design
        tool = Design.from_dict(raw, where).tool()      # its stage-2 shape included
    task = raw.get("task")
    return traj, tool, task if isinstance(task, str) else None


def design_from_text(text: str, where: str = "design") -> tuple[dict, ToolGeometry | None, str | None]:
    try:
        raw = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InvalidTrajectoryError(f"{where}: not valid JSON: {exc}") from None
    return design_payload(raw, where)


def design_from_file(path: str | Path) -> tuple[dict, ToolGeometry | None, str | None]:
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no such Design file: {p}")
    return design_from_text(p.read_text(), str(p))
