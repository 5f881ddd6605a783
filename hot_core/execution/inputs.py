"""What the executor receives, checked before anything is planned.

    settings = executor_settings()                  # config/executor.yaml, checked
    doc = parse_document(text, settings)            # size, nesting depth, JSON, every number finite
    job = screen_design(doc, settings)              # a Design: schema, verification, limits, agreement
    traj = screen_trajectory(traj, settings)        # a handle trajectory: limits, finite, time increasing

Each refusal is an InputRefused (a TrajectoryRefused: `reason`, a short stable code, and a
message for people). The checks run in the order of their cost, cheapest first: a size
cap, then a nesting-depth cap on the raw text (a scan, no parsing), then the JSON reader
with integers bounded in length, then a walk that finds the first NaN or infinity anywhere
in the document, then the Design's own checks, the trajectory's limits, and last the
replay of its action (a simulation of a few hundredths of a second).

What runs is what was published: a Design that carries an action is replayed in its task
scene, and that replay's handle path is the trajectory executed; a stored trajectory that
disagrees with it (config/executor.yaml agreement) is refused, not corrected. A Design
without an action runs its stored trajectory, the only motion it has.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import yaml

from hot_core.arm.errors import TrajectoryRefused
from hot_core.errors import ConfigError

__all__ = ["InputRefused", "executor_settings", "nesting_depth", "parse_document", "screen_design",
           "screen_trajectory", "motion_key", "same_motion", "QUEUE_POLICIES"]

QUEUE_POLICIES = ("newest_wins", "reject_when_full")


class InputRefused(TrajectoryRefused):
    """An input refused by the executor's own checks (reason: too_large, too_deep, invalid,
    over_limit, unverified, disagreement, no_trajectory)."""

    def __init__(self, reason: str, message: str, **detail):
        self.reason = reason
        super().__init__(message, **detail)


# ---------------------------------------------------------------- settings

# key path in config/executor.yaml -> (type, check, what the check asks)
_SETTINGS = {
    ("input", "max_message_bytes"): (int, lambda v: v >= 1024, "at least 1024"),
    ("input", "max_json_depth"): (int, lambda v: 5 <= v <= 900, "from 5 to 900 (a Design needs 5; the JSON "
                                                                 "reader's recursion stops near 1000)"),
    ("input", "max_number_digits"): (int, lambda v: 1 <= v <= 300, "from 1 to 300"),
    ("input", "history_depth"): (int, lambda v: v >= 1, "at least 1"),
    ("input", "intake_max_messages"): (int, lambda v: v >= 1, "at least 1"),
    ("input", "intake_max_bytes"): (int, lambda v: v >= 1024, "at least 1024"),
    ("plan", "max_points"): (int, lambda v: v >= 2, "at least 2"),
    ("plan", "max_duration_s"): (float, lambda v: 0 < v < math.inf, "positive and finite"),
    ("queue", "max_jobs"): (int, lambda v: v >= 1, "at least 1"),
    ("queue", "policy"): (str, lambda v: v in QUEUE_POLICIES, "one of " + ", ".join(QUEUE_POLICIES)),
    ("queue", "supersede"): (bool, lambda v: True, ""),
    ("agreement", "position_m"): (float, lambda v: 0 < v < math.inf, "positive and finite"),
    ("agreement", "orientation_rad"): (float, lambda v: 0 < v < math.inf, "positive and finite"),
    ("agreement", "time_s"): (float, lambda v: 0 < v < math.inf, "positive and finite"),
    ("trajectories", "execute"): (bool, lambda v: True, ""),
    ("trajectories", "scene"): (str, lambda v: True, ""),
    ("trajectories", "grace_s"): (float, lambda v: 0 <= v < math.inf, "zero or positive, finite"),
    ("verification", "preview_unverified"): (bool, lambda v: True, ""),
}


def check_setting(path, key: tuple, value):
    """`value` as the type key asks, or ConfigError naming the file and key."""
    kind, ok, what = _SETTINGS[key]
    name = ".".join(key)
    if kind is bool:
        good = isinstance(value, bool)
    elif kind is int:
        good = isinstance(value, int) and not isinstance(value, bool)
    elif kind is float:
        good = isinstance(value, (int, float)) and not isinstance(value, bool)
        value = float(value) if good else value
    else:
        good = isinstance(value, str)
    if not good:
        raise ConfigError(path, name, f"must be {'an integer' if kind is int else kind.__name__}, got {value!r}")
    if not ok(value):
        raise ConfigError(path, name, f"must be {what}, got {value!r}")
    return value


def executor_settings(path: str | Path | None = None) -> dict:
    """config/executor.yaml as {section: {key: value}}, every key present and checked."""
    if path is None:
        from hot_core import config_dir
        path = config_dir() / "executor.yaml"
    raw = yaml.safe_load(Path(path).read_text()) or {}
    out: dict = {}
    for key in _SETTINGS:
        section = raw.get(key[0])
        if not isinstance(section, dict) or key[1] not in section:
            raise ConfigError(path, ".".join(key), "missing")
        out.setdefault(key[0], {})[key[1]] = check_setting(path, key, section[key[1]])
    return out


# ---------------------------------------------------------------- the raw text

_KEEP = b'[]{}"'
_DELETE = bytes(c for c in range(256) if c not in _KEEP)
_CHUNK = 1 << 20


def nesting_depth(data: bytes) -> int:
    """The deepest nesting of JSON arrays and objects in `data`, brackets inside strings not
    counted, without parsing it (a few vectorized passes; memory a few times the text)."""
    s = data.replace(b"\\\\", b"").replace(b'\\"', b"").translate(None, _DELETE)
    if s.count(b"[") + s.count(b"{") <= 1:
        return int(bool(s.count(b"[") + s.count(b"{")))
    a = np.frombuffer(s, np.uint8)
    quote = a == 34
    # inside a string: after an odd number of quotes (the count mod 256 keeps its parity)
    outside = ~(np.cumsum(quote, dtype=np.uint8) & 1).astype(bool) & ~quote
    step = np.zeros(len(a), np.int8)
    step[outside & ((a == 91) | (a == 123))] = 1
    step[outside & ((a == 93) | (a == 125))] = -1
    best, level = 0, 0
    for i in range(0, len(step), _CHUNK):
        c = np.cumsum(step[i:i + _CHUNK], dtype=np.int64) + level
        best, level = max(best, int(c.max())), int(c[-1])
    return best


class _LongInteger:
    """An integer literal with more digits than allowed, kept as its length so that the walk
    after parsing can say where it was."""
    __slots__ = ("digits",)

    def __init__(self, digits: int):
        self.digits = digits


def _first_bad_number(doc):
    """(path, what) of the first NaN, infinity or over-long integer in a parsed document, or None."""
    stack = [(doc, "")]
    while stack:
        x, path = stack.pop()
        keyed = isinstance(x, dict)
        for k, v in (x.items() if keyed else enumerate(x)):
            if isinstance(v, float):
                if v == v and v not in (math.inf, -math.inf):
                    continue
                what = "NaN" if v != v else ("Infinity" if v > 0 else "-Infinity")
            elif isinstance(v, _LongInteger):
                what = f"an integer of {v.digits} digits"
            elif isinstance(v, (dict, list)):
                stack.append((v, (f"{path}.{k}" if path else str(k)) if keyed else f"{path}[{k}]"))
                continue
            else:
                continue
            return (f"{path}.{k}" if path else str(k)) if keyed else f"{path}[{k}]", what
    return None


def parse_document(text: str | bytes, settings: dict, where: str = "hot/design"):
    """The JSON document in `text`, or InputRefused: too_large (over input.max_message_bytes),
    too_deep (nested beyond input.max_json_depth), invalid (not JSON, an integer longer than
    input.max_number_digits, a NaN or infinity anywhere)."""
    lim = settings["input"]
    data = text.encode("utf-8", "surrogatepass") if isinstance(text, str) else bytes(text)
    if len(data) > lim["max_message_bytes"]:
        raise InputRefused("too_large", f"{where}: {len(data)} bytes; at most {lim['max_message_bytes']} are accepted",
                           bytes=len(data))
    depth = nesting_depth(data)
    if depth > lim["max_json_depth"]:
        raise InputRefused("too_deep", f"{where}: JSON nested {depth} deep; at most {lim['max_json_depth']} is "
                                       "accepted", depth=depth)
    digits = lim["max_number_digits"]
    try:
        doc = json.loads(data, parse_int=lambda s: int(s) if len(s) <= digits else _LongInteger(len(s.lstrip("-"))))
    except (ValueError, RecursionError) as exc:   # JSONDecodeError and UnicodeDecodeError are ValueErrors
        raise InputRefused("invalid", f"{where}: not valid JSON: {exc}") from None
    if isinstance(doc, (dict, list)):
        bad = _first_bad_number(doc)
        if bad is not None:
            raise InputRefused("invalid", f"{where}: {bad[0]} is {bad[1]}: every number must be finite "
                                          f"(and integers at most {digits} digits)", path=bad[0])
    elif isinstance(doc, _LongInteger) or (isinstance(doc, float) and not math.isfinite(doc)):
        raise InputRefused("invalid", f"{where}: the document is a non-finite or over-long number")
    return doc


# ---------------------------------------------------------------- trajectories

def screen_trajectory(traj, settings: dict, where: str = "trajectory") -> dict:
    """A handle trajectory {"t", "position", "quaternion"} within plan.max_points and
    plan.max_duration_s, every number finite, times strictly increasing (the lengths are
    checked before any array is built), or InputRefused."""
    lim = settings["plan"]
    if not isinstance(traj, dict):
        raise InputRefused("invalid", f"{where}: must be an object with keys t, position, quaternion")
    for key in ("t", "position", "quaternion"):
        if not isinstance(traj.get(key), list):
            raise InputRefused("invalid", f"{where}.{key}: must be a list")
    n = len(traj["t"])
    if max(n, len(traj["position"]), len(traj["quaternion"])) > lim["max_points"]:
        raise InputRefused("over_limit", f"{where}: {max(n, len(traj['position']), len(traj['quaternion']))} "
                                         f"points; at most {lim['max_points']} are planned", points=n,
                           max_points=lim["max_points"])
    if not (n == len(traj["position"]) == len(traj["quaternion"])):
        raise InputRefused("invalid", f"{where}: lengths differ: t {n}, position {len(traj['position'])}, "
                                      f"quaternion {len(traj['quaternion'])}")
    if n < 2:
        raise InputRefused("invalid", f"{where}: needs at least 2 points, has {n}")
    try:
        t = np.asarray(traj["t"], dtype=float)
        p = np.asarray(traj["position"], dtype=float)
        q = np.asarray(traj["quaternion"], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputRefused("invalid", f"{where}: not numeric, or ragged") from None
    for key, a, shape in (("t", t, (n,)), ("position", p, (n, 3)), ("quaternion", q, (n, 4))):
        if a.shape != shape:
            raise InputRefused("invalid", f"{where}.{key}: has shape {a.shape}, expected {shape}")
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argwhere(bad)[0][0])
            raise InputRefused("invalid", f"{where}.{key}: a NaN or infinite value at point {i}", index=i)
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.argmax(dt <= 0))
        raise InputRefused("invalid", f"{where}.t: times must increase strictly: t[{i + 1}] = {t[i + 1]:.9g} s "
                                      f"after t[{i}] = {t[i]:.9g} s", index=i + 1)
    span = float(t[-1] - t[0])
    if span > lim["max_duration_s"]:
        raise InputRefused("over_limit", f"{where}: lasts {span:.6g} s; at most {lim['max_duration_s']:g} s are "
                                         "planned", duration_s=span, max_duration_s=lim["max_duration_s"])
    return {"t": t.tolist(), "position": p.tolist(), "quaternion": q.tolist()}


def motion_key(traj) -> tuple | None:
    """What identifies a handle motion arriving both in a Design and on hot/trajectory: a
    digest of its poses (exact floats on both paths) and its times (nanoseconds on the
    message: compared within a microsecond by same_motion). None when it is no trajectory."""
    import hashlib
    try:
        p = np.round(np.asarray(traj["position"], dtype=float), 9)
        q = np.round(np.asarray(traj["quaternion"], dtype=float), 9)
        t = np.asarray(traj["t"], dtype=float)
    except (KeyError, TypeError, ValueError, OverflowError, IndexError):
        return None
    if t.ndim != 1 or p.shape != (len(t), 3) or q.shape != (len(t), 4):
        return None
    return hashlib.sha1(p.tobytes() + b"|" + q.tobytes()).hexdigest(), t


def same_motion(a, b, tol_s: float = 1e-6) -> bool:
    if a is None or b is None or a[0] != b[0] or len(a[1]) != len(b[1]):
        return False
    return bool(np.all(np.abs(a[1] - b[1]) <= tol_s))


# ---------------------------------------------------------------- Designs

def _angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    d = np.abs(np.sum(q1 * q2, axis=1)) / (np.linalg.norm(q1, axis=1) * np.linalg.norm(q2, axis=1))
    return 2.0 * np.arccos(np.clip(d, 0.0, 1.0))


def disagreement(stored: dict, replayed: dict, settings: dict) -> str | None:
    """Why a stored handle trajectory does not match the replayed one (None when it does):
    the same span within agreement.time_s, and at every stored instant the replayed pose
    (interpolated) within agreement.position_m and agreement.orientation_rad."""
    tol = settings["agreement"]
    ts, ps, qs = (np.asarray(stored[k], float) for k in ("t", "position", "quaternion"))
    tr, pr, qr = (np.asarray(replayed[k], float) for k in ("t", "position", "quaternion"))
    if abs(ts[0] - tr[0]) > tol["time_s"] or abs(ts[-1] - tr[-1]) > tol["time_s"]:
        return (f"the stored trajectory spans {ts[0]:.4g}-{ts[-1]:.4g} s, the action's replay "
                f"{tr[0]:.4g}-{tr[-1]:.4g} s")
    t = np.clip(ts, tr[0], tr[-1])
    p = np.column_stack([np.interp(t, tr, pr[:, j]) for j in range(3)])
    # the replayed orientations, sign-continuous, interpolated linearly (and renormalized by _angle)
    qr = _continuous(qr)
    q = np.column_stack([np.interp(t, tr, qr[:, j]) for j in range(4)])
    dp = np.linalg.norm(p - ps, axis=1)
    da = _angle(q, qs)
    i, j = int(np.argmax(dp)), int(np.argmax(da))
    if dp[i] > tol["position_m"]:
        return (f"at t = {ts[i]:.4g} s the stored handle is {dp[i] * 1e3:.3g} mm from where the action's replay "
                f"puts it (tolerance {tol['position_m'] * 1e3:g} mm)")
    if da[j] > tol["orientation_rad"]:
        return (f"at t = {ts[j]:.4g} s the stored handle is turned {da[j]:.3g} rad from the action's replay "
                f"(tolerance {tol['orientation_rad']:g} rad)")
    return None


def _continuous(q: np.ndarray) -> np.ndarray:
    from hot_core.rotations import make_continuous
    return make_continuous(q / np.linalg.norm(q, axis=1)[:, None])


def _check_action(action, task: str, where: str) -> np.ndarray:
    """The action's knot values as an array of the task's shape, its horizon, knot count and
    step (where it states them) those of the task, or InputRefused."""
    from hot_core.tasks import load_task
    if not isinstance(action, dict) or not isinstance(action.get("values"), list):
        raise InputRefused("invalid", f"{where}.action: must be an object with a list of knot 'values'")
    cfg = load_task(task).cfg
    want = {"knots": int(cfg["action"]["knots"]), "horizon_s": float(cfg["action"]["horizon_s"]),
            "timestep_s": float(cfg["sim"]["timestep"])}
    for key, value in want.items():
        if key in action:
            got = action[key]
            number = isinstance(got, (int, float)) and not isinstance(got, bool)
            if not number or abs(float(got) - value) > 1e-9 * max(1.0, value):
                raise InputRefused("disagreement", f"{where}.action.{key}: {got!r}, but the {task} task's is "
                                                   f"{value:g}: the action was not made for this task")
    try:
        values = np.asarray(action["values"], dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputRefused("invalid", f"{where}.action.values: not numeric, or ragged") from None
    if values.shape != (want["knots"], 4):
        raise InputRefused("invalid", f"{where}.action.values: shape {values.shape}, the {task} task needs "
                                      f"({want['knots']}, 4)")
    return values


def screen_design(doc, settings: dict, *, preview_unverified: bool = False, where: str = "hot/design") -> dict:
    """A parsed Design ready to execute, or InputRefused. Returns
    {"doc": the document to execute (its trajectory the replay of its action, when it has
    one), "verified": bool, "why_not": str, "task": str}.

    Refused: not a Design of a known task (invalid); not verified
    (hot_core.design.verification) unless preview_unverified (unverified); a trajectory over
    the plan limits, non-finite or with times not strictly increasing (over_limit, invalid);
    an action of the wrong shape, or made for another horizon (invalid, disagreement); a
    stored trajectory that disagrees with the action's replay (disagreement); no motion at
    all (no_trajectory)."""
    from hot_core.design import Design, verification
    from hot_core.tasks import task_names
    if not isinstance(doc, dict):
        raise InputRefused("invalid", f"{where}: a Design must be a JSON object")
    try:
        design = Design.from_dict(doc, where)
    except (ValueError, TypeError, KeyError, IndexError, OverflowError) as exc:
        raise InputRefused("invalid", str(exc)) from None
    if not isinstance(design.task, str) or design.task not in task_names():
        raise InputRefused("invalid", f"{where}: task: {design.task!r} is not a known task")
    verified, why_not = verification(doc)
    if not verified and not preview_unverified:
        raise InputRefused("unverified", f"{where}: not a verified design ({why_not}): the executor runs only "
                                         "certified, arm-verified Designs (preview_unverified:=true previews others "
                                         "on the simulated arm)")
    stored = doc.get("trajectory")
    if stored is not None:
        stored = screen_trajectory(stored, settings, f"{where}: trajectory")
    out = dict(doc)
    if design.action is not None:
        values = _check_action(design.action, design.task, where)
        replayed = _replayed_path(design, values, where)
        if stored is not None:
            why = disagreement(stored, replayed, settings)
            if why is not None:
                raise InputRefused("disagreement", f"{where}: the stored trajectory is not the motion of the "
                                                   f"Design's action: {why}")
        out["trajectory"] = screen_trajectory(replayed, settings, f"{where}: the action's replay")
    elif stored is None:
        raise InputRefused("no_trajectory", f"{where}: has neither an action nor a trajectory: nothing to execute")
    else:
        out["trajectory"] = stored
    return {"doc": out, "verified": verified, "why_not": why_not, "task": design.task}


def _replayed_path(design, values: np.ndarray, where: str) -> dict:
    """The handle path of the action re-simulated in the task scene, sampled as
    hot_core.execution.task_scene plans it (config/arm.yaml task_scene.trajectory_rate_hz)."""
    from hot_core.arm.config import load_arm_config
    from hot_core.evaluate import replay
    try:
        _, tr, sim, _ = replay(design.task, design, values)
    except (ValueError, TypeError, KeyError, IndexError, OverflowError) as exc:
        raise InputRefused("invalid", f"{where}: its tool or action cannot be simulated: {exc}") from None
    if not bool(np.all(tr.valid)):
        raise InputRefused("invalid", f"{where}: the replay of its action is not a valid simulation "
                                      "(non-finite or runaway state)")
    rate = float(load_arm_config().raw["task_scene"]["trajectory_rate_hz"])
    path = sim.handle_path(tr, 0, max(1, int(round(1.0 / (rate * sim.dt)))))
    return path
