"""A design run: calibration, then guided search, with real stage-1 evaluations.

    run = DesignRun.create("NAME", "runs/tb", budget=2000, workers=2, backend="local")
    summary = run.run()            # blocks; on_evaluation(event) is called per finished evaluation
    run = DesignRun.resume("runs/tb")   # after a crash or kill -9: same settings, nothing re-run

The coordinator (this process) proposes, the backend evaluates, the coordinator
stores and observes. The searcher keeps `lag` proposals outstanding (a run
setting, not the worker count) and counts them as pending, so every worker gets
a new job the moment it finishes one, and the same seed gives the same run with
1 or 2 workers. Every evaluation's stage-1 seed is the run's `evaluation_seed`,
so an evaluation is a function of the structure alone, and a real outcome read
from the machine's outcome store (hot_core.run.outcomes) stands in for one
evaluated again.
"""
from __future__ import annotations

import json
import math
import os
import re
import sys
import threading
import time
from pathlib import Path

from hot_core.execution import arm_verification
from hot_core.run.backends import BACKENDS, make_backend
from hot_core.run.config import run_config
from hot_core.run.store import RunStore, find_run_dir, store_path
from hot_core.run.worker import invalid_result, load_evaluator

BEST_NAME = "best_design.json"
SUMMARY_NAME = "summary.json"
LOCK_NAME = "run.lock"
PERSISTED = ("task", "method", "calibration", "seed", "evaluator", "evaluator_options", "stop_on_success", "grammar",
             "lag", "evaluation_seed", "refine")


def _write_atomic(path: Path, text: str):
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def milestone_names(task) -> list[str]:
    """The task's milestone names in order."""
    from hot_core.tasks import load_task
    return load_task(task).milestones


class _Stopped(Exception):
    """stop() during the space sweep: the sweep is abandoned (nothing cached), the store closed."""


# invalid results whose reason is a refusal of the structure before any simulation
# (hot_core.validate's "design: ...", the space's "structure.unrealizable: ...")
REFUSED_STRUCTURE = ("design", "structure.unrealizable")


def reason_key(reason: str) -> str:
    """The kind of an invalid result, as its stored reason names it: the config-style key it
    names ("structure.unrealizable: ..." and "raised ValueError: proposal 7:
    structure.unrealizable: ..." -> "structure.unrealizable"), else the text before the first
    colon ("raised RuntimeError", "timed out after 120 s; ...")."""
    parts = [p.strip() for p in (reason or "invalid").split(":")]
    for p in parts[:3]:
        if re.fullmatch(r"[a-z_]+(\.[a-z_]+)+", p):
            return p
    return parts[0][:60] or "invalid"


def _rank(row: dict):
    """Best design order: valid success, then milestones, progress, lower loss."""
    loss = row.get("loss")
    return (bool(row["valid"]), bool(row["success"]), int(row["milestones"]), float(row["progress"]),
            -(loss if loss is not None and math.isfinite(loss) else math.inf))


