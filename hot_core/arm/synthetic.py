"""Synthetic handle trajectories for tests and benchmarks, until designs exist.

All start and end at rest (minimum-jerk timing) around `centre` in the task
world, with the handle horizontal along world X and its head end towards +X
(the pose the task scenes start the tool in: quaternion (0.7071, 0, 0, 0.7071)).
"""
from __future__ import annotations

import numpy as np

from hot_core.rotations import axis_angle_quat, quat_mul

HANDLE_ALONG_X = np.array([np.sqrt(0.5), 0.0, 0.0, np.sqrt(0.5)])


def _s(n: int) -> tuple[np.ndarray, np.ndarray]:
    tau = np.linspace(0.0, 1.0, n)
    return tau, 10 * tau ** 3 - 15 * tau ** 4 + 6 * tau ** 5


def _pack(t, p, q) -> dict:
    return {"t": np.asarray(t).tolist(), "position": np.asarray(p).tolist(), "quaternion": np.asarray(q).tolist()}


def line(length=0.2, duration=2.0, rate_hz=100.0, centre=(0.0, 0.0, 0.1), axis=(0.0, 1.0, 0.0)) -> dict:
    """A straight move of `length` metres through `centre`."""
    n = int(round(duration * rate_hz)) + 1
    _, s = _s(n)
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    p = np.asarray(centre, float) + (s[:, None] - 0.5) * length * axis
    return _pack(np.linspace(0, duration, n), p, np.tile(HANDLE_ALONG_X, (n, 1)))


def circle(radius=0.08, duration=4.0, rate_hz=100.0, centre=(0.0, 0.0, 0.1), roll_deg=30.0, turns=1.0) -> dict:
    """A circle in the world Y-Z plane while the tool rolls about its handle by +-roll_deg."""
    n = int(round(duration * rate_hz)) + 1
    _, s = _s(n)
    ang = 2 * np.pi * turns * s
    c = np.asarray(centre, float)
    p = np.column_stack([np.full(n, c[0]), c[1] + radius * np.sin(ang), c[2] + radius * (1 - np.cos(ang)) - radius])
    roll = axis_angle_quat([1.0, 0.0, 0.0], np.radians(roll_deg) * np.sin(ang))
    return _pack(np.linspace(0, duration, n), p, quat_mul(roll, np.tile(HANDLE_ALONG_X, (n, 1))))


def twist(angle_deg=120.0, push=0.01, duration=3.0, rate_hz=100.0, centre=(0.0, 0.0, 0.1)) -> dict:
    """Turn the tool about its handle axis (world X) while pushing along it, as on a bolt."""
    n = int(round(duration * rate_hz)) + 1
    _, s = _s(n)
    p = np.asarray(centre, float) + np.outer(s, [push, 0.0, 0.0])
    roll = axis_angle_quat([1.0, 0.0, 0.0], np.radians(angle_deg) * s)
    return _pack(np.linspace(0, duration, n), p, quat_mul(roll, np.tile(HANDLE_ALONG_X, (n, 1))))


def sweep(width=0.25, pitch_deg=20.0, duration=3.0, rate_hz=100.0, centre=(0.0, 0.0, 0.05)) -> dict:
    """Sweep sideways (world Y) and lift at the end, pitching the head down then up."""
    n = int(round(duration * rate_hz)) + 1
    tau, s = _s(n)
    c = np.asarray(centre, float)
    p = np.column_stack([c[0] + 0.04 * np.sin(np.pi * s), c[1] + width * (s - 0.5), c[2] + 0.08 * s ** 3])
    pitch = axis_angle_quat([0.0, 1.0, 0.0], np.radians(pitch_deg) * np.sin(2 * np.pi * s))
    return _pack(np.linspace(0, duration, n), p, quat_mul(pitch, np.tile(HANDLE_ALONG_X, (n, 1))))


def strike(drop=0.08, duration=1.5, rate_hz=200.0, centre=(0.0, 0.0, 0.1), swing_deg=25.0) -> dict:
    """A hammer-like stroke: raise and swing the head up, then strike down past the start."""
    n = int(round(duration * rate_hz)) + 1
    tau = np.linspace(0.0, 1.0, n)
    profile = np.sin(np.pi * tau) ** 2 * np.cos(np.pi * tau)   # up first, then down, rest at both ends
    c = np.asarray(centre, float)
    p = np.column_stack([np.full(n, c[0]), np.full(n, c[1]), c[2] + drop * profile])
    pitch = axis_angle_quat([0.0, 1.0, 0.0], -np.radians(swing_deg) * profile)
    return _pack(np.linspace(0, duration, n), p, quat_mul(pitch, np.tile(HANDLE_ALONG_X, (n, 1))))


CATALOG = {"line": line, "circle": circle, "twist": twist, "sweep": sweep, "strike": strike}
