"""A design run: calibration, then guided search, with real stage-1 evaluations.

    run = DesignRun.create("torque_bolt", "runs/tb", budget=2000, workers=2, backend="local")
    summary = run.run()            # blocks; on_evaluation(event) is called per finished evaluation
    run = DesignRun.resume("runs/tb")   # after a crash or kill -9: same settings, nothing re-run

The coordinator (this process) proposes, the backend evaluates, the coordinator
stores and observes. Proposals are batched by the number of free workers and
the searcher counts the ones in flight (pending-aware), so every worker gets
a new job the moment it finishes one.
"""
from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from pathlib import Path

from hot_core.run.backends import BACKENDS, make_backend
from hot_core.run.config import run_config
from hot_core.run.store import RunStore, store_path
from hot_core.run.worker import invalid_result, load_evaluator

BEST_NAME = "best_design.json"
SUMMARY_NAME = "summary.json"
LOCK_NAME = "run.lock"
PERSISTED = ("task", "method", "calibration", "seed", "evaluator", "evaluator_options", "stop_on_success", "grammar")


def _write_atomic(path: Path, text: str):
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def arm_verification(task: str, design: dict) -> dict:
    """The arm's verdict on a stage-1 success (issue 12): the Design executed by the
    arm in its task scene. JSON-ready; stored in the Design's evaluation["arm"]."""
    from hot_core.execution import execute_design
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        out = execute_design(design, task_scene=True, where=f"{task} design")
    except Exception as exc:   # a verification that crashes must not stop the run: the success is not verified
        out = {"success": False, "refused": True, "reason": "error", "message": f"{type(exc).__name__}: {exc}"}
    ua, s1 = out.get("under_arm") or {}, out.get("stage1") or {}
    reasons = list(out.get("reasons") or ([f"refused ({out.get('reason')}): {out.get('message')}"]
                                          if out.get("refused") else []))
    return {"success": bool(out.get("success")), "refused": bool(out.get("refused")),
            "reason": "; ".join(reasons), "milestones": out.get("milestones"),
            "task_success": out.get("task_success"), "tracking_rms_m": out.get("tracking_rms_m"),
            "tracking_max_m": out.get("tracking_max_m"), "limit_violations": out.get("limit_violations"),
            "time_stretch": out.get("time_stretch"), "peak_contact_force_n": ua.get("peak_contact_force_n"),
            "stage1_peak_contact_force_n": s1.get("peak_contact_force_n"),
            "wall_s": round(time.perf_counter() - t0, 4), "cpu_s": round(time.process_time() - c0, 4)}


def _rank(row: dict):
    """Best design order: valid success, then milestones, progress, lower loss."""
    loss = row.get("loss")
    return (bool(row["valid"]), bool(row["success"]), int(row["milestones"]), float(row["progress"]),
            -(loss if loss is not None and math.isfinite(loss) else math.inf))