class DesignRun:
    def __init__(self, out_dir, settings: dict, *, workers=None, backend=None, timeout_s=None,
                 budget=None, progress: bool = True, on_evaluation=None, on_status=None, config=None,
                 outcome_store=None, on_refined=None):
        self.cfg = run_config(config)
        d = self.cfg["defaults"]
        self.out_dir = Path(out_dir)
        self.settings = dict(settings)
        # runs stored before the lag and the evaluation seed were settings keep what they meant
        self.settings["lag"] = int(self.settings.get("lag") or self.cfg["schedule"]["lag"])
        if self.settings.get("evaluation_seed") is None:
            self.settings["evaluation_seed"] = int(self.cfg["seeds"]["evaluation"])
        if self.settings.get("refine") is None:
            self.settings["refine"] = bool(self.cfg["stage2"]["enabled"])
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
        self.on_status = on_status    # on_status(dict): the sweep, workers starting, a new phase
        self.on_refined = on_refined  # on_refined(design dict): the run's refined, verified tool
        self._stop = threading.Event()
        load_evaluator(self.settings["evaluator"])  # a typo fails here, not in every worker
        av = self.cfg.get("arm_verification") or {}
        self.arm_verify = bool(av.get("enabled", False)) and self.settings["evaluator"] in list(av.get("evaluators", []))
        self.arm_stats = {"verified": 0, "lost": 0, "seconds": 0.0, "cpu_seconds": 0.0}
        self._outcome_store_arg = outcome_store
        self.outcomes = None          # the OutcomeStore, opened by run()
        self.replayed = 0             # evaluations this session read from it instead of running

    # -- construction ---------------------------------------------------------
    @classmethod
    def create(cls, task: str, out_dir, *, method=None, calibration=None, seed=None, evaluator=None,
               evaluator_options=None, stop_on_success=None, grammar=None, config=None, lag=None,
               evaluation_seed=None, refine=None, **kw) -> "DesignRun":
        """A new run. grammar: overrides of the task grammar's limits (e.g. {"max_head_links": 2})
        for a smaller space, as Space.for_task takes them. lag: proposals outstanding
        (config/run.yaml schedule.lag); evaluation_seed: every evaluation's stage-1 seed; refine:
        stage 2 after the search (config/run.yaml stage2.enabled)."""
        cfg = run_config(config)
        d = cfg["defaults"]
        from hot_core.tasks import load_task
        task = load_task(task).name   # UnknownTask (a ValueError) names the known tasks; a bad file its key
        if store_path(out_dir).exists():
            raise ValueError(f"{out_dir} already holds a design run; use --resume {out_dir} or another --out")
        settings = {"task": task, "method": method or d["method"],
                    "calibration": int(calibration if calibration is not None else d["calibration"]),
                    "seed": int(seed if seed is not None else d["seed"]),
                    "evaluator": evaluator or d["evaluator"], "evaluator_options": dict(evaluator_options or {}),
                    "stop_on_success": bool(d["stop_on_success"] if stop_on_success is None else stop_on_success),
                    "grammar": dict(grammar or {}),
                    "lag": int(lag if lag is not None else cfg["schedule"]["lag"]),
                    "evaluation_seed": int(evaluation_seed if evaluation_seed is not None
                                           else cfg["seeds"]["evaluation"]),
                    "refine": bool(cfg["stage2"]["enabled"] if refine is None else refine)}
        if settings["calibration"] < 0:
            raise ValueError(f"calibration must be a non-negative integer, got {settings['calibration']}")
        if settings["lag"] < 1:
            raise ValueError(f"lag must be at least 1 proposal, got {settings['lag']}")
        return cls(out_dir, settings, config=config, **kw)

    @classmethod
    def resume(cls, out_dir, **kw) -> "DesignRun":
        """Continue the run stored in out_dir; budget, workers, backend and timeout may change."""
        out_dir = find_run_dir(out_dir)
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
        try:
            store.init_settings(s)
            self._status("starting", f"loading the {s['task']} design space")
            try:
                self.space = space = Space.for_task(s["task"], **s["grammar"])
            except TypeError as exc:
                raise ValueError(f"grammar overrides {s['grammar']}: {exc}") from None
            self._sweep(space)
        except _Stopped:
            store.close()
            return {"task": s["task"], "status": "stopped", "evaluations": 0, "budget": self.budget,
                    "successes": 0, "first_success_index": None, "invalid": 0, "best_design": None,
                    "best_milestones": 0, "stages": None, "wall_seconds": round(time.monotonic() - t_run0, 3),
                    "run_dir": str(self.out_dir)}
        except BaseException:
            store.close()
            raise
        # The rollout policy comes from the grammar already loaded (the task YAML's grammar.rollout).
        searcher = make_searcher(s["method"], space, s["calibration"], s["seed"], store=str(store.path),
                                 rollout=space.grammar.tg.rollout)
        self.searcher = searcher
        self.stages = searcher.stages
        self.milestone_names = milestone_names(s["task"])
        rows = store.rows()
        self.invalid = sum(1 for r in rows if not r["valid"])
        self.reasons: dict[str, int] = {}
        for r in rows:
            if not r["valid"]:
                self._count_reason(r["reason"])
        self.best = max(rows, key=_rank) if rows else None
        # Results stored before a kill but never observed: feed them back, never re-run them;
        # results parked while earlier proposals ran wait for their turn again.
        recovered = 0
        parked = store.parked()
        self._arrived: dict[int, dict] = {}
        for pid in sorted(searcher.pending):
            r = store.row(pid)
            if r is not None:
                searcher.observe(pid, self._outcome(r)[0])
                recovered += 1
            elif pid in parked:
                self._arrived[pid] = parked[pid]
                recovered += 1
        sched = self.cfg["schedule"]
        self.in_order = bool(sched["in_order"])
        self.window = int(s["lag"])
        if self.window < self.workers:
            self._status("workers", f"{self.workers} workers but a lag of {self.window} proposals: "
                                    f"{self.workers - self.window} will idle (hot design --lag)")
        self._open_outcomes()
        store.close_killed_sessions()   # the run's lock is ours: a session still "running" was killed
        session = store.begin_session(self.backend_name, self.workers, searcher.evaluations)
        backend = make_backend(self.backend_name, self.workers, self.timeout_s, self.cfg, s["evaluator"])
        self._designs: dict[int, dict] = {}
        self._cached_arm: dict[int, dict | None] = {}
        self._keys: dict[int, str] = {}
        self._t_run0, self._t_success = t_run0, None
        self._phase = searcher.phase
        busy = 0.0
        status = "finished"
        self._status("workers", f"starting {self.workers} {self.backend_name} worker(s)")
        bar = None
        t_loop0 = time.monotonic()
        try:
            backend.start()
            t_loop0 = time.monotonic()  # utilization counts from the moment workers can take jobs
            bar = self._bar(searcher)
            self._status(searcher.phase, self._phase_text(searcher))
            # Proposals still pending from a killed session go first, in id order.
            self._queue = []
            for pid, p in sorted(searcher.pending.items()):
                if pid not in self._arrived:
                    self._dispatch(p)
            self._blocked = False
            while True:
                self._advance(session, bar)
                if self._done(searcher):
                    break
                if self._stop.is_set():
                    status = "stopped"
                    break
                while self._queue and backend.free() > 0:
                    backend.submit(self._queue.pop(0))
                if not searcher.pending:
                    status = "exhausted"  # the searcher has nothing left to propose
                    break
                for res in backend.wait(0.5):
                    busy += float(res.get("wall_s") or 0.0)
                    self._arrive(res)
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
                self._end_bar(bar, searcher, status)
            store.end_session(session, searcher.evaluations, loop_s, busy, status)
            if status == "error":
                store.close()
            if self.outcomes is not None:
                self.outcomes.close()
        stage2 = None
        if status in ("finished", "exhausted") and self.settings["refine"] and self.arm_verify \
                and not self._stop.is_set():
            try:
                stage2 = self._stage2()
            except KeyboardInterrupt:
                status = "interrupted"
                stage2 = {"status": "interrupted"}
        summary = self.summary(status=status, wall_seconds=time.monotonic() - t_run0, loop_seconds=loop_s,
                               startup_seconds=t_loop0 - t_run0, first_success_seconds=self._t_success,
                               busy_seconds=busy, replaced_workers=backend.replaced, recovered=recovered)
        summary["stage2"] = stage2
        _write_atomic(self.out_dir / SUMMARY_NAME, json.dumps(summary, indent=1) + "\n")
        store.close()
        return summary

    # -- stage 2 ------------------------------------------------------------------------
    def _stage2(self) -> dict:
        from hot_core.run.refinement import run_stage2
        return run_stage2(self)

    # -- reproducible order ---------------------------------------------------------
    # The searcher is deterministic given the order of its calls (hot_core.search). With
    # schedule.in_order, results are observed in proposal order, and proposals keep `window`
    # outstanding: proposal n is made right after the observation of proposal n - window.
    # So the same task, seed and worker count give the same proposals, evaluations and first
    # success index, whichever worker finishes first, and after a resume. The price: a worker
    # may idle while the oldest proposal is still running (`hot design --json`: worker_utilization).
    def _arrive(self, res: dict):
        pid = res["proposal_id"]
        if self.in_order and pid != min(self.searcher.pending):
            self.store.park(res)   # survives a kill; moved to run_evaluations in its turn
        self._arrived[pid] = res

    def _next_ready(self):
        pending = self.searcher.pending
        if not pending:
            return None
        if self.in_order:
            first = min(pending)
            return first if first in self._arrived else None
        return next(iter(self._arrived), None)

    def _advance(self, session: int, bar):
        """Refill the window, then observe every result whose turn it is, refilling after each."""
        sr = self.searcher
        while not self._done(sr):
            while (not self._blocked and len(sr.pending) < self.window
                   and sr.evaluations + len(sr.pending) < self.budget):
                new = sr.propose(1)
                if not new:   # the last calibration outcomes are outstanding, or the space is spent
                    self._blocked = True
                    break
                for p in new:
                    self._dispatch(p)
            pid = self._next_ready()
            if pid is None:
                return
            self._finish(self._arrived.pop(pid), session, bar)
            self._blocked = False

    # -- progress -------------------------------------------------------------------
    def _status(self, phase: str, message: str, **values):
        """A status that is not an evaluation (the space sweep, workers starting, a new phase):
        to on_status, and with progress=True a line on stderr (the sweep has a bar of its own)."""
        if self.progress and (phase != "space" or "terminals" in values):
            from tqdm import tqdm
            tqdm.write(f"hot design {self.settings['task']}: {message}", file=sys.stderr)
        if self.on_status is not None:
            self.on_status(dict(task=self.settings["task"], phase=phase, status="running", message=message,
                                budget=self.budget, **values))

    def _phase_text(self, sr) -> str:
        if sr.phase == "calibration":
            return f"calibration: {self.settings['calibration']} uniformly random structures, then guided search"
        return f"guided search ({self.settings['method']}) after {self.settings['calibration']} calibration evaluations"

    def _sweep(self, space):
        """The one-off exact sweep of a sweepable space (cached afterwards), with its own progress:
        a bar of states swept on the CLI, a status with phase "space" for the node."""
        if not space.sweepable:
            t0 = time.monotonic()
            space.uniform_sampler()
            self._status("space", "design space too large for an exact sweep (config/space.yaml): calibration "
                                  "draws structures exactly uniformly by rejection from the overlap-free superset "
                                  f"(its counts built in {time.monotonic() - t0:.1f} s)", terminals=None)
            return
        if space.counted:
            t0 = time.monotonic()
            c = space.count()
            self._status("space", f"design space: {c.terminals:,} terminals (the cached sweep, loaded in "
                                  f"{time.monotonic() - t0:.1f} s)", terminals=c.terminals)
            return
        every = float(self.cfg["progress"]["status_interval_s"])
        bar = None
        if self.progress:
            from tqdm import tqdm
            bar = tqdm(total=None, file=sys.stderr, unit="state", dynamic_ncols=True,
                       desc=f"hot design {self.settings['task']}: sweeping the design space (once, then cached)",
                       mininterval=float(self.cfg["progress"]["refresh_s"]))
        swept, last = [0], [-math.inf]

        def tick(layer, done, states, terminals):
            if self._stop.is_set():
                raise _Stopped()
            if bar is not None:
                bar.update(swept[0] + done - bar.n)
                bar.set_postfix_str(f"layer {layer}, {terminals:,} terminals", refresh=False)
            if time.monotonic() - last[0] >= every:
                last[0] = time.monotonic()
                self._status("space", f"sweeping the design space: layer {layer}, {done:,}/{states:,} states, "
                                      f"{terminals:,} terminals so far", layer=layer, layer_states_done=done,
                             layer_states=states, terminals_so_far=terminals)

        def layer_done(layer, states, nxt, terminals):
            swept[0] += states

        t0 = time.monotonic()
        try:
            c = space.count(progress=layer_done, tick=tick)
        finally:
            if bar is not None:
                bar.close()
        self._status("space", f"design space swept: {c.terminals:,} terminals in {time.monotonic() - t0:.0f} s "
                              "(cached for later runs)", terminals=c.terminals)

    def _done(self, searcher) -> bool:
        if self.settings["stop_on_success"] and searcher.first_success_index is not None:
            return True
        return searcher.evaluations >= self.budget

    def _job(self, p) -> dict:
        s = self.settings
        seed = int(s["evaluation_seed"])
        design = self.space.design(p.terminal, proposal_id=p.id, phase=p.phase, run_seed=s["seed"],
                                   method=s["method"], seed=seed)
        self._designs[p.id] = design.to_dict()
        return {"proposal_id": p.id, "phase": p.phase, "task": s["task"], "design": self._designs[p.id],
                "seed": seed, "evaluator": s["evaluator"], "options": s["evaluator_options"]}

    # -- the machine's outcome store -----------------------------------------------------
    def _open_outcomes(self):
        """Open the outcome store this run reads and writes (hot_core.run.outcomes), unless the
        run says off or its evaluator's results are not reproducible evaluations."""
        from hot_core.run.outcomes import OutcomeStore, default_path, evaluation_digest
        oc = self.cfg.get("outcomes") or {}
        arg = self._outcome_store_arg
        if arg is None:
            arg = oc.get("path") if oc.get("enabled", False) else False
        s = self.settings
        if arg is False or s["evaluator"] not in list(oc.get("evaluators") or []):
            return
        path = default_path() if arg in (None, True) else Path(arg)
        self.outcomes = OutcomeStore(path, float(oc.get("busy_timeout_s", 30.0)))
        self._digest = evaluation_digest(s["task"], s["evaluator"], json.dumps(s["evaluator_options"], sort_keys=True))

    def _dispatch(self, p):
        """A proposal's job to the queue, or, where the outcome store holds its result, the
        stored result straight to the results in hand (no worker runs it)."""
        job = self._job(p)
        if self.outcomes is not None:
            from hot_core.run.outcomes import replayed
            hit = self.outcomes.get(self._key(p.id, job["design"]))
            if hit is not None:
                self._cached_arm[p.id] = hit["arm"]
                self.replayed += 1
                self._arrive(replayed(hit, p.id))
                return
        self._queue.append(job)

    def _key(self, pid: int, design: dict) -> str | None:
        """The outcome-store key of a proposal's evaluation (None: no store)."""
        if self.outcomes is None:
            return None
        if pid not in self._keys:
            from hot_core.run.outcomes import outcome_key
            self._keys[pid] = outcome_key(self._digest, design, int(self.settings["evaluation_seed"]))
        return self._keys[pid]

    def _remember(self, key: str | None, res: dict):
        """A result the evaluator itself produced goes into the outcome store."""
        if key is not None and res.get("evaluated") and not res.get("cached"):
            self.outcomes.put(key, self.settings["task"], self._digest, res)

    def _outcome(self, r: dict):
        """(Outcome for the searcher, reason it is invalid or '')."""
        from hot_core.search import Outcome
        if not r["valid"]:
            if reason_key(r.get("reason") or "") in REFUSED_STRUCTURE:
                # a verdict on the terminal itself (no dock sequence builds it, or a part hangs on
                # an edge): infeasible evidence, category 0, as a severe overlap is. As no evidence
                # the DAG region holding such terminals kept its prior while real failures lowered
                # the rest: BASS sent 96 % of a run's guided proposals there (the scoop task's).
                return Outcome(milestones=0, valid=True, feasible=False), ""
            return Outcome(milestones=0, valid=False), r.get("reason") or "invalid"
        try:
            o = Outcome(milestones=int(r["milestones"]), progress=float(r["progress"]),
                        success=bool(r["success"]), valid=True, feasible=bool(r["feasible"]))
            return o.check(self.stages), ""
        except (ValueError, TypeError) as exc:
            return Outcome(milestones=0, valid=False), f"inconsistent result: {exc}"

    def _count_reason(self, reason: str):
        key = reason_key(reason)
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
        job_seed = int(s["evaluation_seed"])
        key = self._key(pid, design)
        self._remember(key, res)
        evaluation = {k: res.get(k) for k in ("valid", "feasible", "success", "milestones", "milestones_total",
                                              "progress", "loss", "reason", "core_seconds", "optimizer", "certified")}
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
            outcome = self._arm_verify(design, row, outcome, self._cached_arm.get(pid), key)
        self._cached_arm.pop(pid, None)
        self._keys.pop(pid, None)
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
        if searcher.phase != self._phase:
            self._phase = searcher.phase
            self._status(searcher.phase, self._phase_text(searcher), evaluations=searcher.evaluations)

    def _arm_verify(self, design: dict, row: dict, outcome, stored=None, key=None):
        """A stage-1 success counts once the arm executed it in its task scene: the
        verdict goes into the Design; a loss keeps its milestones but not its success.
        stored: the verdict the outcome store holds for this evaluation (none is run again)."""
        verdict = stored
        if verdict is None:
            verdict = arm_verification(self.settings["task"], design)
            if key is not None and self.outcomes is not None:
                self.outcomes.put_arm(key, verdict)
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
                "milestone_names": self.milestone_names, "elapsed_s": round(time.monotonic() - self._t_run0, 3),
                "best_design": str(self.out_dir / BEST_NAME) if b else None}

    def _bar(self, searcher):
        if not self.progress:
            return None
        from tqdm import tqdm
        # A run that stops at its first success ends when it finds one, not at its budget: its bar
        # counts evaluations against the budget but shows no time remaining (it would be the
        # budget's, hours where the run may take minutes)
        fmt = ("{desc}: {n_fmt}/{total_fmt} evaluations (budget) [{elapsed}, {rate_fmt}{postfix}]"
               if self.settings["stop_on_success"] else None)
        return tqdm(total=self.budget, initial=searcher.evaluations, file=sys.stderr, unit="eval",
                    desc=f"hot design {self.settings['task']}", mininterval=float(self.cfg["progress"]["refresh_s"]),
                    dynamic_ncols=True, smoothing=0.1, bar_format=fmt)

    def _end_bar(self, bar, searcher, status):
        """A run that stops before its budget ends its bar saying why, not at "0% 5/2000" with an ETA."""
        if searcher.evaluations < self.budget:
            first = searcher.first_success_index
            if status == "finished" and first is not None:
                why = f"stopped at the first success (evaluation {first})"
            else:
                why = {"interrupted": "interrupted (resume with --resume)", "stopped": "stopped",
                       "exhausted": "the searcher has nothing left to propose"}.get(status, status)
            bar.total = bar.n
            bar.set_postfix_str(f"{why}; budget was {self.budget}", refresh=False)
        bar.close()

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
               "lag": self.settings["lag"], "evaluation_seed": self.settings["evaluation_seed"],
               "outcome_store": None if self.outcomes is None else str(self.outcomes.path),
               "from_outcome_store": self.replayed,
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
