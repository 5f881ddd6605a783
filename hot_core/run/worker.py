"""One evaluation job, as every backend runs it: small JSON in, small JSON out.

A job is {"proposal_id", "task", "design" (Design dict), "seed", "evaluator"
("MODULE:FUNCTION"), "options" (keyword arguments)}. The worker rebuilds the
Design and its MuJoCo model locally; nothing but these dicts crosses a process
or machine boundary. `run_job` never raises: an exception, a malformed result
or a non-finite number becomes an invalid result with its reason.
"""
from __future__ import annotations

import importlib
import math
import os
import socket
import time
import traceback

RESULT_FIELDS = ("valid", "feasible", "success", "milestones", "milestones_total", "progress", "loss",
                 "core_seconds", "reason")


def load_evaluator(path: str):
    """'package.module:function' -> the callable; a clear error for anything else."""
    if not isinstance(path, str) or path.count(":") != 1:
        raise ValueError(f"evaluator must be 'MODULE:FUNCTION', got {path!r}")
    mod_name, fn_name = path.split(":")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as exc:
        raise ValueError(f"evaluator {path!r}: cannot import {mod_name!r}: {exc}") from None
    fn = getattr(mod, fn_name, None)
    if not callable(fn):
        raise ValueError(f"evaluator {path!r}: {mod_name} has no callable {fn_name!r}")
    return fn


def worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def invalid_result(job: dict, reason: str, wall_s: float = 0.0, worker: str = "", started: float | None = None) -> dict:
    now = time.time()
    return {"proposal_id": job.get("proposal_id"), "valid": False, "feasible": True, "success": False,
            "milestones": 0, "milestones_total": None, "progress": 0.0, "loss": None, "core_seconds": 0.0,
            "reason": reason, "action": None, "trajectory": None, "details": {}, "worker": worker,
            "wall_s": float(wall_s), "started_at": started if started is not None else now - wall_s,
            "finished_at": now}


def _finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def normalize(job: dict, raw, wall_s: float, started: float) -> dict:
    """The evaluator's Evaluation (or a dict of its fields) -> a result dict, or an invalid one."""
    who = worker_name()
    # Evaluation.to_dict() turns any non-finite loss into null: look for a NaN before it does.
    raw_loss = getattr(raw, "loss", None)
    if isinstance(raw_loss, float) and math.isnan(raw_loss):
        return invalid_result(job, "evaluator returned a NaN loss", wall_s, who, started)
    d = raw.to_dict() if hasattr(raw, "to_dict") else raw
    if not isinstance(d, dict):
        return invalid_result(job, f"evaluator returned {type(raw).__name__}, not an Evaluation", wall_s, who, started)
    missing = [k for k in ("valid", "milestones", "progress") if k not in d]
    if missing:
        return invalid_result(job, f"evaluator result lacks {', '.join(missing)}", wall_s, who, started)
    out = invalid_result(job, "", wall_s, who, started)
    for k in RESULT_FIELDS + ("action", "trajectory", "details", "optimizer", "certified"):
        if k in d:
            out[k] = d[k]
    # A NaN is never evidence: the searcher must not learn from it (an invalid evaluation is not a failure).
    loss = d.get("loss")
    if loss is not None and isinstance(loss, float) and math.isnan(loss):
        return invalid_result(job, "evaluator returned a NaN loss", wall_s, who, started)
    if not _finite(d.get("progress")):
        return invalid_result(job, f"evaluator returned a non-finite progress ({d.get('progress')!r})", wall_s, who, started)
    out["loss"] = float(loss) if _finite(loss) else None
    out["progress"] = float(d["progress"])
    out["valid"] = bool(d["valid"])
    out["feasible"] = bool(d.get("feasible", True))
    out["success"] = bool(d.get("success", False))
    try:
        out["milestones"] = int(d["milestones"])
    except (TypeError, ValueError):
        return invalid_result(job, f"evaluator returned milestones {d['milestones']!r}", wall_s, who, started)
    out["core_seconds"] = float(d.get("core_seconds") or 0.0)
    out["reason"] = str(d.get("reason") or "")
    out["evaluated"] = True   # the evaluator's own verdict (hot_core.run.outcomes keeps only these)
    return out


def run_job(job: dict) -> dict:
    """Evaluate one job; always returns a result dict (see module docstring)."""
    started = time.time()
    t0 = time.perf_counter()
    try:
        from hot_core.design import Design
        fn = load_evaluator(job["evaluator"])
        try:
            design = Design.from_dict(job["design"], "design")
        except ValueError as exc:   # a structure no dock sequence builds, as the space marked it
            msg = str(exc)
            return dict(invalid_result(job, msg[len("design: "):] if msg.startswith("design: ") else msg,
                                       time.perf_counter() - t0, worker_name(), started), evaluated=True)
        raw = fn(job["task"], design, seed=int(job["seed"]), **(job.get("options") or {}))
    except Exception as exc:  # any evaluator failure is an invalid evaluation, never a dead run
        tb = traceback.format_exc(limit=4)
        res = invalid_result(job, f"raised {type(exc).__name__}: {exc}", time.perf_counter() - t0, worker_name(), started)
        res["details"] = {"traceback": tb[-2000:]}
        return res
    return normalize(job, raw, time.perf_counter() - t0, started)


def preload(modules) -> None:
    """Import heavy modules once at worker start so the first job's timing is honest."""
    for m in modules or ():
        try:
            importlib.import_module(m)
        except ImportError:
            pass  # a missing optional module only costs time in the first job


def serve(conn, preload_modules=()) -> None:
    """Local-process worker loop: ('ready', name), then one result per job until EOF or None."""
    import signal
    # Ctrl-C reaches the whole process group; only the coordinator decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    preload(preload_modules)
    try:
        conn.send(("ready", worker_name()))
        while True:
            try:
                job = conn.recv()
            except (EOFError, OSError):
                return  # the coordinator is gone (e.g. kill -9): stop quietly
            if job is None:
                return
            # Jobs may queue in the pipe behind this one: the timeout counts from here.
            conn.send(("started", job.get("proposal_id")))
            res = run_job(job)
            try:
                conn.send(("result", res))
            except (BrokenPipeError, OSError):
                return
    except KeyboardInterrupt:
        return
