"""The rigid geometry of a tool: what the simulator, the mesher and the arm need.

Everything is in SI metres in the *handle frame*: the handle's centre is the
origin, its axis is local Y, the grip end is +Y and the head end (where every
primitive hangs) is -Y. Every placed primitive is a box whose rotation is a
signed permutation of the axes, so in the handle frame it is axis-aligned and
`half_extents` are already expressed along the handle frame's axes.

A `ToolGeometry` is derived from a Design's structure (hot_core.design); no
stage stores it.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Body:
    asset: str                 # 'handle', 'cube', 'panel', 'small_cuboid'
    center: np.ndarray         # (3,) metres, handle frame
    half_extents: np.ndarray   # (3,) metres, along the handle frame's axes
    rotation: np.ndarray       # (3, 3) local -> handle frame (a signed permutation)
    parent: int                # index into ToolGeometry.bodies; -1 for the handle
    group: int | None          # index into ToolGeometry.groups, None outside groups
    is_leaf: bool
    attach_normal: np.ndarray | None = None  # (3,) outward normal of the face it hangs by (handle frame)

    @property
    def lo(self) -> np.ndarray:
        return self.center - self.half_extents

    @property
    def hi(self) -> np.ndarray:
        return self.center + self.half_extents


@dataclass(frozen=True)
class Group:
    label: str                 # task function, e.g. 'torque', 'hammer', 'extract'
    root: int                  # body index of the group root
    leaves: tuple[int, ...]    # body indices of its leaves
    marker: np.ndarray         # (3,) function marker, handle frame (metres)


@dataclass(frozen=True)
class ToolGeometry:
    rotation_mode: str                     # 'roll' | 'pitch' | 'yaw'
    bodies: tuple[Body, ...]               # bodies[0] is the handle
    groups: tuple[Group, ...] = field(default_factory=tuple)
    handle_radius: float = 0.0045

    @property
    def heads(self) -> tuple[Body, ...]:
        return self.bodies[1:]

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = np.min([b.lo for b in self.bodies], axis=0)
        hi = np.max([b.hi for b in self.bodies], axis=0)
        return lo, hi

    def marker(self, label: str) -> np.ndarray:
        for g in self.groups:
            if g.label == label:
                return g.marker
        raise KeyError(f"tool has no functional group {label!r}")