class DesignRun:
    def __init__(self, out_dir, settings: dict, *, workers=None, backend=None, timeout_s=None,
                 budget=None, progress: bool = True, on_evaluation=None, config=None):
        self.cfg = run_config(config)
        d = self.cfg["defaults"]
        self.out_dir = Path(out_dir)
        self.settings = dict(settings)
        self.budget = int(budget if budget is not None else self.settings.get("budget", d["budget"]))
        if self.budget < 1:
            raise ValueError(f"budget must be at least 1 evaluation, got {self.budget}")
        self.settings["budget"] = self.budget
        self.backend_name = backend or d["backend"]
        if self.backend_name not in BACKENDS:
            raise ValueError(f"unknown backend {self.backend_name!r}; choose one of {', '.join(BACKENDS)}")
        w = int(workers if workers is not None else d["workers"])
        if w < 0:
            raise ValueError(f"workers must be 0 (all cores) or positive, got {w}")
        self.workers = 1 if self.backend_name == "serial" else (w or os.cpu_count() or 1)
        self.timeout_s = float(timeout_s if timeout_s is not None else self.cfg["timeouts"]["evaluation_s"])
        if self.timeout_s <= 0:
            raise ValueError(f"timeout must be positive, got {self.timeout_s}")
        self.progress = progress
        self.on_evaluation = on_evaluation
        self._stop = threading.Event()
        load_evaluator(self.settings["evaluator"])  # a typo fails here, not in every worker
        av = self.cfg.get("arm_verification") or {}
        self.arm_verify = bool(av.get("enabled", False)) and self.settings["evaluator"] in list(av.get("evaluators", []))
        self.arm_stats = {"verified": 0, "lost": 0, "seconds": 0.0, "cpu_seconds": 0.0}

    # -- construction ---------------------------------------------------------
    @classmethod
    def create(cls, task: str, out_dir, *, method=None, calibration=None, seed=None, evaluator=None,
               evaluator_options=None, stop_on_success=None, grammar=None, config=None, **kw) -> "DesignRun":
        """A new run. grammar: overrides of the task grammar's limits (e.g. {"max_head_links": 2})
        for a smaller space, as Space.for_task takes them."""
        cfg = run_config(config)
        d = cfg["defaults"]
        from hot_core.tasks import TASKS
        from hot_core import config_dir
        if not (config_dir() / "tasks" / f"{task}.yaml").is_file():
            raise ValueError(f"unknown task {task!r}; known: {', '.join(sorted(TASKS))}")
        if store_path(out_dir).exists():
            raise ValueError(f"{out_dir} already holds a design run; use --resume {out_dir} or another --out")
        settings = {"task": task, "method": method or d["method"],
                    "calibration": int(calibration if calibration is not None else d["calibration"]),
                    "seed": int(seed if seed is not None else d["seed"]),
                    "evaluator": evaluator or d["evaluator"], "evaluator_options": dict(evaluator_options or {}),
                    "stop_on_success": bool(d["stop_on_success"] if stop_on_success is None else stop_on_success),
                    "grammar": dict(grammar or {})}
        if settings["calibration"] < 0:
            raise ValueError(f"calibration must be a non-negative integer, got {settings['calibration']}")
        return cls(out_dir, settings, config=config, **kw)

    @classmethod
    def resume(cls, out_dir, **kw) -> "DesignRun":
        """Continue the run stored in out_dir; budget, workers, backend and timeout may change."""
        store = RunStore(out_dir, create=False)
        try:
            stored = store.settings()
        finally:
            store.close()
        if not stored:
            raise ValueError(f"{out_dir}: the run store has no settings; it was never started")
        settings = {k: stored.get(k) for k in PERSISTED}
        settings["grammar"] = settings["grammar"] or {}
        if kw.get("budget") is None:
            kw["budget"] = stored.get("budget")
        return cls(out_dir, settings, **kw)

    def stop(self):
        """Ask a running run() to finish after the evaluations in hand (thread-safe)."""
        self._stop.set()

    # -- the run --------------------------------------------------------------
    def run(self) -> dict:

        s = self.settings
        t_run0 = time.monotonic()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        lock = self._lock()
        try:
            return self._run(s, t_run0)
        finally:
            lock.close()  # releases the flock; a kill -9 releases it too

    def _lock(self):
        """One coordinator per run directory: two would both replay and then both write."""
        import fcntl
        f = open(self.out_dir / LOCK_NAME, "a+")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            f.close()
            raise ValueError(f"{self.out_dir} is in use by a running design run ({holder}); "
                             "wait for it or stop it before resuming") from None
        f.seek(0)
        f.truncate()
        f.write(f"pid {os.getpid()}\n")
        f.flush()
        return f

    def _run(self, s, t_run0) -> dict:
        from hot_core.search import make_searcher
        from hot_core.space import Space

        self.store = store = RunStore(self.out_dir)
        store.init_settings(s)
        try:
            self.space = space = Space.for_task(s["task"], **s["grammar"])
        except TypeError as exc:
            raise ValueError(f"grammar overrides {s['grammar']}: {exc}") from None
        searcher = make_searcher(s["method"], space, s["calibration"], s["seed"], store=str(store.path))
        self.searcher = searcher
        self.stages = searcher.stages
        rows = store.rows()
        self.invalid = sum(1 for r in rows if not r["valid"])
        self.reasons: dict[str, int] = {}
        for r in rows:
            if not r["valid"]:
                self._count_reason(r["reason"])
        self.best = max(rows, key=_rank) if rows else None
        # Results stored before a kill but never observed: feed them back, never re-run them.
        recovered = 0
        for pid in sorted(searcher.pending):
            r = store.row(pid)
            if r is not None:
                searcher.observe(pid, self._outcome(r)[0])
                recovered += 1
        session = store.begin_session(self.backend_name, self.workers, searcher.evaluations)
        backend = make_backend(self.backend_name, self.workers, self.timeout_s, self.cfg, s["evaluator"])
        self._designs: dict[int, dict] = {}
        self._t_run0, self._t_success = t_run0, None
        busy = 0.0
        status = "finished"
        bar = self._bar(searcher)
        t_loop0 = time.monotonic()
        try:
            backend.start()
            t_loop0 = time.monotonic()  # utilization counts from the moment workers can take jobs
            starved = False
            while not self._done(searcher):
                if self._stop.is_set():
                    status = "stopped"
                    break
                free = backend.free()
                room = self.budget - searcher.evaluations - len(backend.in_flight)
                k = min(free, room)
                if k > 0:
                    # Pending proposals first: those left from a killed session, in id order.
                    todo = [p for pid, p in sorted(searcher.pending.items()) if pid not in backend.in_flight][:k]
                    if len(todo) < k and not starved:
                        new = searcher.propose(k - len(todo))
                        starved = len(new) < k - len(todo)
                        todo += new
                    for p in todo:
                        backend.submit(self._job(p))
                    if not todo and not backend.in_flight and not searcher.pending:
                        status = "exhausted"  # the searcher has nothing left to propose
                        break
                results = backend.wait(0.5)
                for res in results:
                    busy += float(res.get("wall_s") or 0.0)
                    self._finish(res, session, bar)
                    starved = False
            if status == "finished" and searcher.evaluations < self.budget and not (
                    s["stop_on_success"] and searcher.first_success_index is not None):
                status = "exhausted"
        except KeyboardInterrupt:
            status = "interrupted"
        except BaseException:
            status = "error"
            raise
        finally:
            busy += backend.running_seconds()  # jobs cut short still occupied their workers
            now = time.monotonic()
            loop_s = max(1e-9, now - t_loop0)
            backend.close()
            if bar is not None:
                bar.close()
            store.end_session(session, searcher.evaluations, loop_s, busy, status)
        summary = self.summary(status=status, wall_seconds=time.monotonic() - t_run0, loop_seconds=loop_s,
                               startup_seconds=t_loop0 - t_run0, first_success_seconds=self._t_success,
                               busy_seconds=busy, replaced_workers=backend.replaced, recovered=recovered)
        _write_atomic(self.out_dir / SUMMARY_NAME, json.dumps(summary, indent=1) + "\n")
        store.close()
        return summary

    def _done(self, searcher) -> bool:
        if self.settings["stop_on_success"] and searcher.first_success_index is not None:
            return True
        return searcher.evaluations >= self.budget

    def _job(self, p) -> dict:
        s = self.settings
        seed = (s["seed"] * int(self.cfg["seeds"]["stride"]) + p.id) % (2 ** 31 - 1)
        design = self.space.design(p.terminal, proposal_id=p.id, phase=p.phase, run_seed=s["seed"],
                                   method=s["method"], seed=seed)
        self._designs[p.id] = design.to_dict()
        return {"proposal_id": p.id, "phase": p.phase, "task": s["task"], "design": self._designs[p.id],
                "seed": seed, "evaluator": s["evaluator"], "options": s["evaluator_options"]}

    def _outcome(self, r: dict):
        """(Outcome for the searcher, reason it is invalid or '')."""
        from hot_core.search import Outcome
        if not r["valid"]:
            return Outcome(milestones=0, valid=False), r.get("reason") or "invalid"
        try:
            o = Outcome(milestones=int(r["milestones"]), progress=float(r["progress"]),
                        success=bool(r["success"]), valid=True, feasible=bool(r["feasible"]))
            return o.check(self.stages), ""
        except (ValueError, TypeError) as exc:
            return Outcome(milestones=0, valid=False), f"inconsistent result: {exc}"

    def _count_reason(self, reason: str):
        key = (reason or "invalid").split(":")[0][:60]
        self.reasons[key] = self.reasons.get(key, 0) + 1

    def _finish(self, res: dict, session: int, bar):
        searcher, store, s = self.searcher, self.store, self.settings
        pid = res["proposal_id"]
        p = searcher.pending.get(pid)
        if p is None:  # pragma: no cover - a backend returning a job twice is a bug worth a loud message
            raise RuntimeError(f"backend returned proposal {pid}, which is not pending")
        outcome, why = self._outcome(res)
        if why and res["valid"]:
            res = dict(invalid_result({"proposal_id": pid}, why, res.get("wall_s", 0.0), res.get("worker", "")),
                       started_at=res.get("started_at"), finished_at=res.get("finished_at"))
        index = searcher.evaluations + 1
        design = self._designs.pop(pid, None) or self.space.design(p.terminal).to_dict()
        design = json.loads(json.dumps(design))  # the stored copy must not share lists with the job
        job_seed = (s["seed"] * int(self.cfg["seeds"]["stride"]) + pid) % (2 ** 31 - 1)
        evaluation = {k: res.get(k) for k in ("valid", "feasible", "success", "milestones", "milestones_total",
                                              "progress", "loss", "reason", "core_seconds", "optimizer")}
        details = res.get("details") or {}
        if len(json.dumps(details, default=str)) <= 20000:
            evaluation["details"] = details
        design.update(action=res.get("action"), trajectory=res.get("trajectory"), evaluation=evaluation)
        design["provenance"].update(task=s["task"], method=s["method"], run_seed=s["seed"], seed=job_seed,
                                    proposal_id=pid, eval_index=index, phase=p.phase, worker=res.get("worker", ""),
                                    wall_s=res.get("wall_s"), core_s=res.get("core_seconds"),
                                    finished_at=res.get("finished_at"))
        row = {"proposal_id": pid, "eval_index": index, "phase": p.phase,
               "space_id": design["provenance"].get("space_id", ""), "valid": int(bool(res["valid"])),
               "feasible": int(bool(res.get("feasible", True))), "success": int(bool(res["valid"] and res["success"])),
               "milestones": int(res["milestones"]) if res["valid"] else 0, "milestones_total": res.get("milestones_total"),
               "progress": float(res["progress"]) if res["valid"] else 0.0, "loss": res.get("loss"),
               "reason": str(res.get("reason") or ""), "worker": str(res.get("worker") or ""),
               "wall_s": float(res.get("wall_s") or 0.0), "core_s": float(res.get("core_seconds") or 0.0),
               "started_at": float(res.get("started_at") or time.time()),
               "finished_at": float(res.get("finished_at") or time.time()), "session": session}
        if row["success"] and self.arm_verify:
            outcome = self._arm_verify(design, row, outcome)
        store.add(row, design)             # first the full record ...
        searcher.observe(pid, outcome)     # ... then the searcher's evidence (see store.py: crash order)
        if not row["valid"]:
            self.invalid += 1
            self._count_reason(row["reason"])
        if row["success"] and self._t_success is None:
            self._t_success = round(time.monotonic() - self._t_run0, 3)  # this session's time to a working tool
        improved = self.best is None or _rank(row) > _rank(self.best)
        if improved:
            self.best = row
            _write_atomic(self.out_dir / BEST_NAME, json.dumps(design, indent=1) + "\n")
        event = self.state()
        event.update(eval_index=index, proposal_id=pid, phase=p.phase, milestones=row["milestones"],
                     milestones_total=row["milestones_total"] or self.stages, progress=row["progress"],
                     success=bool(row["success"]), valid=bool(row["valid"]), reason=row["reason"],
                     improved=improved, wall_s=row["wall_s"], worker=row["worker"])
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"best {event['best_milestones']}/{self.stages} "
                                f"succ {event['successes']} inv {self.invalid} {event['phase_now']}", refresh=False)
        if self.on_evaluation is not None:
            self.on_evaluation(event, design if improved else None)

    def _arm_verify(self, design: dict, row: dict, outcome):
        """A stage-1 success counts once the arm executed it in its task scene: the
        verdict goes into the Design; a loss keeps its milestones but not its success."""
        verdict = arm_verification(self.settings["task"], design)
        design["evaluation"]["arm"] = verdict
        a = self.arm_stats
        a["seconds"] += verdict["wall_s"]
        a["cpu_seconds"] += verdict["cpu_s"]
        if verdict["success"]:
            a["verified"] += 1
            return outcome
        a["lost"] += 1
        design["evaluation"]["success"] = False
        design["evaluation"]["reason"] = "stage-1 success lost under the arm: " + verdict["reason"]
        row["success"] = 0
        row["reason"] = design["evaluation"]["reason"][:500]
        from hot_core.search import Outcome
        return Outcome(milestones=outcome.milestones, progress=outcome.progress, success=False, valid=True,
                       feasible=outcome.feasible).check(self.stages)

    def state(self) -> dict:
        sr = self.searcher
        b = self.best
        return {"task": self.settings["task"], "evaluations": sr.evaluations, "budget": self.budget,
                "successes": sr.successes, "first_success_index": sr.first_success_index, "invalid": self.invalid,
                "best_milestones": int(b["milestones"]) if b else 0, "best_progress": float(b["progress"]) if b else 0.0,
                "best_eval_index": int(b["eval_index"]) if b else None, "phase_now": sr.phase,
                "calibration": self.settings["calibration"], "stages": self.stages,
                "best_design": str(self.out_dir / BEST_NAME) if b else None}

    def _bar(self, searcher):
        if not self.progress:
            return None
        from tqdm import tqdm
        return tqdm(total=self.budget, initial=searcher.evaluations, file=sys.stderr, unit="eval",
                    desc=f"hot design {self.settings['task']}", mininterval=float(self.cfg["progress"]["refresh_s"]),
                    dynamic_ncols=True, smoothing=0.1)

    def summary(self, **extra) -> dict:
        sr, st = self.searcher, self.state()
        util = extra["busy_seconds"] / (self.workers * extra["loop_seconds"]) if extra.get("loop_seconds") else None
        first_row = None
        if sr.first_success_index is not None:
            first_row = next((r for r in self.store.rows() if r["eval_index"] == sr.first_success_index), None)
        sessions = self.store.sessions()
        total_wall = sum((x["ended_at"] or time.time()) - x["started_at"] for x in sessions)
        out = {"task": self.settings["task"], "method": self.settings["method"], "status": extra.get("status"),
               "evaluations": sr.evaluations, "budget": self.budget, "calibration": self.settings["calibration"],
               "first_success_index": sr.first_success_index, "successes": sr.successes,
               "invalid": self.invalid, "invalid_reasons": dict(self.reasons),
               "wall_seconds": round(extra["wall_seconds"], 3),
               "first_success_seconds": extra.get("first_success_seconds"),
               "startup_seconds": round(extra.get("startup_seconds") or 0.0, 3),
               "first_success_proposal": first_row["proposal_id"] if first_row else None,
               "best_design": st["best_design"], "best_milestones": st["best_milestones"],
               "best_progress": st["best_progress"], "stages": self.stages,
               "worker_utilization": None if util is None else round(min(1.0, util), 4),
               "workers": self.workers, "backend": self.backend_name, "seed": self.settings["seed"],
               "evaluations_per_s": round((sr.evaluations - self._evals_before(sessions)) / extra["loop_seconds"], 4)
               if extra.get("loop_seconds") else None,
               "loop_seconds": round(extra.get("loop_seconds") or 0.0, 3),
               "busy_seconds": round(extra.get("busy_seconds") or 0.0, 3),
               "replaced_workers": extra.get("replaced_workers", 0), "recovered_results": extra.get("recovered", 0),
               "sessions": len(sessions), "all_sessions_wall_seconds": round(total_wall, 3),
               "run_dir": str(self.out_dir), "store": str(self.store.path),
               "arm_verification": {"enabled": self.arm_verify, "verified": self.arm_stats["verified"],
                                    "lost": self.arm_stats["lost"],
                                    "seconds": round(self.arm_stats["seconds"], 3),
                                    "cpu_seconds": round(self.arm_stats["cpu_seconds"], 3),
                                    "seconds_per_verification": round(self.arm_stats["seconds"] / max(
                                        1, self.arm_stats["verified"] + self.arm_stats["lost"]), 3)}}
        return out

    @staticmethod
    def _evals_before(sessions) -> int:
        return int(sessions[-1]["evaluations_before"]) if sessions else 0
