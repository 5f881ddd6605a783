"""Box geometry of a tool as the geometric oracles read it (hot_core.search.geometric): a
terminal's head boxes, leaf masks and rotation mode (`TerminalGeometry`), a partial state's
boxes (`PartialGeometry`), and the box tests the tasks' own oracles are written with.

Metres, in the handle frame: the handle runs along y, its head end at y = -half length;
each task YAML's mount puts that frame in the scene.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

X, Y, Z = 0, 1, 2


class TerminalGeometry:
    """Head boxes (lo, hi: (k, 3) arrays, metres, handle frame), the leaf mask of each
    function group and the rotation mode of one terminal."""
    __slots__ = ("mode", "lo", "hi", "leaves")

    def __init__(self, mode, lo, hi, leaves):
        self.mode, self.lo, self.hi, self.leaves = mode, lo, hi, leaves


@dataclass
class PartialGeometry:
    """A partial construction state's head bodies (metres, handle frame): box corners (k, 3),
    each body's group index (-1 outside every group) and leaf flag, and the box (lo, hi) of
    each group's root in creation order."""
    lo: np.ndarray
    hi: np.ndarray
    group: np.ndarray
    leaf: np.ndarray
    roots: list


# -- box tests --------------------------------------------------------------------

def overlap_len(lo, hi, a, b):
    """Overlap length of each box's [lo, hi] with [a, b] (negative: gap)."""
    return np.minimum(hi, b) - np.maximum(lo, a)


def box_distance(lo, hi, clo, chi):
    """Euclidean distance from each box to the box [clo, chi] (0 when they touch or overlap)."""
    d = np.maximum(0.0, np.maximum(clo - hi, lo - chi))
    return np.sqrt((d * d).sum(axis=1))


def overlaps(lo, hi, clo, chi):
    return np.all((np.minimum(hi, chi) - np.maximum(lo, clo)) > 1e-12, axis=1)


def clip01(x):
    return float(min(max(x, 0.0), 1.0))



# the handle itself (a 9 mm cylinder's box, 80 mm along y, centred at the origin): a cavity,
# a slot or the room a cap needs must be free of it too
def handle_box(c):
    h = np.asarray(c["handle_half"], float)
    return -h, h



def free(lo, hi, rlo, rhi, c, skip=()):
    """No head box (but those in `skip`) and not the handle inside the region [rlo, rhi]."""
    if np.any(rhi - rlo <= 1e-12):
        return True
    inside = overlaps(lo, hi, rlo, rhi)
    if len(skip):
        inside[list(skip)] = False
    hlo, hhi = handle_box(c)
    return not inside.any() and not overlaps(hlo[None], hhi[None], rlo, rhi)[0]



def direction(text: str):
    """'+x', '-z', ... -> (axis, sign)."""
    return "xyz".index(text[1]), (1.0 if text[0] == "+" else -1.0)



def touches_handle(lo, hi, i, c):
    """(axis, sign) for box i mounted on the handle's side face along axis x or z, on its `sign`
    side (its face opposite the mount faces `sign`), or None."""
    hlo, hhi = handle_box(c)
    e = 1e-9
    for a in (X, Z):
        t1, t2 = [k for k in range(3) if k != a]
        if not (lo[i, t1] < hhi[t1] - e and hi[i, t1] > hlo[t1] + e and lo[i, t2] < hhi[t2] - e and hi[i, t2] > hlo[t2] + e):
            continue
        if abs(lo[i, a] - hhi[a]) <= e:
            return a, 1.0                          # on the handle's + side: its + face is free
        if abs(hi[i, a] - hlo[a]) <= e:
            return a, -1.0
    return None
